"""A tiny calibration session (one smile take, 40 frames) for the Project-level tests."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import json

import pytest

from model.frames import write_video
from model.synth import SyntheticActor

N_FRAMES = 40
SMILE = (9, 10)  # zygomatic_left / right
LABELS = {"neutral_frame": 0, "segments": [
    {"gesture": "smile", "phase": "positive", "start": 10, "end": 19},
    {"gesture": "smile", "phase": "apex", "start": 20, "end": 24},
    {"gesture": "smile", "phase": "negative", "start": 25, "end": 34},
]}


def smile_states() -> np.ndarray:
    states = np.zeros((N_FRAMES, 16), np.float32)
    ramp = np.concatenate([np.arange(1, 11) / 10, np.ones(5), np.arange(9, -1, -1) / 10])
    for m in SMILE:
        states[10:35, m] = ramp
    return states


def write_tiny_session(folder: Path) -> tuple[Path, dict]:
    """(video path, regions dict) of a 40-frame synthetic smile."""
    actor = SyntheticActor(seed=0)
    frames = np.stack([actor.render(s) for s in smile_states()])
    video = folder / "calib.mp4"
    write_video(video, frames, 25.0)
    return video, actor.regions()


MOUTH = ("CR5", "CR6")


@pytest.fixture(scope="module", name="session")
def mouth_session(tmp_path_factory):
    """(video, template of the two mouth CRs, folder with labels.json and regions.json): the
    tiny session the storage tests build projects from."""
    from model.regions import Template
    folder = tmp_path_factory.mktemp("session")
    video, regions = write_tiny_session(folder)
    template = Template.from_dict(regions)
    template.regions = [template.region(n) for n in MOUTH]
    (folder / "labels.json").write_text(json.dumps(LABELS))
    (folder / "regions.json").write_text(json.dumps(template.to_dict()))
    return video, template, folder
