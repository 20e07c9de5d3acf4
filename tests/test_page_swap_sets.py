"""Swap sets on the Character page (issue 16 §1), driven as an artist would: create a set for
the eye CRs, paint one of its states (the base sample stays), rename, change its CRs, delete —
each one undo step."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt

from tests.test_page_character import (choose, click_state, page_of, saved_project,  # noqa: F401
                                       stroke_across, window)

pytestmark = pytest.mark.gui
EYES = ["CR3", "CR4"]                  # palpebral_left / right act in these
EYE_STATE = ("CR3", 6, 4)              # palpebral_left, level 4: the eye closed


def shoot(widget, name: str) -> Path:
    folder = Path("/tmp/h-swap")
    folder.mkdir(parents=True, exist_ok=True)
    widget.grab().save(str(folder / name))
    return folder / name


def new_set(qtbot, page, name: str, regions) -> None:
    panel = page.swap_panel
    panel.choose(None)
    panel.set_checked_regions(regions)
    panel.name_edit.setText(name)
    qtbot.mouseClick(panel.new_button, Qt.MouseButton.LeftButton)


def test_create_a_swap_set_paint_it_and_undo_removes_it(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    pip = page.base_character()
    base_before = pip.samples[EYE_STATE].copy()
    steps = window.undo_stack.count()
    new_set(qtbot, page, "surprised", EYES)
    assert list(pip.swap_sets) == ["surprised"] and pip.swap_set("surprised").regions == tuple(EYES)
    assert window.undo_stack.count() == steps + 1
    # the grid now shows the set: its CRs only, all empty (they fall back to the base)
    assert page.swap_name == "surprised" and page.swap_panel.editing() == "surprised"
    assert {s[0] for s in page.character().states()} == set(EYES)
    assert page.grid.fill_count("CR3") == (0, 8)
    click_state(qtbot, page, EYE_STATE)
    assert "swap set surprised" in page.target_label.text()
    page.canvas.set_colour((255, 0, 0))
    page.canvas.set_brush_size(8)
    stroke_across(qtbot, page)
    painted = pip.swap_set("surprised").samples[EYE_STATE]
    assert np.any(painted[..., 3] > 0) and page.grid.is_filled(*EYE_STATE)
    np.testing.assert_array_equal(pip.samples[EYE_STATE], base_before)   # base untouched
    assert window.undo_stack.count() == steps + 2
    shoot(window, "character_swap_set.png")

    # an import into another state of the set: one undo step, the base untouched
    other = ("CR4", 7, 1)
    _, _, w, h = pip.rects["CR4"]
    green = np.zeros((h, w, 4), np.uint8)
    green[..., 1], green[..., 3] = 200, 255
    page.import_image(other, green, "green.png")
    np.testing.assert_array_equal(pip.swap_set("surprised").samples[other], green)
    assert not np.array_equal(pip.samples[other], green) and page.grid.is_filled(*other)
    window.undo_stack.undo()
    assert other not in pip.swap_set("surprised").samples
    # start a state of the set from its base sample: one undo step
    third = ("CR3", 4, 2)
    click_state(qtbot, page, third)
    qtbot.mouseClick(page.swap_panel.copy_base_button, Qt.MouseButton.LeftButton)
    np.testing.assert_array_equal(pip.swap_set("surprised").samples[third], pip.samples[third])
    assert page.grid.is_filled(*third)
    window.undo_stack.undo()
    assert third not in pip.swap_set("surprised").samples
    click_state(qtbot, page, EYE_STATE)
    window.undo_stack.undo()                                     # the stroke
    assert EYE_STATE not in pip.swap_set("surprised").samples
    window.undo_stack.undo()                                     # the new set
    assert pip.swap_sets == {}
    assert page.swap_name is None and page.swap_panel.editing() is None
    assert page.grid.fill_count("CR5")[0] > 0                    # the base grid again
    window.undo_stack.redo()
    assert list(pip.swap_sets) == ["surprised"]


def test_rename_change_crs_and_delete_are_undoable(qtbot, window):
    page = page_of(window)
    choose(page, "pip (bundled)")
    pip = page.base_character()
    new_set(qtbot, page, "surprised", EYES)
    _, _, w, h = pip.rects["CR4"]
    pip.set_swap_sample("surprised", "CR4", 7, 2, np.full((h, w, 4), 90, np.uint8))
    panel = page.swap_panel
    # a bad name: one clear message, nothing changed
    steps = window.undo_stack.count()
    panel.name_edit.setText("no/slash")
    qtbot.mouseClick(panel.rename_button, Qt.MouseButton.LeftButton)
    assert window.undo_stack.count() == steps and window.errors
    assert "swap set name" in window.errors[-1]
    panel.name_edit.setText("wide")
    qtbot.mouseClick(panel.rename_button, Qt.MouseButton.LeftButton)
    assert list(pip.swap_sets) == ["wide"] and panel.editing() == "wide"
    # uncheck CR4: its samples go, undo brings them back
    panel.region_list.findItems("CR4", Qt.MatchFlag.MatchExactly)[0].setCheckState(
        Qt.CheckState.Unchecked)
    assert pip.swap_set("wide").regions == ("CR3",)
    assert not pip.swap_set("wide").samples
    window.undo_stack.undo()
    assert pip.swap_set("wide").regions == ("CR3", "CR4")
    assert ("CR4", 7, 2) in pip.swap_set("wide").samples
    qtbot.mouseClick(panel.delete_button, Qt.MouseButton.LeftButton)
    assert pip.swap_sets == {} and panel.editing() is None
    window.undo_stack.undo()
    assert ("CR4", 7, 2) in pip.swap_set("wide").samples
    window.undo_stack.undo()                                     # the rename
    assert list(pip.swap_sets) == ["surprised"]
