"""RectEditor: move, resize, clamp, nudge and cancel with real mouse/keyboard events."""
import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from widgets.rect_editor import MIN_SIZE, RectEditor, dragged_rect

pytestmark = pytest.mark.gui

W, H = 200, 150
RECTS = {"CR3": (40, 40, 40, 24), "CR5": (60, 90, 30, 20), "CR8": (85, 120, 30, 20)}


@pytest.fixture
def editor(qtbot):
    drawing = np.full((H, W, 4), 255, np.uint8)
    widget = RectEditor(drawing, RECTS)
    widget.resize(2 * W + 16, 2 * H + 16)          # exactly 2 screen pixels per drawing pixel
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    widget.setFocus()
    return widget


def record(signal):
    calls = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def screen(editor, x, y) -> QPoint:
    return editor.image_to_widget(x, y).toPoint()


def drag(qtbot, editor, start, end, steps=4):
    qtbot.mousePress(editor, Qt.MouseButton.LeftButton, pos=start)
    for i in range(1, steps + 1):
        qtbot.mouseMove(editor, start + (end - start) * i / steps)
    qtbot.mouseRelease(editor, Qt.MouseButton.LeftButton, pos=end)


def test_drag_inside_moves_with_one_signal(qtbot, editor):
    changed, selected = record(editor.rectChanged), record(editor.rectSelected)
    start = screen(editor, 75, 100)
    drag(qtbot, editor, start, start + QPoint(20, -10))
    assert changed == [("CR5", (60, 90, 30, 20), (70, 85, 30, 20))]
    assert selected == [("CR5",)] and editor.selected() == "CR5"
    assert editor.rects()["CR5"] == (70, 85, 30, 20)


def test_corner_and_edge_drags_resize(qtbot, editor):
    changed = record(editor.rectChanged)
    corner = screen(editor, 90, 110)                            # bottom-right of CR5
    drag(qtbot, editor, corner, corner + QPoint(20, 10))
    left = screen(editor, 60, 100)                              # left edge, middle
    drag(qtbot, editor, left, left + QPoint(-10, 0))
    assert changed == [("CR5", (60, 90, 30, 20), (60, 90, 40, 25)),
                       ("CR5", (60, 90, 40, 25), (55, 90, 45, 25))]


def test_rect_stays_inside_and_keeps_a_minimum_size(qtbot, editor):
    changed = record(editor.rectChanged)
    start = screen(editor, 100, 130)                            # inside CR8
    drag(qtbot, editor, start, start + QPoint(400, 400))
    assert editor.rects()["CR8"] == (W - 30, H - 20, 30, 20)
    corner = screen(editor, W, H)
    drag(qtbot, editor, corner, corner - QPoint(300, 300))      # shrink past the other corner
    assert editor.rects()["CR8"] == (W - 30, H - 20, MIN_SIZE, MIN_SIZE)
    assert len(changed) == 2


def test_click_without_moving_and_escape_emit_nothing(qtbot, editor):
    changed = record(editor.rectChanged)
    qtbot.mouseClick(editor, Qt.MouseButton.LeftButton, pos=screen(editor, 60, 52))
    assert editor.selected() == "CR3"
    start = screen(editor, 60, 52)
    qtbot.mousePress(editor, Qt.MouseButton.LeftButton, pos=start)
    qtbot.mouseMove(editor, start + QPoint(30, 30))
    assert editor.rects()["CR3"] != RECTS["CR3"]               # live feedback while dragging
    qtbot.keyClick(editor, Qt.Key.Key_Escape)
    qtbot.mouseRelease(editor, Qt.MouseButton.LeftButton, pos=start + QPoint(30, 30))
    assert editor.rects()["CR3"] == RECTS["CR3"] and changed == []


def test_arrow_keys_nudge_the_selected_rect(qtbot, editor):
    changed = record(editor.rectChanged)
    editor.select("CR3")
    qtbot.keyClick(editor, Qt.Key.Key_Right)
    qtbot.keyClick(editor, Qt.Key.Key_Up, Qt.KeyboardModifier.ShiftModifier)
    assert changed == [("CR3", (40, 40, 40, 24), (41, 40, 40, 24)),
                       ("CR3", (41, 40, 40, 24), (41, 30, 40, 24))]
    editor.set_rect("CR3", (40, 40, 40, 24))                    # undo from the app: silent
    assert len(changed) == 2 and editor.rects()["CR3"] == (40, 40, 40, 24)


def test_dragged_rect_geometry():
    assert dragged_rect((10, 10, 20, 20), frozenset("lt"), -15, 5, (100, 100)) == (0, 15, 30, 15)
    assert dragged_rect((10, 10, 20, 20), frozenset("r"), 500, 0, (100, 100)) == (10, 10, 90, 20)
    assert dragged_rect((10, 10, 20, 20), frozenset("lrtb"), -50, 500, (100, 100)) == (0, 80, 20, 20)


def test_screenshot(qtbot, editor, tmp_path):
    yy, xx = np.mgrid[0:H, 0:W]
    drawing = np.zeros((H, W, 4), np.uint8)
    face = (xx - 100) ** 2 / 70 ** 2 + (yy - 75) ** 2 / 70 ** 2 < 1
    drawing[face] = (250, 215, 170, 255)
    editor.set_image(drawing)
    editor.select("CR5")
    out = tmp_path / "rect_editor.png"
    assert editor.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    outside = editor.image_to_widget(5, 5)        # transparent corner of the drawing
    skin = editor.image_to_widget(100, 20)        # on the face, outside every rectangle
    assert shot.pixelColor(int(skin.x()), int(skin.y())).getRgb()[:3] != \
        shot.pixelColor(int(outside.x()), int(outside.y())).getRgb()[:3]
