"""Benchmark (not a test): `coart analyze` side by side with MediaPipe face mesh on the same
photographed-face video (tests/realface.py), decode included, one core each (issue 12).

    .venv/bin/python -m tests.bench_mediapipe --mediapipe-python /tmp/mpvenv/bin/python [--frames 500]

MediaPipe is not a dependency of the studio: it runs in another interpreter that has it, e.g.
    python3.11 -m venv /tmp/mpvenv && /tmp/mpvenv/bin/pip install mediapipe==0.10.14 opencv-python-headless
(0.10.14 ships `mp.solutions.face_mesh` with its model inside the wheel).

Per frame: the whole command on the performance minus the same command on its first 10 frames
(start-up and model loading cancel), as wall time and as CPU time of the process (all its threads;
the CPU time leaves out a loaded host's run-queue waits). Start-up: the 10-frame run's wall time.
Each figure comes from the medians of --runs runs (long and short apart), the two tools
interleaved.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHORT = 10

FACE_MESH = r'''
import sys, time, cv2, mediapipe as mp
cv2.setNumThreads(1)
video, limit = sys.argv[1], int(sys.argv[2])
mesh = mp.solutions.face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1,
                                       refine_landmarks=False, min_detection_confidence=0.5)
cap = cv2.VideoCapture(video)
n = found = 0
while n < limit:
    ok, frame = cap.read()
    if not ok:
        break
    found += mesh.process(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)).multi_face_landmarks is not None
    n += 1
print(n, found)
'''


def one_core_env() -> dict:
    return {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
            "TF_NUM_INTEROP_THREADS": "1", "TF_NUM_INTRAOP_THREADS": "1", "PYTHONPATH": str(ROOT)}


def timed(command: list[str]) -> tuple[float, float, str]:
    """(wall s, CPU s of the child and its threads, stdout) of one run, pinned to one core."""
    core = min(os.sched_getaffinity(0))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(["taskset", "-c", str(core), *command], env=one_core_env(), cwd=ROOT,
                          check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.stdout


def bench_files(folder: Path, n_frames: int) -> dict[str, Path]:
    from model.frames import open_source
    from tests.realface import FaceRig, calibration, performance, write_bench_files, write_outside_video
    rig = FaceRig()
    files = write_bench_files(folder, rig, calibration(rig, seed=0), performance(rig, seed=1, n_frames=n_frames))
    with open_source(files["PERF.mp4"]) as source:
        frames = np.stack([img for _, img in zip(range(SHORT), source)])
    files["SHORT.mp4"] = folder / "SHORT.mp4"
    write_outside_video(files["SHORT.mp4"], frames, 30.0)
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mediapipe-python", required=True, help="an interpreter with mediapipe")
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="coart-bench-mp-") as tmp:
        folder = Path(tmp)
        files = bench_files(folder, args.frames)
        project = folder / "face.coart"
        cli = [sys.executable, "-m", "app.cli"]
        subprocess.run([*cli, "new", str(project), "--video", str(files["TRAIN.mp4"]), "--labels",
                        str(files["labels.json"]), "--regions", str(files["regions.json"]), "--force"],
                       env=one_core_env(), cwd=ROOT, check=True, capture_output=True)
        subprocess.run([*cli, "train", str(project)], env=one_core_env(), cwd=ROOT, check=True,
                       capture_output=True)
        script = folder / "face_mesh.py"
        script.write_text(FACE_MESH, encoding="utf-8")

        def coart(video: Path) -> list[str]:
            return [*cli, "analyze", str(project), str(video), "--out", str(folder / "states.csv")]

        def mesh(video: Path) -> list[str]:
            return [args.mediapipe_python, str(script), str(video), str(args.frames)]

        runs: dict[str, list[tuple[float, float, float, float]]] = {"coart": [], "mediapipe": []}
        faces = ""
        for _ in range(args.runs):
            for name, command in (("coart", coart), ("mediapipe", mesh)):
                long_wall, long_cpu, out = timed(command(files["PERF.mp4"]))
                short_wall, short_cpu, _ = timed(command(files["SHORT.mp4"]))
                faces = out.strip() if name == "mediapipe" else faces
                runs[name].append((long_wall, long_cpu, short_wall, short_cpu))
    # Per frame from the medians of the long and of the short runs: the difference of one pair
    # of runs doubles a loaded host's noise (a slow short run gave x16 once).
    n = args.frames - SHORT
    med = {}
    for name, rows in runs.items():
        long_wall, long_cpu, short_wall, short_cpu = np.median(np.array(rows), axis=0)
        med[name] = np.array([(long_wall - short_wall) / n * 1e3, (long_cpu - short_cpu) / n * 1e3,
                              short_wall, long_wall])
    print(f"coart analyze vs MediaPipe face mesh, photographed face, {args.frames} frames 320x240, "
          f"one core, medians of {args.runs} (per frame = long run - {SHORT}-frame run)")
    for name in ("coart", "mediapipe"):
        wall, cpu, start, whole = med[name]
        print(f"  {name:10} {wall:7.3f} ms/frame wall, {cpu:7.3f} ms/frame CPU; start-up "
              f"{start:5.2f} s; whole run {whole:5.2f} s")
    print(f"  face mesh found a face on {faces.split()[-1] if faces else '?'} of "
          f"{faces.split()[0] if faces else '?'} frames")
    print(f"  coart is x{med['mediapipe'][0] / med['coart'][0]:.1f} cheaper per frame (wall), "
          f"x{med['mediapipe'][1] / med['coart'][1]:.1f} (CPU)")
    print(json.dumps({k: v.tolist() for k, v in med.items()}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
