"""Benchmark on the photographed face (tests/realface.py) through the real CLI, the way a hidden
held-out benchmark drives the engine: `coart new/train/analyze` on mp4 files, then the states CSV
is scored against the ground truth.

    .venv/bin/python -m tests.bench_realface [--methods ica,pca,pixels] [--configs base,hard,mirror]
                                             [--labels engine|technician]

--labels technician trains on labels as a person marks a real session (tests/realface.py
calibration: eased rises and falls, segment edges a few frames off the true phases); the default
"engine" labels are exactly the engine's own linear rule.

Scores per configuration and method:
- accuracy: over every CR and frame where the CR's true largest intensity > ACTIVE, the share
  whose predicted muscle is the true one;
- MAE: mean |predicted - true| intensity of the active muscles (true > ACTIVE; a muscle predicted
  absent counts as 0);
- neutral FP: over every CR and frame where the CR is truly neutral (all its muscles 0), the share
  with some muscle predicted (these three over the frames where the LEDs are visible);
- lost: frames flagged `lost`; lost_vis: of those, frames where the LEDs were visible;
  dark: frames of the blackout (if any) that were flagged `lost`, of how many.

The LED configurations (issue 9) are the footage a real session gives: `floor` LEDs near the
paper's area floor with soft edges, `skin` one LED on a bright patch of skin, `occluded` an LED
hidden on the neutral frame (the project is created from the technician's seeds), `blackout`
every LED dark for 40 frames of the performance.
"""
from __future__ import annotations

import argparse
import contextlib
import csv
import io
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.cli import main as coart_main
from model.analysis import read_states_csv
from tests.realface import LABELLINGS, REGION_MUSCLES, FaceRig, calibration, performance, write_bench_files

ACTIVE = 0.25


@dataclass(frozen=True)
class Config:
    name: str
    rig: dict             # FaceRig keyword arguments
    sway: float = 1.0
    light_change: float = 1.0
    noise_sigma: float = 2.5
    seed: int = 1
    hidden_at_start: tuple[int, int] | None = None   # (LED, frames) occluded in calibration
    dark: tuple[int, int] | None = None               # performance frames with every LED off


CONFIGS = {
    "base": Config("base", {}),
    "hard": Config("hard", {"response": 0.8}, sway=1.6, light_change=1.8, noise_sigma=5.0),
    "mirror": Config("mirror", {"mirror": True, "zoom": 0.92, "shift": (4.0, -3.0)}, seed=7),
    "subtle": Config("subtle", {"strength": 0.5, "response": 0.8}, noise_sigma=4.0, seed=3),
    "floor": Config("floor", {"led_sigma": 5.0, "led_gain": 1.3}, seed=5),
    "skin": Config("skin", {"bright_skin": (2, 6.0, 0.0, 60.0, 6.0)}, seed=9),
    "occluded": Config("occluded", {}, hidden_at_start=(1, 6), seed=11),
    "blackout": Config("blackout", {"led_sigma": 5.0, "led_gain": 1.3}, dark=(200, 240), seed=13),
}


def coart(*args) -> None:
    """`coart ARGS` in-process; raises with its stderr when it fails."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = coart_main([str(a) for a in args])
    if code != 0:
        raise RuntimeError(f"coart {' '.join(map(str, args))} failed ({code}): {err.getvalue().strip()}")


def score(states: np.ndarray, truth: np.ndarray, lost: np.ndarray | None = None,
          dark: tuple[int, int] | None = None) -> dict:
    """The figures of the module docstring; with a blackout (`dark`), accuracy, MAE and neutral
    FP are over the frames where the LEDs are visible (the dark ones are scored by `dark_lost`)."""
    lost = np.zeros(len(truth), bool) if lost is None else lost
    visible = np.ones(len(truth), bool)
    if dark is not None:
        visible[dark[0]:dark[1]] = False
    states, seen = states[visible], truth[visible]
    hits = active_total = false_pos = neutral_total = 0
    for muscles in REGION_MUSCLES.values():
        t, p = seen[:, muscles], states[:, muscles]
        active = t.max(axis=1) > ACTIVE
        hits += int(((p.argmax(axis=1) == t.argmax(axis=1)) & (p.max(axis=1) > 0))[active].sum())
        active_total += int(active.sum())
        neutral = t.max(axis=1) == 0
        false_pos += int((p.max(axis=1) > 0)[neutral].sum())
        neutral_total += int(neutral.sum())
    active_muscles = seen > ACTIVE
    return {"accuracy": hits / max(active_total, 1),
            "mae": float(np.abs(states[active_muscles] - seen[active_muscles]).mean()),
            "neutral_fp": false_pos / max(neutral_total, 1),
            "lost": int(lost.sum()), "lost_visible": int((lost & visible).sum()),
            "dark_lost": int((lost & ~visible).sum()), "dark": int((~visible).sum())}


def lost_frames(csv_path: Path) -> np.ndarray:
    with open(csv_path, newline="", encoding="utf-8") as f:
        return np.array([row["led_status"] == "lost" for row in csv.DictReader(f)])


def run_config(config: Config, methods: list[str], folder: Path, labelling: str = "engine"
               ) -> list[tuple[str, dict, float]]:
    rig = FaceRig(**config.rig)
    calib = calibration(rig, seed=config.seed - 1, sway=config.sway, labelling=labelling,
                        hidden_at_start=config.hidden_at_start)
    perf = performance(rig, seed=config.seed, sway=config.sway, light_change=config.light_change,
                       noise_sigma=config.noise_sigma, dark=config.dark)
    files = write_bench_files(folder / config.name, rig, calib, perf)
    rows = []
    for method in methods:
        project = folder / config.name / f"{method}.coart"
        out = folder / config.name / f"{method}.csv"
        start = time.perf_counter()
        seeds = []
        if config.hidden_at_start is not None:  # the technician clicks the four LEDs
            seeds = ["--seed-leds", " ".join(f"{x:.1f},{y:.1f}" for x, y in rig.leds(calib.poses[0]))]
        coart("new", project, "--video", files["TRAIN.mp4"], "--labels", files["labels.json"],
              "--regions", files["regions.json"], "--force", *seeds)
        coart("train", project, "--method", method)
        coart("analyze", project, files["PERF.mp4"], "--out", out)
        _, states = read_states_csv(out)
        rows.append((method, score(states, perf.truth, lost_frames(out), config.dark),
                     time.perf_counter() - start))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="ica,pca,pixels")
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--labels", default="engine", choices=LABELLINGS,
                        help="how the calibration is labelled (default: engine)")
    parser.add_argument("--keep", help="write the files into this folder instead of a temporary one")
    args = parser.parse_args(argv)
    print(f"{'config':8} {'method':7} {'accuracy':>8} {'MAE':>6} {'neutFP':>6} {'lost':>4} "
          f"{'lostvis':>7} {'dark':>7} {'time s':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        for name in args.configs.split(","):
            try:
                rows = run_config(CONFIGS[name], args.methods.split(","), folder, args.labels)
            except RuntimeError as err:  # e.g. coart new cannot find the LEDs: a result too
                print(f"{name:8} failed: {err}", flush=True)
                continue
            for method, s, seconds in rows:
                dark = f"{s['dark_lost']}/{s['dark']}" if s["dark"] else "-"
                print(f"{name:8} {method:7} {s['accuracy']:8.3f} {s['mae']:6.3f} "
                      f"{s['neutral_fp']:6.3f} {s['lost']:4d} {s['lost_visible']:7d} {dark:>7} "
                      f"{seconds:6.1f}", flush=True)


if __name__ == "__main__":
    main()
