"""Measurement (not a test): state accuracy with and without a co-articulation pseudo-muscle
(issue 16 §6) on the synthetic actor.

    PYTHONPATH=$PWD .venv/bin/python -m tests.bench_pseudo [--frames 900] [--seeds 1 2] [--method ica]

One calibration session includes, after the nine gestures, the combination gesture
"smile+cheek_pinch" (zygomatic and risorius together on each side), six takes labelled like
any other. Two models are trained on the same video and labels:
- with the pseudo-muscle: CR5 holds "zygomatic_left+risorius_left", CR6 the right pair;
- without: the default template (the combination takes are then neither a state nor neutral
  of CR5/CR6, as if they had not been labelled).
Both analyse the same held-out performances (head sway, a lighting change, camera noise 2.0)
in which CR5 and CR6 also perform the combination (model.synth make_performance
combinations=...), and a performance without any combination.

Per CR-frame the true state is the set of the CR's muscles that are on, the predicted one the
set the state vector turns on. Accuracy: the share of truly active CR-frames whose predicted set
is the true one (all of them; the combination ones; the single-muscle ones); "a component" on
combination frames counts a prediction of one of its muscles as right. Intensity MAE over the
truly active muscles (one predicted off counts as 0); neutral false positives: the share of
truly neutral CR-frames where some muscle is predicted (tests/test_accuracy.score's rules).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from model.analysis import Analyzer
from model.labels import Labels
from model.leds import detect_leds
from model.regions import Template
from model.synth import make_calibration_session, make_performance
from model.training import train_all
from model.warp import PoseNormaliser

WIDE_SMILE = "smile+cheek_pinch"


def without_combinations(regions: dict) -> dict:
    return {**regions, "regions": [{k: v for k, v in r.items() if k != "combinations"}
                                   for r in regions["regions"]]}


def score(results, truth: np.ndarray, template: Template) -> dict:
    states = np.stack([r.state for r in results])
    counts = dict.fromkeys(("active", "hit", "combo", "combo_hit", "combo_part", "single",
                            "single_hit", "neutral", "false_positive"), 0)
    for region in template.regions:
        muscles = np.array(region.muscles)
        on_true, on_pred = truth[:, muscles] > 0, states[:, muscles] > 0
        n_true = on_true.sum(axis=1)
        same = (on_true == on_pred).all(axis=1)
        active, combo, single = n_true > 0, n_true > 1, n_true == 1
        counts["active"] += int(active.sum())
        counts["hit"] += int((same & active).sum())
        counts["combo"] += int(combo.sum())
        counts["combo_hit"] += int((same & combo).sum())
        counts["combo_part"] += int(((on_true & on_pred).any(axis=1) & combo).sum())
        counts["single"] += int(single.sum())
        counts["single_hit"] += int((same & single).sum())
        counts["neutral"] += int((~active).sum())
        counts["false_positive"] += int((on_pred.any(axis=1) & ~active).sum())
    on = truth > 0
    counts["abs_error"] = float(np.abs(states[on] - truth[on]).sum())
    counts["n_on"] = int(on.sum())
    return counts


def summary(counts: list[dict]) -> dict:
    total = {k: sum(c[k] for c in counts) for k in counts[0]}

    def share(a, b):
        return total[a] / total[b] if total[b] else float("nan")
    return {"accuracy": share("hit", "active"), "combination": share("combo_hit", "combo"),
            "component": share("combo_part", "combo"), "single": share("single_hit", "single"),
            "mae": total["abs_error"] / max(total["n_on"], 1),
            "neutral_fp": share("false_positive", "neutral"), "combo_frames": total["combo"],
            "active_frames": total["active"]}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=900)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--method", default="ica")
    args = parser.parse_args()
    t0 = time.perf_counter()
    session = make_calibration_session(seed=0, combinations=(WIDE_SMILE,))
    labels = Labels.from_dict(session.labels)
    reference = detect_leds(session.frames[labels.neutral_frame])
    templates = {"with pseudo-muscle": Template.from_dict(session.regions),
                 "without": Template.from_dict(without_combinations(session.regions))}
    analyzers = {}
    for name, template in templates.items():
        labels.check(len(session.frames), template)
        normaliser = PoseNormaliser(reference, template.frame_size, 3)
        models = train_all(session.frames, template, labels, normaliser, args.method)
        analyzers[name] = Analyzer(reference, template, models)
    performances = {"with combinations": [make_performance(seed=s, n_frames=args.frames,
                                                           combinations=(WIDE_SMILE,))
                                          for s in args.seeds],
                    "without combinations": [make_performance(seed=args.seeds[0],
                                                              n_frames=args.frames)]}
    print(f"calibration: {len(session.frames)} frames (9 gestures + {WIDE_SMILE}, 6 takes each); "
          f"method {args.method}; performances: seeds {args.seeds} x {args.frames} frames")
    print("| performance | model | active accuracy | combination frames | combination: a component "
          "| single-muscle frames | intensity MAE | neutral FP |")
    print("|---|---|---|---|---|---|---|---|")
    for perf_name, perfs in performances.items():
        for name, analyzer in analyzers.items():
            counts = []
            for p in perfs:
                analyzer.reset()
                counts.append(score(analyzer.analyze_source(p.frames), p.truth, templates[name]))
            s = summary(counts)
            combo = (f"{s['combination']:.3f} ({s['combo_frames']})" if s["combo_frames"] else "-")
            part = f"{s['component']:.3f}" if s["combo_frames"] else "-"
            print(f"| {perf_name} | {name} | {s['accuracy']:.3f} ({s['active_frames']}) | {combo} "
                  f"| {part} | {s['single']:.3f} | {s['mae']:.3f} | {s['neutral_fp']:.3f} |")
    print(f"({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
