"""Markerless registration beside the LED one on the photographed face (tests/realface.py),
through the real CLI: `coart new --registration leds|markerless`, `coart train`, `coart analyze`
on mp4 files, the states CSV scored against the ground truth (tests/bench_realface.py's score).

The two methods see the same performances (same seeds, sway, lighting, noise); the markerless
videos are rendered without the glasses' LED blobs.

    .venv/bin/python -m tests.bench_markerless [--configs steady,base,hard,mirror,subtle,sway,covered]
                                               [--registrations leds,markerless]

Besides the scores it prints the registration error of the markerless track against the rig's
true head pose: the median and maximum distance (px) of the four reference points (the face
box's corners, i.e. points on the face's outline) on the performance.

Measured (ica, 2-core machine under load; steady = no lighting change, covered = a card over the
whole face for frames 200-239):

    config   registration accuracy    MAE neutFP lost reg px med/max
    steady   leds            1.000  0.031  0.036    0
    steady   markerless      1.000  0.027  0.012    0   0.077/ 0.203
    base     leds            1.000  0.030  0.032    0
    base     markerless      1.000  0.027  0.014    0   0.077/ 0.339
    hard     leds            1.000  0.039  0.013    0
    hard     markerless      1.000  0.033  0.009    0   0.086/ 0.309
    mirror   leds            0.999  0.033  0.023    0
    mirror   markerless      1.000  0.029  0.022    0   0.072/ 0.365
    subtle   leds            0.997  0.056  0.002    0
    subtle   markerless      1.000  0.050  0.004    0   0.077/ 0.318
    sway     leds            1.000  0.029  0.018    0
    sway     markerless      1.000  0.027  0.020    0   0.092/ 0.383
    covered  leds            0.972  0.054  0.091   40
    covered  markerless      0.972  0.052  0.089   40   0.096/ 0.219
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from model.analysis import read_states_csv
from model.frames import open_source
from model.project import Project
from model.registration import registrar_for, track_frames
from tests.bench_realface import CONFIGS as LED_CONFIGS
from tests.bench_realface import Config, coart, lost_frames, score
from tests.realface import FaceRig, calibration, performance, write_bench_files

CONFIGS = {"steady": Config("steady", {}, light_change=0.0), **LED_CONFIGS,
           "sway": Config("sway", {}, sway=2.5, seed=11),   # roll ~10 degrees, shifts ~15 px
           "covered": Config("covered", {}, seed=13)}
# Performance frames in which a card covers the face (and the glasses) completely.
COVERED = {"covered": range(200, 240)}


def cover(frames: np.ndarray, which: range, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    for i in which:
        frames[i, :, 30:290] = np.clip(rng.normal(95, 2.5, (frames.shape[1], 260)), 0, 255)


def registration_error(project_path: Path, video: Path, poses) -> tuple[float, float]:
    """(median, max) over registered frames of the largest reference-point error, px."""
    project = Project.open(project_path)
    source = open_source(video)
    try:
        track = track_frames(registrar_for(project), iter(source), count=len(source))
    finally:
        source.close()
    reference = project.led_reference
    errors = []
    for i, pose in enumerate(poses):
        if not np.isfinite(track.points[i]).all():
            continue
        A = FaceRig._pose_matrix(pose)
        errors.append(np.abs(track.points[i] - (reference @ A[:, :2].T + A[:, 2])).max())
    return float(np.median(errors)), float(np.max(errors))


def run_config(config: Config, registrations: list[str], folder: Path, method: str = "ica"):
    rows = []
    for registration in registrations:
        rig = FaceRig(**config.rig, glasses=registration == "leds")
        calib = calibration(rig, seed=config.seed - 1, sway=config.sway)
        perf = performance(rig, seed=config.seed, sway=config.sway,
                           light_change=config.light_change, noise_sigma=config.noise_sigma)
        cover(perf.frames, COVERED.get(config.name, range(0)))
        where = folder / config.name / registration
        files = write_bench_files(where, rig, calib, perf)
        project, out = where / "face.coart", where / "states.csv"
        start = time.perf_counter()
        coart("new", project, "--video", files["TRAIN.mp4"], "--labels", files["labels.json"],
              "--regions", files["regions.json"], "--registration", registration, "--force")
        coart("train", project, "--method", method)
        coart("analyze", project, files["PERF.mp4"], "--out", out)
        seconds = time.perf_counter() - start
        _, states = read_states_csv(out)
        figures = score(states, perf.truth, lost_frames(out))
        if registration == "markerless":
            figures["reg_median"], figures["reg_max"] = registration_error(
                project, files["PERF.mp4"], perf.poses)
        rows.append((registration, figures, seconds))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", default=",".join(CONFIGS))
    parser.add_argument("--registrations", default="leds,markerless")
    parser.add_argument("--method", default="ica")
    parser.add_argument("--keep", help="write the files into this folder instead of a temporary one")
    args = parser.parse_args(argv)
    print(f"{'config':8} {'registration':12} {'accuracy':>8} {'MAE':>6} {'neutFP':>6} {'lost':>4} "
          f"{'reg px med/max':>14} {'time s':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep or tmp)
        for name in args.configs.split(","):
            for registration, s, seconds in run_config(CONFIGS[name], args.registrations.split(","),
                                                       folder, args.method):
                reg = (f"{s['reg_median']:6.3f}/{s['reg_max']:6.3f}" if "reg_median" in s
                       else f"{'':14}")
                print(f"{name:8} {registration:12} {s['accuracy']:8.3f} {s['mae']:6.3f} "
                      f"{s['neutral_fp']:6.3f} {s['lost']:4d} {reg:>14} {seconds:6.1f}", flush=True)


if __name__ == "__main__":
    main()
