"""Offline `coart analyze` of the demo performance, per frame, in several source trees
interleaved (before/after in the same run on a loaded host), each in a fresh process on one
core (--cpus: more): offline, the analyzer built, then the video decoded, analysed and written as a states
CSV, timed by process CPU (every thread) and wall per frame; live (--mode live), the median
over the frames (in memory) of one analyze_frame, thread CPU and wall. Medians of the runs,
ms/frame.

    PYTHONPATH=$PWD .venv/bin/python -m tests.bench_analyze_ab /tmp/before $PWD --runs 5
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import tempfile
import sys

CHILD = r"""
import json, sys, time, cv2
cv2.setNumThreads(1)
from model.analysis import write_states_csv
from model.demo import ensure_demo
from model.demo_project import ensure_demo_project
from model.frames import open_source
from model.project import Project
project = Project.open(ensure_demo_project())
analyzer = project.analyzer()
mode = sys.argv[1]
cpu, wall = time.process_time(), time.perf_counter()
source = open_source(ensure_demo().performance_video, working_size=tuple(project.template.frame_size))
if mode == "offline":
    n = write_states_csv(sys.argv[2], analyzer.iter_source(source), project.template)
else:   # live: analyze_frame on the frames in memory, per frame (thread CPU), 2nd pass
    import numpy as np
    frames = list(source)
    for _ in range(2):
        analyzer.reset()
        cpu_ns, wall_ns = [], []
        for i, img in enumerate(frames):
            c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
            analyzer.analyze_frame(img, i)
            cpu_ns.append(time.thread_time_ns() - c0)
            wall_ns.append(time.perf_counter_ns() - w0)
    print(json.dumps({"cpu": float(np.median(cpu_ns)) / 1e6, "wall": float(np.median(wall_ns)) / 1e6}))
    sys.exit(0)
n = max(n, 1)
print(json.dumps({"cpu": (time.process_time() - cpu) / n * 1e3, "wall": (time.perf_counter() - wall) / n * 1e3}))
"""


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("trees", nargs="+")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--mode", default="offline", choices=["offline", "live"])
    parser.add_argument("--cpus", default="0", help="taskset's CPU list, e.g. 0,1 for two cores")
    args = parser.parse_args()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    results = {tree: [] for tree in args.trees}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            for k, tree in enumerate(args.trees):
                out = subprocess.run(["taskset", "-c", args.cpus, sys.executable, "-c", CHILD, args.mode,
                                      os.path.join(tmp, f"states_{k}.csv")],
                                     env={**env, "PYTHONPATH": tree}, capture_output=True,
                                     text=True, check=True, cwd=tree)
                results[tree].append(json.loads(out.stdout.strip().splitlines()[-1]))
    for tree, rows in results.items():
        print(f"{tree}: {args.mode} CPU {statistics.median(r['cpu'] for r in rows):.3f} ms/frame, "
              f"wall {statistics.median(r['wall'] for r in rows):.3f} (medians of {len(rows)})")


if __name__ == "__main__":
    main()
