"""A small calibration project for the Capture and Train page tests: three smile takes on the
synthetic actor (75 frames), with only the two CRs a smile moves (CR5, CR6) in its template."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from app.pages.base import Page
from app.window import Dialogs, MainWindow
from model.frames import write_video
from model.labels import Labels
from model.project import Project
from model.regions import Template
from model.settings import AppSettings
from model.synth import SyntheticActor

SMILE = (9, 10)
LEAD_IN, RISE, HOLD, FALL, GAP, TAKES = 9, 6, 4, 6, 6, 3
SMILE_REGIONS = ("CR5", "CR6")


def smile_session() -> tuple[np.ndarray, dict, dict]:
    """(frames (n, 240, 320) uint8, labels dict, regions dict with CR5 and CR6)."""
    actor = SyntheticActor(seed=0)
    ramp = np.concatenate([np.arange(1, RISE + 1) / RISE, np.ones(HOLD),
                           np.arange(FALL, 0, -1) / (FALL + 1), np.zeros(GAP)])
    levels = np.concatenate([np.zeros(LEAD_IN)] + [ramp] * TAKES)
    states = np.zeros((len(levels), 16), np.float32)
    states[:, list(SMILE)] = levels[:, None]
    frames = np.stack([actor.render(s) for s in states])
    segments = []
    for take in range(TAKES):
        start = LEAD_IN + take * len(ramp)
        for phase, length in (("positive", RISE), ("apex", HOLD), ("negative", FALL)):
            segments.append({"gesture": "smile", "phase": phase, "start": start,
                             "end": start + length - 1})
            start += length
    regions = actor.regions()
    regions["regions"] = [r for r in regions["regions"] if r["name"] in SMILE_REGIONS]
    return frames, {"neutral_frame": 0, "segments": segments}, regions


def make_smile_project(folder: Path, frames: np.ndarray, labels: dict, regions: dict) -> Project:
    video = folder / "smile.mp4"
    write_video(video, frames, 25.0)
    return Project.create(folder / "smile.coart", video, labels=Labels.from_dict(labels),
                          regions=Template.from_dict(regions))


class DiscardOnClose(Dialogs):
    """A window whose close discards unsaved changes without asking (the test is over)."""

    def ask_save_changes(self, parent, name):
        return "discard"


def window_on_page(qtbot, project, key: str, page_class):
    """A shown MainWindow holding `project` whose only real page is `page_class`, on that page."""
    win = MainWindow(AppSettings(), dialogs=DiscardOnClose(),
                     page_factory=lambda k: page_class() if k == key else Page())
    qtbot.addWidget(win)
    win.resize(1300, 800)
    win.set_project(project)
    win.show_page(key)
    win.show()
    qtbot.waitExposed(win)
    return win
