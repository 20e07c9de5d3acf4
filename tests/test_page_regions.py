"""Regions page, driven as a user would: clicks and drags on the polygon editor, typing, the
muscle checkboxes, the buttons; assertions on the project's template and on pixels."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QUndoStack

from app.pages.regions import RegionsPage
from app.window import MainWindow
from model.catalogue import MUSCLES
from model.errors import CoartError
from model.regions import Region, Template
from model.settings import AppSettings
from tests.regions_labels_helpers import make_project

pytestmark = pytest.mark.gui
LEFT = Qt.MouseButton.LeftButton


@pytest.fixture
def project(tmp_path):
    return make_project(tmp_path)


@pytest.fixture
def page(qtbot, project):
    page = RegionsPage()
    stack = QUndoStack(page)
    stack.indexChanged.connect(page.refresh)   # what the window does
    page.errors = []
    page.error_raised.connect(lambda title, err: page.errors.append((title, err)))
    page.resize(1100, 760)
    qtbot.addWidget(page)
    page.show()
    qtbot.waitExposed(page)
    page.set_project(project, stack)
    page.editor.fit_image()
    return page


def at(page, x, y) -> QPoint:
    return page.editor.map_from_image(x, y)


def click(qtbot, page, x, y):
    qtbot.mouseClick(page.editor.viewport(), LEFT, pos=at(page, x, y))


def drag(qtbot, page, start, end, steps=6):
    viewport = page.editor.viewport()
    qtbot.mousePress(viewport, LEFT, pos=at(page, *start))
    for t in np.linspace(0, 1, steps + 1)[1:]:
        qtbot.mouseMove(viewport, at(page, *np.add(start, t * np.subtract(end, start))))
    qtbot.mouseRelease(viewport, LEFT, pos=at(page, *end))


def snapshot(template: Template) -> dict:
    return template.to_dict()


def click_muscle(qtbot, page, muscle: int) -> None:
    """Click the checkbox of a muscle row (the indicator sits at the row's left edge)."""
    rect = page.muscle_list.visualItemRect(page.muscle_list.item(muscle))
    qtbot.mouseClick(page.muscle_list.viewport(), LEFT,
                     pos=QPoint(rect.left() + 10, rect.center().y()))


def test_draw_a_polygon_by_clicks_adds_a_cr_and_undo_redo_restore(qtbot, page, project):
    before = snapshot(project.template)
    qtbot.mouseClick(page.draw_button, LEFT)
    clicked = [(20, 150), (60, 140), (70, 200), (25, 210)]
    for x, y in clicked:
        click(qtbot, page, x, y)
    qtbot.keyClick(page.editor, Qt.Key.Key_Return)
    assert project.template.names()[-1] == "CR9"
    drawn = project.template.region("CR9")
    np.testing.assert_allclose(drawn.polygon, clicked, atol=1.0)
    assert drawn.muscles == ()
    assert page.region_list.currentRow() == len(project.template.regions) - 1
    assert page.undo_stack.count() == 1
    page.undo_stack.undo()
    assert snapshot(project.template) == before and page.editor.count() == 9
    page.undo_stack.redo()
    np.testing.assert_array_equal(project.template.region("CR9").polygon, drawn.polygon)
    assert page.editor.count() == 10


def test_escape_cancels_a_drawing_without_an_edit(qtbot, page, project):
    qtbot.mouseClick(page.draw_button, LEFT)
    for x, y in [(20, 150), (60, 140), (70, 200)]:
        click(qtbot, page, x, y)
    qtbot.keyClick(page.editor, Qt.Key.Key_Escape)
    assert not page.editor.is_drawing() and page.undo_stack.count() == 0
    assert len(project.template.regions) == 9


def test_drag_a_vertex_is_one_command_and_drops_then_restores_the_model(qtbot, page, project):
    trained = object()   # stands for CR8's RegionModel: only its identity matters here
    project.models["CR8"] = trained
    before = snapshot(project.template)
    vertex = project.template.region("CR8").polygon[0].copy()
    drag(qtbot, page, vertex, vertex + (-12, 8))
    moved = project.template.region("CR8").polygon
    np.testing.assert_allclose(moved[0], vertex + (-12, 8), atol=1.0)
    np.testing.assert_array_equal(moved[1:], np.array(before["regions"][8]["polygon"])[1:])
    assert page.undo_stack.count() == 1
    assert page.undo_stack.text(0).startswith("Move a vertex of CR8")
    assert "CR8" not in project.models     # trained on other pixels: retrain
    page.undo_stack.undo()
    assert snapshot(project.template) == before and project.models["CR8"] is trained
    page.undo_stack.redo()
    np.testing.assert_array_equal(project.template.region("CR8").polygon, moved)


def test_drag_inside_moves_the_whole_polygon(qtbot, page, project):
    polygon = project.template.region("CR8").polygon.copy()
    centre = polygon.mean(axis=0)
    drag(qtbot, page, centre, centre + (10, -6))
    np.testing.assert_allclose(project.template.region("CR8").polygon - polygon,
                               np.tile([10, -6], (len(polygon), 1)), atol=1.0)
    assert page.undo_stack.text(0).startswith("Move CR8")


def test_double_click_on_an_edge_inserts_and_right_click_deletes_a_vertex(qtbot, page, project):
    polygon = project.template.region("CR8").polygon.copy()
    a, b = polygon[0], polygon[1]
    mid = (a + b) / 2
    page.editor.set_selected_index(8)
    qtbot.mouseDClick(page.editor.viewport(), LEFT, pos=at(page, *mid))
    inserted = project.template.region("CR8").polygon
    assert len(inserted) == len(polygon) + 1
    qtbot.mouseClick(page.editor.viewport(), Qt.MouseButton.RightButton,
                     pos=at(page, *inserted[1]))
    np.testing.assert_array_equal(project.template.region("CR8").polygon, polygon)
    assert page.undo_stack.count() == 2


def test_muscle_checkboxes_assign_and_move_muscles(qtbot, page, project):
    page.region_list.setCurrentRow(8)            # CR8 (chin): mentalis
    click_muscle(qtbot, page, 8)                 # levator_labii, held by CR7
    assert project.template.region("CR8").muscles == (8, 15)
    assert 8 not in project.template.region("CR7").muscles
    assert page.needs() == "1 template problem"  # CR7 now holds no muscle
    click_muscle(qtbot, page, 8)
    assert page.needs() == "1 muscle without a CR, 1 template problem"
    page.undo_stack.undo()
    page.undo_stack.undo()
    assert project.template.region("CR7").muscles == (8,) and page.needs() is None
    assert page.muscle_list.item(15).checkState() == Qt.CheckState.Checked


def test_rename_carries_label_overrides_and_undo_restores(qtbot, page, project):
    project.labels.segments[0].regions = ("CR0",)
    page.region_list.setCurrentRow(0)
    page.name_edit.selectAll()
    qtbot.keyClicks(page.name_edit, "brow_L")
    qtbot.keyClick(page.name_edit, Qt.Key.Key_Return)
    assert project.template.names()[0] == "brow_L"
    assert project.labels.segments[0].regions == ("brow_L",)
    assert page.region_list.currentRow() == 0 and page.name_edit.text() == "brow_L"
    page.undo_stack.undo()
    assert project.template.names()[0] == "CR0"
    assert project.labels.segments[0].regions == ("CR0",)


def test_rename_to_a_taken_name_is_refused_with_a_message(qtbot, page, project):
    page.region_list.setCurrentRow(0)
    page.name_edit.selectAll()
    qtbot.keyClicks(page.name_edit, "CR1")
    qtbot.keyClick(page.name_edit, Qt.Key.Key_Return)
    assert project.template.names()[0] == "CR0" and page.undo_stack.count() == 0
    assert len(page.errors) == 1 and isinstance(page.errors[0][1], CoartError)
    assert "CR1" in str(page.errors[0][1])


def test_delete_key_removes_the_selected_cr(qtbot, page, project):
    page.region_list.setCurrentRow(7)
    page.editor.setFocus()
    qtbot.keyClick(page.editor, Qt.Key.Key_Delete)
    assert "CR7" not in project.template.names()
    assert page.needs() == "1 muscle without a CR"
    page.undo_stack.undo()
    assert project.template.names()[7] == "CR7"


def test_merge_overlapping_is_one_undo_step(qtbot, page, project):
    before = snapshot(project.template)
    qtbot.mouseClick(page.merge_button, LEFT)
    merged = project.template
    assert len(merged.regions) < 9
    assert {m for r in merged.regions for m in r.muscles} == set(range(len(MUSCLES)))
    assert page.undo_stack.count() == 1
    page.undo_stack.undo()
    assert snapshot(project.template) == before


def test_save_and_load_a_template_round_trip(qtbot, page, project, tmp_path):
    path = tmp_path / "regions.json"
    page.ask_template_save_path = lambda: path
    qtbot.mouseClick(page.save_button, LEFT)
    saved = Template.load(path)
    assert saved.to_dict() == project.template.to_dict()
    saved.regions = saved.regions[:3]
    saved.save(path)
    page.ask_template_to_load = lambda: path
    qtbot.mouseClick(page.load_button, LEFT)
    assert project.template.names() == ["CR0", "CR1", "CR2"]
    assert page.region_list.count() == 3 and page.editor.count() == 3
    page.undo_stack.undo()
    assert len(project.template.regions) == 9


def test_loading_a_template_for_another_frame_size_names_the_file(qtbot, page, tmp_path):
    path = tmp_path / "big.json"
    Template((640, 480), [Region("CR0", (9,), [[10, 10], [60, 10], [60, 60]])]).save(path)
    page.ask_template_to_load = lambda: path
    qtbot.mouseClick(page.load_button, LEFT)
    assert page.undo_stack.count() == 0
    assert "big.json" in str(page.errors[0][1]) and "640x480" in str(page.errors[0][1])


def test_difference_overlay_shows_the_gesture_and_the_laplacian_toggle(qtbot, page):
    page.gesture_combo.setCurrentText("smile")
    assert page.editor.has_overlay()
    assert "smile, take 1 of 1" in page.note_label.text()
    raw = page.editor.overlayItem.image.copy()
    mouth, forehead = raw[150:200, 110:210], raw[20:60, 110:210]
    assert np.abs(mouth).mean() > 3 * np.abs(forehead).mean()   # the smile moves the mouth
    qtbot.mouseClick(page.laplacian_check, LEFT)
    assert "(Laplacian)" in page.note_label.text()
    assert not np.array_equal(page.editor.overlayItem.image, raw)
    page.opacity_slider.setValue(20)
    assert page.editor.overlay_opacity() == pytest.approx(0.2)


def test_without_labels_the_page_says_what_to_do(qtbot, tmp_path):
    page = RegionsPage()
    qtbot.addWidget(page)
    page.set_project(make_project(tmp_path, labelled=False), QUndoStack(page))
    assert not page.editor.has_overlay()
    assert "Labels page" in page.note_label.text()


def test_in_the_main_window_undo_is_the_windows_stack(qtbot, project, tmp_path):
    window = MainWindow(AppSettings())
    qtbot.addWidget(window)
    window.show()
    window.set_project(project)
    window.show_page("regions")
    page = window.pages["regions"]
    page.region_list.setCurrentRow(8)
    click_muscle(qtbot, page, 15)
    assert window.undo_stack.count() == 1 and window.windowTitle().startswith("test*")
    assert window.page_tabs["regions"].badge.text() == "1 muscle without a CR, 1 template problem"
    window.undo_stack.undo()
    assert window.page_tabs["regions"].badge.text() == "ready"
    out = tmp_path / "page_regions.png"
    assert page.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    colours = {shot.pixel(x, y) for x in range(0, shot.width(), 9) for y in range(0, shot.height(), 9)}
    assert len(colours) > 50   # the neutral frame, the colour-mapped difference and the polygons
