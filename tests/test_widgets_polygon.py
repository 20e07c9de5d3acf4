"""PolygonEditor driven by real mouse and keyboard events on its viewport."""
import numpy as np
import pytest
from PySide6 import QtCore

from widgets.polygon_editor import PolygonEditor

pytestmark = pytest.mark.gui
Qt = QtCore.Qt
LEFT, RIGHT = Qt.MouseButton.LeftButton, Qt.MouseButton.RightButton
SQUARE = np.array([[100.0, 100.0], [160.0, 100.0], [160.0, 160.0], [100.0, 160.0]])


@pytest.fixture
def editor(qtbot):
    w = PolygonEditor(np.full((240, 320), 90, np.uint8))
    w.resize(660, 500)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.fit_image()
    return w


def at(editor, x, y):
    return editor.map_from_image(x, y)


def click(qtbot, editor, x, y, button=LEFT, modifier=Qt.KeyboardModifier.NoModifier):
    qtbot.mouseClick(editor.viewport(), button, modifier, at(editor, x, y))


def drag(qtbot, editor, start, end, steps=5, modifier=Qt.KeyboardModifier.NoModifier):
    vp = editor.viewport()
    qtbot.mousePress(vp, LEFT, modifier, at(editor, *start))
    for t in np.linspace(0, 1, steps + 1)[1:]:
        qtbot.mouseMove(vp, at(editor, *(np.add(start, t * np.subtract(end, start)))))
    qtbot.mouseRelease(vp, LEFT, modifier, at(editor, *end))


def record(signal):
    calls = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_draw_polygon_by_clicks_and_enter(qtbot, editor):
    added = record(editor.polygonAdded)
    editor.start_drawing("CR5")
    clicked = [(104, 148), (142, 146), (148, 196), (108, 198)]
    for x, y in clicked:
        click(qtbot, editor, x, y)
    assert len(editor.draft_vertices()) == 4 and not added
    qtbot.keyClick(editor, Qt.Key.Key_Return)
    assert len(added) == 1
    name, pts = added[0]
    assert name == "CR5"
    np.testing.assert_allclose(pts, clicked, atol=editor.image_units_per_pixel())
    assert not editor.is_drawing() and editor.count() == 1 and editor.selected_index() == 0


def test_backspace_removes_last_vertex_and_escape_cancels(qtbot, editor):
    added = record(editor.polygonAdded)
    editor.start_drawing()
    for x, y in [(10, 10), (50, 10), (50, 50)]:
        click(qtbot, editor, x, y)
    qtbot.keyClick(editor, Qt.Key.Key_Backspace)
    assert len(editor.draft_vertices()) == 2
    qtbot.keyClick(editor, Qt.Key.Key_Return)  # two vertices: cannot close yet
    assert editor.is_drawing() and not added
    qtbot.keyClick(editor, Qt.Key.Key_Escape)
    assert not editor.is_drawing() and editor.count() == 0 and not added


@pytest.mark.parametrize("click_first", [True, False], ids=["click+dclick", "bare-dclick"])
def test_double_click_places_last_vertex_once_and_closes(qtbot, editor, click_first):
    added = record(editor.polygonAdded)
    editor.start_drawing()
    for x, y in [(10, 10), (60, 10), (60, 60)]:
        click(qtbot, editor, x, y)
    if click_first:  # what a user's double-click delivers: a click, then the double-click
        click(qtbot, editor, 10, 60)
    qtbot.mouseDClick(editor.viewport(), LEFT, pos=at(editor, 10, 60))
    assert len(added) == 1
    assert added[0][0] == "ROI0" and len(added[0][1]) == 4


def test_click_on_first_vertex_closes(qtbot, editor):
    added = record(editor.polygonAdded)
    editor.start_drawing()
    for x, y in [(10, 10), (60, 10), (60, 60), (10.5, 10.5)]:
        click(qtbot, editor, x, y)
    assert len(added) == 1 and len(added[0][1]) == 3


def test_drawing_clicks_are_clamped_to_the_image(qtbot, editor):
    editor.start_drawing()
    click(qtbot, editor, -3, -3)
    np.testing.assert_array_equal(editor.draft_vertices(), [[0, 0]])


