"""The photographed-face benchmark in small (tests/bench_realface.py prints the full table):
a short calibration and performance of tests/realface.py through mp4 and the real CLI, with
head sway, a lighting change, camera noise; then the states CSV is scored."""
from __future__ import annotations

import numpy as np
import pytest

from model.analysis import read_states_csv
from model.leds import detect_leds
from model.regions import Template
from tests.bench_realface import coart, lost_frames, score
from tests.realface import FaceRig, calibration, performance, write_bench_files


@pytest.fixture(scope="module")
def rig():
    return FaceRig()


def test_leds_lie_outside_every_region_and_are_found(rig):
    template = Template.from_dict(rig.regions())
    template.validate()
    leds = rig.leds()
    for region in template.regions:
        mask = region.mask(template.frame_size)
        assert not mask[np.round(leds[:, 1]).astype(int), np.round(leds[:, 0]).astype(int)].any(), region.name
    found = detect_leds(rig.render(np.zeros(16)))
    assert found is not None and np.abs(found - leds).max() < 0.5


def test_every_muscle_changes_only_its_own_region(rig):
    template = Template.from_dict(rig.regions())
    neutral = rig.expression(np.zeros(16))
    for region in template.regions:
        inside = region.mask(template.frame_size)
        for muscle in region.muscles:
            state = np.zeros(16)
            state[muscle] = 1.0
            change = np.abs(rig.expression(state) - neutral)
            assert change[inside].mean() > 2.0, (region.name, muscle)
            others = [r for r in template.regions if r.name != region.name]
            for other in others:
                assert change[other.mask(template.frame_size)].mean() < 0.5 * change[inside].mean(), \
                    (muscle, other.name)


@pytest.mark.timeout(120)
def test_cli_recognises_a_held_out_performance_of_the_photographed_face(rig, tmp_path):
    calib = calibration(rig, seed=0, reps=3)
    perf = performance(rig, seed=1, n_frames=240)
    files = write_bench_files(tmp_path, rig, calib, perf)
    project, out = tmp_path / "face.coart", tmp_path / "states.csv"
    coart("new", project, "--video", files["TRAIN.mp4"], "--labels", files["labels.json"],
          "--regions", files["regions.json"])
    coart("train", project)
    coart("analyze", project, files["PERF.mp4"], "--out", out)
    _, states = read_states_csv(out)
    figures = score(states, perf.truth, lost_frames(out))
    print(figures)
    assert figures["lost"] == 0
    assert figures["accuracy"] >= 0.9
    assert figures["mae"] <= 0.1
    assert figures["neutral_fp"] <= 0.1
