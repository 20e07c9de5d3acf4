"""Measurement (not a test): what each smoothing strength does on a held-out synthetic
performance (issue 16 §3).

    PYTHONPATH=$PWD .venv/bin/python -m tests.bench_smoothing [--frames 900] [--seeds 1 2]

Trains on the synthetic calibration session (as tests/test_accuracy.py), analyses held-out
performances (head sway, lighting change, camera noise 2.0) once, then runs the puppet chain
with every CR at each strength and prints: flicker (state switches per CR per minute; the
truth's own switches for reference), active-CR accuracy, intensity MAE, neutral false positives
(tests/test_accuracy.score) and the latency the strength adds (model.smoothing, at 30 fps).
"""
from __future__ import annotations

import argparse

import numpy as np

from model.analysis import Analyzer
from model.labels import Labels
from model.leds import detect_leds
from model.puppet import PuppetChain, training_spread
from model.regions import Template
from model.smoothing import added_latency_ms, state_switches_per_minute
from model.synth import make_calibration_session, make_performance
from model.training import train_all
from model.warp import PoseNormaliser
from tests.test_accuracy import score

FPS = 30.0
STRENGTHS = (0.0, 0.25, 0.5, 0.75, 1.0)


def truth_muscles(truth: np.ndarray, template: Template) -> np.ndarray:
    cols = []
    for region in template.regions:
        muscles = np.array(region.muscles)
        t = truth[:, muscles]
        cols.append(np.where(t.max(axis=1) > 0, muscles[t.argmax(axis=1)], -1))
    return np.stack(cols, axis=1)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    session = make_calibration_session(seed=0)
    template = Template.from_dict(session.regions)
    labels = Labels.from_dict(session.labels)
    reference = detect_leds(session.frames[labels.neutral_frame])
    normaliser = PoseNormaliser(reference, template.frame_size, 3)
    models = train_all(session.frames, template, labels, normaliser, "ica")
    regions = [(r.name, tuple(r.muscles)) for r in template.regions]
    names = template.names()
    runs = []
    for seed in args.seeds:
        performance = make_performance(seed=seed, n_frames=args.frames, head_motion=True,
                                       lighting_change=True, noise_sigma=2.0)
        raw = Analyzer(reference, template, models).analyze_source(performance.frames)
        runs.append((performance.truth, raw))
    chain = PuppetChain(regions, {}, FPS, {n: training_spread(models[n]) for n in names})
    right, wrong = [], []
    for truth, raw in runs:
        true = truth_muscles(truth, template)
        for i, r in enumerate(raw):
            confidence = chain.confidence(r)
            for j, n in enumerate(names):
                (right if r.regions[n].muscle == true[i, j] else wrong).append(confidence[n])
    print(f"confidence: mean {np.mean(right):.3f} on correct CR-frames ({len(right)}), "
          f"{np.mean(wrong):.3f} on wrong ones ({len(wrong)})")
    truth_flicker = np.mean([state_switches_per_minute(truth_muscles(t, template), FPS)
                             for t, _ in runs])
    print(f"truth: {truth_flicker:.1f} switches/CR/min; {len(runs)} performances x "
          f"{args.frames} frames")
    print("| strength | latency (ms) | flicker (switches/CR/min) | accuracy | MAE | neutral FP |")
    print("|---|---|---|---|---|---|")
    for strength in STRENGTHS:
        rows = []
        for truth, raw in runs:
            chain = PuppetChain(regions, {"smoothing": {n: strength for n in names}}, FPS)
            results = list(chain.process_all(raw))
            muscles = np.array([[r.regions[n].muscle for n in names] for r in results])
            rows.append((state_switches_per_minute(muscles, FPS), *score(results, truth, template)))
        flicker, accuracy, mae, fp = np.mean(rows, axis=0)
        print(f"| {strength:.2f} | {added_latency_ms(strength, FPS):.0f} | {flicker:.1f} | "
              f"{accuracy:.3f} | {mae:.3f} | {fp:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
