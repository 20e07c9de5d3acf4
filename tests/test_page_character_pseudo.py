"""The Character page with a pseudo-muscle (issue 16 §6): the grid has a row for the
combination, populate fills it, clicking a cell of it targets that state and the live
composite shows it. PSEUDO_SHOTS=DIR saves a screenshot."""
from __future__ import annotations

import os

import numpy as np
import pytest
from PySide6.QtCore import Qt

from app.pages import Page
from app.pages.character import CharacterPage
from app.window import MainWindow
from model.catalogue import pseudo_id
from model.frames import write_video
from model.labels import Labels
from model.populate import populate_character
from model.project import Project
from model.regions import Template, load_default_template
from model.settings import AppSettings
from model.synth import SyntheticActor
from tests.test_page_character import Answers, DiscardOnClose

pytestmark = pytest.mark.gui
LEFT_WIDE = pseudo_id((9, 11))


@pytest.fixture(scope="module")
def wide_smile_project(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pseudo_page")
    ramp = np.concatenate([np.arange(1, 11) / 10, np.ones(5), np.arange(9, -1, -1) / 10])
    states = np.zeros((80, 16), np.float32)
    states[10:35, [9, 10]] = ramp[:, None]
    states[45:70, [9, 10, 11, 12]] = ramp[:, None]
    actor = SyntheticActor(seed=0)
    write_video(folder / "calib.mp4", np.stack([actor.render(s) for s in states]), 25.0)
    segments = [{"gesture": g, "phase": phase, "start": start + a, "end": start + b}
                for g, start in (("smile", 10), ("smile+cheek_pinch", 45))
                for phase, a, b in (("positive", 0, 9), ("apex", 10, 14), ("negative", 15, 24))]
    d = load_default_template().to_dict()
    d["regions"] = [r for r in d["regions"] if r["name"] in ("CR5", "CR6")]
    d["regions"][0]["combinations"] = ["zygomatic_left+risorius_left"]
    project = Project.create(folder / "p.coart", folder / "calib.mp4",
                             labels=Labels.from_dict({"neutral_frame": 0, "segments": segments}),
                             regions=Template.from_dict(d))
    populate_character(project, "wide", levels=3)
    project.save()
    return folder / "p.coart"


def test_the_grid_shows_and_targets_the_pseudo_muscle(qtbot, wide_smile_project, tmp_path):
    project = Project.open(wide_smile_project)
    project.save(tmp_path / "p.coart")
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=DiscardOnClose(),
                     page_factory=lambda key: CharacterPage(dialogs=Answers())
                     if key == "character" else Page())
    qtbot.addWidget(win)
    win.resize(1280, 800)
    win.show()
    win.set_project(project)
    win.show_page("character")
    page = win.pages["character"]
    state = ("CR5", LEFT_WIDE, 2)
    assert state in page.grid.states()
    assert page.grid.is_filled(*state)        # populate cut it from the wide smile's frames
    cell = page.grid.cell_rect(*state)
    qtbot.mouseClick(page.grid.surface, Qt.MouseButton.LeftButton, pos=cell.center())
    assert page.target == state
    qtbot.waitUntil(lambda: "CR5 zygomatic_left+risorius_left" in page.preview.caption())
    if os.environ.get("PSEUDO_SHOTS"):
        win.grab().save(os.path.join(os.environ["PSEUDO_SHOTS"], "character_pseudo.png"))
