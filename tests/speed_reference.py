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


def analyse(projections: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The results, and the folded projections they were computed with. `projections` (a
    reference's) replace the analyzer's own: OpenCV's precise distance transform (the CR
    feather) and Gaussian blur (the fold) differ by float32 ulps from one process to the next
    (heap and stack layout), and the inverse-distance weights of the k-NN rule magnify that to
    ~3e-3 on a few intensities; with the same projections two processes (the code before and
    after a change) compare the per-frame arithmetic itself."""
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.frames import open_source
    from model.project import Project
    project = Project.open(ensure_demo_project())
    analyzer = project.analyzer()
    regions = analyzer.classifier.regions
    if projections is not None:
        for r, saved in zip(regions, np.split(projections, np.cumsum([r.projection.size for r in regions])[:-1])):
            r.projection[...] = saved.reshape(r.projection.shape)   # in place: shared views
    with open_source(ensure_demo().performance_video,
                     working_size=tuple(project.template.frame_size)) as source:
        frames = list(source)
    out = {f"offline_{k}": v for k, v in _record(r for _, r in analyzer.iter_analysis(iter(frames))).items()}
    analyzer.reset()
    out.update({f"live_{k}": v for k, v in
                _record(analyzer.analyze_frame(img, i) for i, img in enumerate(frames)).items()})
    out["projections"] = np.concatenate([r.projection.ravel() for r in regions])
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
        reference = dict(np.load(path, allow_pickle=False))
        problems = check(reference, analyse(reference["projections"]))
        print("\n".join(problems) or "same results")
        sys.exit(1 if problems else 0)
