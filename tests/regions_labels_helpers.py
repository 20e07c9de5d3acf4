"""A small real project for the Regions and Labels page tests: the synthetic calibration session
with one take per gesture (357 frames), written once per test session, and a fresh project
folder per test."""
from __future__ import annotations

import functools
import tempfile
from pathlib import Path

from model.frames import write_video
from model.labels import Labels
from model.project import Project
from model.regions import Template
from model.synth import make_calibration_session


@functools.cache
def session_files() -> tuple[Path, dict, dict]:
    """(video, labels dict, regions dict) of a one-take-per-gesture calibration session."""
    folder = Path(tempfile.mkdtemp(prefix="coart-pages-"))
    session = make_calibration_session(seed=0, reps=1)
    video = folder / "calib.mp4"
    write_video(video, session.frames, 30.0)
    return video, session.labels, session.regions


def make_project(folder: Path, *, labelled: bool = True) -> Project:
    video, labels, regions = session_files()
    return Project.create(folder / "test.coart", video,
                          labels=Labels.from_dict(labels) if labelled else None,
                          regions=Template.from_dict(regions))
