"""Where the CPU of offline `coart analyze` goes, stage by stage, on one core (issue 12).

    PYTHONPATH=$PWD OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python -m tests.profile_analyze [--realface]

Decodes the demo performance (--realface: the photographed face of tests/realface.py, 500
frames, its project made and trained first, as tests.bench_mediapipe does) once, timed alone,
then times, on the frames in memory, each stage of Analyzer.iter_analysis and of the CSV
writing by thread CPU time, and the LED step of each tracked frame; repeats and prints medians
in microseconds per frame. Not a test (no timing assertions in the suite)."""
from __future__ import annotations

import argparse
import io
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np


def _decode(path, size):
    from model.frames import open_source
    cpu, wall = time.process_time(), time.perf_counter()
    with open_source(path, working_size=size) as source:
        frames = np.stack(list(source))
    return frames, (time.process_time() - cpu) / len(frames), (time.perf_counter() - wall) / len(frames)


def _stages(analyzer, frames, names):
    from model.analysis import _states_csv_line
    from model.registration import fill_gaps_stream
    clock = time.thread_time
    analyzer.reset()
    t = {"registration": 0.0, "features": 0.0, "classify+results": 0.0, "csv rows": 0.0}
    regs = []
    start = clock()
    for i, img in enumerate(frames):
        regs.append(((i, img), analyzer.registrar.update(img, i)))
    t["registration"] = clock() - start
    analyzer.reset()
    steps = []
    for i, img in enumerate(frames):
        start = clock()
        if analyzer.registrar.update(img, i).status == "tracked":
            steps.append(clock() - start)
    filled = list(fill_gaps_stream(iter(regs), analyzer.max_gap))
    rows = np.empty((len(frames), analyzer.classifier.n_inputs), np.float32)
    start = clock()
    pending, n = [], 0
    for (i, img), reg in filled:
        if reg.points is not None:
            analyzer.features(img, reg.points, out=rows[n])
            n += 1
        pending.append((img, i, reg, reg.points is not None))
    t["features"] = clock() - start
    start = clock()
    results, row = [], 0
    for s in range(0, len(pending), 16):
        batch = pending[s:s + 16]
        tracked = sum(p[3] for p in batch)
        results.extend(r for _, r in analyzer._classify_pending(batch, rows[row:row + tracked]))
        row += tracked
    t["classify+results"] = clock() - start
    start = clock()
    io.StringIO().write("".join([_states_csv_line(r, names) for r in results]))
    t["csv rows"] = clock() - start
    return {**{k: v / len(frames) * 1e6 for k, v in t.items()},
            "tracked frame's LED step (median)": float(np.median(steps)) * 1e6}


def _realface(folder: Path) -> tuple[Path, Path]:
    """(project, performance video) of the photographed face, made and trained in `folder`."""
    from tests.bench_mediapipe import ROOT, bench_files, one_core_env
    files = bench_files(folder, 500)
    project = folder / "face.coart"
    cli = [sys.executable, "-m", "app.cli"]
    subprocess.run([*cli, "new", str(project), "--video", str(files["TRAIN.mp4"]), "--labels",
                    str(files["labels.json"]), "--regions", str(files["regions.json"])],
                   env=one_core_env(), cwd=ROOT, check=True, capture_output=True)
    subprocess.run([*cli, "train", str(project)], env=one_core_env(), cwd=ROOT, check=True,
                   capture_output=True)
    return project, files["PERF.mp4"]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--realface", action="store_true", help="the photographed face, not the demo")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.project import Project
    with tempfile.TemporaryDirectory(prefix="coart-profile-") as tmp:
        project_path, video = (_realface(Path(tmp)) if args.realface
                               else (ensure_demo_project(), ensure_demo().performance_video))
        project = Project.open(project_path)
        size = tuple(project.template.frame_size)
        decode = [_decode(video, size)[1:] for _ in range(args.repeats)]
        frames = _decode(video, size)[0]
        analyzer = project.analyzer()
    names = project.template.names()
    runs = [_stages(analyzer, frames, names) for _ in range(args.repeats)]
    print(f"decode (process CPU / wall, us/frame): {statistics.median(d[0] for d in decode) * 1e6:.0f}"
          f" / {statistics.median(d[1] for d in decode) * 1e6:.0f}")
    stages = [k for k in runs[0] if not k.startswith("tracked")]
    for key in runs[0]:
        print(f"{key:>18}: {statistics.median(r[key] for r in runs):6.1f} us/frame (thread CPU)")
    print(f"{'sum':>18}: {statistics.median(sum(r[k] for k in stages) for r in runs):6.1f}")


if __name__ == "__main__":
    main()
