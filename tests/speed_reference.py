"""Save or check the analysis of the demo performance (issue 12's identity check of a speed
change against the code before it): offline (iter_analysis) and live (analyze_frame).

    PYTHONPATH=$PWD .venv/bin/python -m tests.speed_reference save /tmp/ref.npz   # before
    PYTHONPATH=$PWD .venv/bin/python -m tests.speed_reference check /tmp/ref.npz  # after
"""
from __future__ import annotations

import math
import sys

import numpy as np


def _record(results) -> dict[str, np.ndarray]:
    results = list(results)
    return {"state": np.stack([r.state for r in results]),
            "status": np.array([r.led_status for r in results]),
            "muscle": np.array([[s.muscle for s in r.regions.values()] for r in results]),
            "distance": np.array([[s.distance for s in r.regions.values()] for r in results])}


def analyse() -> dict[str, np.ndarray]:
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.frames import open_source
    from model.project import Project
    project = Project.open(ensure_demo_project())
    analyzer = project.analyzer()
    with open_source(ensure_demo().performance_video,
                     working_size=tuple(project.template.frame_size)) as source:
        frames = list(source)
    out = {f"offline_{k}": v for k, v in _record(r for _, r in analyzer.iter_analysis(iter(frames))).items()}
    analyzer.reset()
    out.update({f"live_{k}": v for k, v in
                _record(analyzer.analyze_frame(img, i) for i, img in enumerate(frames)).items()})
    return out


def check(reference: dict, now: dict) -> list[str]:
    problems = []
    for mode in ("offline", "live"):
        if not np.array_equal(reference[f"{mode}_status"], now[f"{mode}_status"]):
            problems.append(f"{mode}: statuses differ")
        if not np.array_equal(reference[f"{mode}_muscle"], now[f"{mode}_muscle"]):
            problems.append(f"{mode}: muscles differ")
        state = np.abs(reference[f"{mode}_state"] - now[f"{mode}_state"]).max()
        d0, d1 = reference[f"{mode}_distance"], now[f"{mode}_distance"]
        if not np.array_equal(np.isnan(d0), np.isnan(d1)):
            problems.append(f"{mode}: lost distances differ")
        distance = np.nanmax(np.abs(d0 ** 2 - d1 ** 2))
        print(f"{mode}: max |state diff| {state:.2e}, max |distance² diff| {distance:.2e}")
        if state > 1e-5 or distance > 1e-6 or math.isnan(state):
            problems.append(f"{mode}: states {state:.2e} / distances² {distance:.2e} beyond tolerance")
    return problems


if __name__ == "__main__":
    action, path = sys.argv[1:3]
    if action == "save":
        np.savez(path, **analyse())
    else:
        problems = check(dict(np.load(path, allow_pickle=False)), analyse())
        print("\n".join(problems) or "same results")
        sys.exit(1 if problems else 0)
