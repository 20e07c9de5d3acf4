"""Live classification in context, before/after in one process (issue 12): `coart bench`'s
classification stage (features, then classify_features, frame by frame on the demo
performance) with the classifier's `classify` swapped frame by frame between the former one (the
former k-NN rule, tests.test_nearest_signatures.reference_state, and RegionStates made by the
dataclass's own __init__) and the current one, so both see the same cold caches and host load.
Also the rule alone on each frame's fresh similarities. Medians, us per frame.

    PYTHONPATH=$PWD OMP_NUM_THREADS=1 taskset -c 0 .venv/bin/python -m tests.bench_classify_ab --passes 4
"""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from tests.test_nearest_signatures import reference_state


@dataclass(frozen=True)
class FormerRegionState:   # RegionState as it was: the frozen dataclass's generated __init__
    muscle: int
    intensity: float
    distance: float
    combination: int = -1


def main() -> None:
    from model.bench import _load_frames, _one_core
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.project import Project
    parser = argparse.ArgumentParser()
    parser.add_argument("--passes", type=int, default=4)
    parser.add_argument("--frames", type=int, default=400)
    args = parser.parse_args()
    project = Project.open(ensure_demo_project())
    frames = _load_frames(ensure_demo().performance_video, args.frames, tuple(project.template.frame_size))
    with _one_core():
        analyzer = project.analyzer()
        classifier = analyzer.classifier

        def former_classify(pixels, stabiliser):
            similarity = classifier.similarities(pixels)
            muscle, intensity, best = reference_state(similarity, classifier.muscle, classifier.intensity)
            distance = np.sqrt(np.maximum(2.0 - 2.0 * best, 0.0))
            return [FormerRegionState(m, i, d) for m, i, d
                    in zip(muscle.tolist(), intensity.tolist(), distance.tolist())]

        classify = {"former": former_classify, "current": classifier.classify}
        rule = {"former": lambda s: reference_state(s, classifier.muscle, classifier.intensity),
                "current": classifier.rule.states}
        names = list(classify)
        stage = {n: [] for n in names}
        alone = {n: [] for n in names}
        clock = time.perf_counter_ns
        for run in range(args.passes):
            analyzer.reset()
            for i, img in enumerate(frames):
                leds = analyzer.tracker.update(img)
                if leds.points is None:
                    continue
                pixels = analyzer.features(img, leds.points)
                name = names[(i + run) % len(names)]
                classifier.classify = classify[name]
                t0 = clock()
                analyzer.classify_features(pixels)
                stage[name].append(clock() - t0)
                pixels = analyzer.features(img, leds.points)   # caches as cold again
                similarity = classifier.similarities(pixels)
                t0 = clock()
                rule[name](similarity)
                alone[name].append(clock() - t0)
    for name in names:
        print(f"{name}: classification (all) {np.median(stage[name]) / 1e3:.1f} us, "
              f"the rule alone {np.median(alone[name]) / 1e3:.1f} us (medians of {len(stage[name])})")


if __name__ == "__main__":
    main()