def test_drag_vertex_emits_one_change_with_old_and_new(qtbot, editor):
    editor.set_polygons([("CR0", SQUARE)])
    changed, preview = record(editor.polygonChanged), record(editor.polygonPreview)
    drag(qtbot, editor, (160, 160), (180, 190))
    assert len(changed) == 1 and len(preview) >= 2
    index, old, new = changed[0]
    assert index == 0
    np.testing.assert_array_equal(old, SQUARE)
    expected = SQUARE.copy()
    expected[2] = (180, 190)
    np.testing.assert_allclose(new, expected, atol=editor.image_units_per_pixel())
    np.testing.assert_array_equal(editor.polygon(0), new)
    assert editor.selected_vertex() == 2


def test_drag_inside_moves_whole_polygon_and_stays_in_image(qtbot, editor):
    editor.set_polygons([("CR0", SQUARE)])
    changed = record(editor.polygonChanged)
    drag(qtbot, editor, (130, 130), (150, 120))
    assert len(changed) == 1
    np.testing.assert_allclose(changed[0][2], SQUARE + (20, -10), atol=editor.image_units_per_pixel())
    drag(qtbot, editor, (150, 120), (400, 120))  # far past the right border
    assert len(changed) == 2
    assert changed[1][2][:, 0].max() == pytest.approx(319.0)


def test_click_selects_and_empty_click_deselects(qtbot, editor):
    editor.set_polygons([("A", SQUARE), ("B", SQUARE + 100)])
    selected, changed = record(editor.polygonSelected), record(editor.polygonChanged)
    click(qtbot, editor, 230, 230)
    click(qtbot, editor, 20, 20)
    assert selected == [(1,), (-1,)] and not changed


def test_shift_click_on_edge_inserts_vertex(qtbot, editor):
    editor.set_polygons([("CR0", SQUARE)])
    changed = record(editor.polygonChanged)
    click(qtbot, editor, 130, 100, modifier=Qt.KeyboardModifier.ShiftModifier)
    assert len(changed) == 1
    new = changed[0][2]
    assert len(new) == 5
    np.testing.assert_allclose(new[1], (130, 100), atol=editor.image_units_per_pixel())


def test_double_click_on_edge_inserts_vertex(qtbot, editor):
    editor.set_polygons([("CR0", SQUARE)])
    changed = record(editor.polygonChanged)
    qtbot.mouseDClick(editor.viewport(), LEFT, pos=at(editor, 160, 125))
    assert len(changed) == 1 and len(changed[0][2]) == 5
    np.testing.assert_allclose(changed[0][2][2], (160, 125), atol=editor.image_units_per_pixel())


def test_right_click_deletes_vertex_but_keeps_a_triangle(qtbot, editor):
    editor.set_polygons([("CR0", SQUARE)])
    changed = record(editor.polygonChanged)
    click(qtbot, editor, 100, 100, RIGHT)
    assert len(changed) == 1
    np.testing.assert_array_equal(changed[0][2], SQUARE[1:])
    click(qtbot, editor, 160, 100, RIGHT)
    assert len(changed) == 1 and editor.count() == 1


def test_delete_key_removes_selected_vertex_then_polygon(qtbot, editor):
    editor.set_polygons([("CR0", np.vstack([SQUARE, [[130, 180]]]))])
    changed, removed = record(editor.polygonChanged), record(editor.polygonRemoved)
    click(qtbot, editor, 130, 180)  # selects vertex 4
    qtbot.keyClick(editor, Qt.Key.Key_Delete)
    assert len(changed) == 1 and len(changed[0][2]) == 4
    click(qtbot, editor, 130, 130)  # inside: polygon selected, no vertex
    qtbot.keyClick(editor, Qt.Key.Key_Delete)
    assert len(removed) == 1 and removed[0][:2] == (0, "CR0") and editor.count() == 0


def test_setters_emit_nothing(qtbot, editor):
    signals = [editor.polygonAdded, editor.polygonChanged, editor.polygonRemoved]
    calls = [record(s) for s in signals]
    editor.set_polygons([("A", SQUARE)])
    editor.add_polygon("B", SQUARE + 10, index=0)
    editor.set_polygon(1, SQUARE + 5)
    editor.remove_polygon(0)
    assert all(not c for c in calls)
    assert [n for n, _ in editor.polygons()] == ["A"]


def test_bad_polygon_is_refused(editor):
    with pytest.raises(ValueError, match="polygon"):
        editor.set_polygons([("A", [[0, 0], [1, 1]])])
