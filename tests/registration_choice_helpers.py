"""A project whose session video shows the photographed face of tests/realface.py WITH the LED
glasses, so both registration methods work on it (issue 14: the method chosen on Capture), and
stand-in trained models to watch the rule drop and undo bring back."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from model.catalogue import N_MUSCLES
from model.frames import write_video
from model.project import Project
from model.synth import HeadPose
from model.training import RegionModel
from tests.realface import FaceRig, Light

N_FRAMES = 12


def face_with_glasses_session(folder: Path) -> tuple[Path, Path]:
    """(video, regions.json): a slowly swaying head with the glasses, frame 0 neutral."""
    folder.mkdir(parents=True, exist_ok=True)
    rig = FaceRig(glasses=True)
    rng = np.random.default_rng(3)
    frames = np.stack([rig.render(np.zeros(N_MUSCLES), HeadPose(0.1 * i, 0.2 * i, -0.1 * i, 1.0),
                                  Light(), rng, 1.0) for i in range(N_FRAMES)])
    video, regions = folder / "calib.mp4", folder / "regions.json"
    write_video(video, frames, 25.0)
    regions.write_text(json.dumps(rig.regions()), encoding="utf-8")
    return video, regions


def stand_in_model(region: str) -> RegionModel:
    """A minimal in-memory model (enough for the rule; never trained, never saved)."""
    n = 4
    return RegionModel(region=region, method="pixels", pixel_index=np.arange(n, dtype=np.int64),
                       M=np.zeros((0, n), np.float32), basis=np.zeros((n, 0), np.float32),
                       signatures=np.zeros((1, 0), np.float32), muscle=np.full(1, -1, np.int16),
                       intensity=np.zeros(1, np.float32), take=np.zeros(1, np.int16))


def face_project(folder: Path, files: tuple[Path, Path], registration: str = "leds") -> Project:
    """A project on the session above with a stand-in model for every CR."""
    video, regions = files
    project = Project.create(folder / "face.coart", video, regions=regions,
                             registration=registration)
    project.replace_models({name: stand_in_model(name) for name in project.template.names()},
                           reports={name: {"accuracy": 1.0} for name in project.template.names()})
    return project
