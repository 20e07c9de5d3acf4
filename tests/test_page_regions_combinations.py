"""Regions page: combinations (pseudo-muscles) of a CR added and removed through the widgets:
the picker dialog, the list, the buttons; the template and the CR's model follow; undo restores
both; the list's pixels show the combination."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QUndoStack

from app.pages.regions import RegionsPage
from model.catalogue import pseudo_id
from tests.regions_labels_helpers import make_project

pytestmark = pytest.mark.gui
LEFT = Qt.MouseButton.LeftButton
WIDE_SMILE = pseudo_id((9, 11))   # zygomatic_left + risorius_left (CR5)


@pytest.fixture
def project(tmp_path):
    return make_project(tmp_path)


@pytest.fixture
def page(qtbot, project):
    page = RegionsPage()
    stack = QUndoStack(page)
    stack.indexChanged.connect(page.refresh)   # what the window does
    page.resize(1100, 760)
    qtbot.addWidget(page)
    page.show()
    qtbot.waitExposed(page)
    page.set_project(project, stack)
    return page


def tick(qtbot, widget, row: int) -> None:
    """Click the checkbox of a list row (the indicator sits at the row's left edge)."""
    rect = widget.visualItemRect(widget.item(row))
    qtbot.mouseClick(widget.viewport(), LEFT, pos=QPoint(rect.left() + 10, rect.center().y()))


def add_wide_smile(qtbot, page) -> None:
    page.region_list.setCurrentRow(5)                         # CR5: muscles 9, 11, 13
    qtbot.mouseClick(page.add_combination_button, LEFT)
    picker = page.combination_picker
    qtbot.waitExposed(picker)
    assert not picker.ok_button.isEnabled()                   # nothing ticked yet
    tick(qtbot, picker.muscle_list, 0)                        # zygomatic_left
    assert not picker.ok_button.isEnabled()                   # one muscle is no combination
    tick(qtbot, picker.muscle_list, 1)                        # risorius_left
    assert picker.chosen() == (9, 11) and picker.ok_button.isEnabled()
    qtbot.mouseClick(picker.ok_button, LEFT)


def test_add_a_combination_through_the_picker_drops_the_model_and_undo_restores(
        qtbot, page, project):
    cr5, cr6 = object(), object()
    project.models.update({"CR5": cr5, "CR6": cr6})
    add_wide_smile(qtbot, page)
    assert project.template.region("CR5").combinations == (WIDE_SMILE,)
    assert "CR5" not in project.models and project.models["CR6"] is cr6
    assert page.undo_stack.count() == 1
    assert page.undo_stack.text(0) == "Add combination zygomatic_left+risorius_left to CR5"
    assert page.combination_list.count() == 1
    assert page.combination_list.item(0).text() == \
        "zygomatic_left+risorius_left  (smile+cheek_pinch)"
    assert "+ 1 combination" in page.region_list.item(5).text()
    page.undo_stack.undo()
    assert project.template.region("CR5").combinations == ()
    assert project.models["CR5"] is cr5 and page.combination_list.count() == 0
    page.undo_stack.redo()
    assert project.template.region("CR5").combinations == (WIDE_SMILE,)


def test_the_picker_refuses_a_combination_the_cr_already_has(qtbot, page, project):
    add_wide_smile(qtbot, page)
    qtbot.mouseClick(page.add_combination_button, LEFT)
    picker = page.combination_picker
    tick(qtbot, picker.muscle_list, 0)
    tick(qtbot, picker.muscle_list, 1)
    assert not picker.ok_button.isEnabled() and "already" in picker.hint.text()
    tick(qtbot, picker.muscle_list, 2)                        # + triangularis_left: new
    assert picker.ok_button.isEnabled()
    picker.reject()
    assert page.undo_stack.count() == 1


def test_remove_a_combination_and_unassigning_its_muscle_drops_it(qtbot, page, project):
    add_wide_smile(qtbot, page)
    assert not page.remove_combination_button.isEnabled()     # no combination selected
    page.combination_list.setCurrentRow(0)
    project.models["CR5"] = object()
    qtbot.mouseClick(page.remove_combination_button, LEFT)
    assert project.template.region("CR5").combinations == ()
    assert "CR5" not in project.models
    page.undo_stack.undo()
    assert project.template.region("CR5").combinations == (WIDE_SMILE,)
    tick(qtbot, page.muscle_list, 11)                         # unassign risorius_left
    assert project.template.region("CR5").muscles == (9, 13)
    assert project.template.region("CR5").combinations == ()  # it went with its muscle
    assert page.combination_list.count() == 0


def test_add_is_disabled_for_a_cr_with_one_muscle(qtbot, page):
    page.region_list.setCurrentRow(8)                         # CR8: mentalis only
    assert not page.add_combination_button.isEnabled()


def test_the_list_shows_the_combination_in_pixels(qtbot, page, tmp_path):
    page.region_list.setCurrentRow(5)
    empty = page.combination_list.viewport().grab().toImage()
    add_wide_smile(qtbot, page)
    qtbot.wait(10)
    shown = page.combination_list.viewport().grab().toImage()
    page.grab().save("/tmp/h-combo/regions_combination.png")

    def grey(image):
        bits = image.convertToFormat(image.Format.Format_Grayscale8)
        return np.array([[bits.pixelColor(x, y).value() for x in range(0, bits.width(), 2)]
                         for y in range(0, min(bits.height(), 24))], float)
    before, after = grey(empty), grey(shown)
    assert before.std() < 1.0            # an empty list is one flat colour
    assert after.std() > 10.0            # the first row holds text
