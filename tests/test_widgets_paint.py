"""PaintCanvas driven with real mouse and keyboard events (offscreen)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QColor, QWheelEvent
from PySide6.QtWidgets import QApplication

from widgets.paint_canvas import PaintCanvas, composite_over, dab_centres, erase, stamp_dab

pytestmark = pytest.mark.gui

W, H = 80, 60


@pytest.fixture
def canvas(qtbot):
    widget = PaintCanvas(np.zeros((H, W, 4), np.uint8))
    widget.resize(408, 308)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    widget.fit_view()
    widget.setFocus()
    return widget


def at(canvas, x, y) -> QPoint:
    """Widget position of the centre of layer pixel (x, y)."""
    return canvas.layer_to_widget(x + 0.5, y + 0.5).toPoint()


def drag(qtbot, canvas, points, button=Qt.MouseButton.LeftButton, modifier=Qt.KeyboardModifier.NoModifier):
    qtbot.mousePress(canvas, button, modifier, at(canvas, *points[0]))
    for p in points[1:]:
        qtbot.mouseMove(canvas, at(canvas, *p))
    qtbot.mouseRelease(canvas, button, modifier, at(canvas, *points[-1]))


def record(signal):
    calls = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_brush_stroke_changes_pixels_and_old_patch_restores_them(qtbot, canvas):
    rng = np.random.default_rng(1)
    original = rng.integers(0, 256, (H, W, 4), dtype=np.uint8)
    canvas.set_layer(original)
    canvas.set_colour(QColor(255, 0, 0))
    canvas.set_brush_size(6)
    canvas.set_hardness(1.0)
    strokes = record(canvas.strokeCommitted)

    drag(qtbot, canvas, [(10, 30), (30, 30), (50, 31), (70, 30)])

    assert len(strokes) == 1
    x0, y0, old, new = strokes[0]
    after = canvas.layer()
    assert after[30, 40].tolist() == [255, 0, 0, 255]     # under the middle of the stroke
    assert after[30, 10].tolist() == [255, 0, 0, 255]     # under the press
    changed = np.argwhere(np.any(after != original, axis=2))
    assert changed[:, 1].min() >= x0 and changed[:, 0].min() >= y0
    assert changed[:, 1].max() < x0 + old.shape[1] and changed[:, 0].max() < y0 + old.shape[0]
    assert old.shape[:2] == (new.shape[0], new.shape[1]) and old.shape[0] < H
    np.testing.assert_array_equal(old, original[y0:y0 + old.shape[0], x0:x0 + old.shape[1]])
    np.testing.assert_array_equal(new, after[y0:y0 + new.shape[0], x0:x0 + new.shape[1]])

    canvas.apply_patch(x0, y0, old)
    np.testing.assert_array_equal(canvas.layer(), original)
    canvas.apply_patch(x0, y0, new)
    np.testing.assert_array_equal(canvas.layer(), after)


def test_eraser_lowers_alpha_and_keeps_colour(qtbot, canvas):
    red = np.zeros((H, W, 4), np.uint8)
    red[...] = (200, 10, 10, 255)
    canvas.set_layer(red)
    canvas.set_opacity(0.5)
    canvas.set_hardness(1.0)
    qtbot.keyClick(canvas, Qt.Key.Key_E)
    assert canvas.tool() == "eraser"
    strokes = record(canvas.strokeCommitted)

    drag(qtbot, canvas, [(20, 20), (60, 20), (20, 21)])   # back over itself: still one pass' worth

    layer = canvas.layer()
    assert len(strokes) == 1
    assert layer[20, 40, 3] == 128                       # 50 % once, overlapping dabs do not stack
    assert layer[20, 40, :3].tolist() == [200, 10, 10]
    assert layer[50, 40].tolist() == [200, 10, 10, 255]  # far from the stroke
    qtbot.keyClick(canvas, Qt.Key.Key_E)
    assert canvas.tool() == "brush"


def test_soft_brush_falls_off_and_opacity_caps_the_stroke(qtbot, canvas):
    canvas.set_brush_size(20)
    canvas.set_hardness(0.0)
    canvas.set_opacity(0.6)
    drag(qtbot, canvas, [(40, 30), (42, 30), (38, 30), (40, 30)])
    alpha = canvas.layer()[..., 3]
    assert alpha.max() == round(0.6 * 255)
    assert 0 < alpha[30, 49] < alpha[30, 45] < alpha[30, 40]
    assert alpha[30, 52] == 0


def test_brackets_change_size(qtbot, canvas):
    canvas.set_brush_size(12)
    qtbot.keyClick(canvas, Qt.Key.Key_BracketRight)
    assert canvas.brush_size() == 15
    qtbot.keyClick(canvas, Qt.Key.Key_BracketLeft)
    qtbot.keyClick(canvas, Qt.Key.Key_BracketLeft)
    assert canvas.brush_size() == 10
    canvas.set_brush_size(1)
    qtbot.keyClick(canvas, Qt.Key.Key_BracketLeft)
    assert canvas.brush_size() == 1
    qtbot.keyClick(canvas, Qt.Key.Key_BracketRight)
    assert canvas.brush_size() == 2


def test_picker_samples_the_visible_colour(qtbot, canvas):
    neutral = np.zeros((H * 2, W * 2, 4), np.uint8)   # onion skins may have another size
    neutral[...] = (0, 0, 255, 255)
    canvas.set_onion_layer("neutral", neutral, opacity=1.0)
    layer = np.zeros((H, W, 4), np.uint8)
    layer[:, W // 2:] = (255, 0, 0, 255)
    canvas.set_layer(layer)
    picked = record(canvas.colorPicked)
    strokes = record(canvas.strokeCommitted)

    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     at(canvas, 10, 10))
    assert canvas.colour().getRgb()[:3] == (0, 0, 255)          # the onion skin shows there
    qtbot.keyClick(canvas, Qt.Key.Key_I)
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 60, 10))
    assert canvas.colour().getRgb()[:3] == (255, 0, 0)          # the painted layer on top
    canvas.set_onion_opacity("neutral", 0.5)
    canvas.set_onion_layer("training", np.full((H, W), 255, np.uint8), opacity=0.5)
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 10, 10))
    assert canvas.colour().getRgb()[:3] == (170, 170, 255)      # white at 50 % over blue at 50 %
    assert len(picked) == 3 and strokes == []
    np.testing.assert_array_equal(canvas.layer(), layer)


def test_wheel_zooms_about_cursor_and_middle_drag_pans(qtbot, canvas):
    anchor = at(canvas, 20, 15)
    before = canvas.widget_to_layer(QPointF(anchor))
    zoom = canvas.zoom()
    event = QWheelEvent(QPointF(anchor), QPointF(canvas.mapToGlobal(anchor)), QPoint(0, 0),
                        QPoint(0, 120), Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier,
                        Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(canvas, event)
    assert canvas.zoom() == pytest.approx(zoom * 1.25)
    np.testing.assert_allclose(canvas.widget_to_layer(QPointF(anchor)), before, atol=1e-6)

    strokes = record(canvas.strokeCommitted)
    origin = canvas.layer_to_widget(0, 0)
    qtbot.mousePress(canvas, Qt.MouseButton.MiddleButton, pos=QPoint(100, 100))
    qtbot.mouseMove(canvas, QPoint(130, 90))
    qtbot.mouseRelease(canvas, Qt.MouseButton.MiddleButton, pos=QPoint(130, 90))
    assert canvas.layer_to_widget(0, 0) == origin + QPointF(30, -10)

    qtbot.keyPress(canvas, Qt.Key.Key_Space)
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=QPoint(130, 90))
    qtbot.mouseMove(canvas, QPoint(120, 90))
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=QPoint(120, 90))
    qtbot.keyRelease(canvas, Qt.Key.Key_Space)
    assert canvas.layer_to_widget(0, 0) == origin + QPointF(20, -10)
    assert strokes == [] and not canvas.layer().any()


def test_escape_cancels_the_stroke(qtbot, canvas):
    strokes = record(canvas.strokeCommitted)
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 10, 10))
    qtbot.mouseMove(canvas, at(canvas, 40, 40))
    assert canvas.layer().any()
    qtbot.keyClick(canvas, Qt.Key.Key_Escape)
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 40, 40))
    assert strokes == [] and not canvas.layer().any()


def test_compositing_core():
    white = np.full((1, 3, 4), 255, np.uint8)
    alpha = np.array([[0.0, 0.5, 1.0]], np.float32)
    out = composite_over(white, np.array([0.0, 0.0, 0.0], np.float32), alpha)
    assert out[0, :, 0].tolist() == [255, 128, 0] and out[0, :, 3].tolist() == [255] * 3
    clear = np.zeros((1, 3, 4), np.uint8)
    out = composite_over(clear, np.array([1.0, 0.0, 0.0], np.float32), alpha)
    assert out[0, 1].tolist() == [255, 0, 0, 128]             # colour not darkened by clear base
    assert out[0, 0].tolist() == [0, 0, 0, 0]
    assert erase(white, alpha)[0, :, 3].tolist() == [255, 128, 0]
    coverage = np.zeros((10, 10), np.float32)
    assert stamp_dab(coverage, -20, -20, 4, 1.0) is None
    assert stamp_dab(coverage, 5, 5, 4, 1.0) == (3, 3, 8, 8) and coverage[5, 5] == 1.0
    centres, carried = dab_centres(np.array([0.0, 0.0]), np.array([10.0, 0.0]), 3.0, 1.0)
    assert centres[:, 0].tolist() == [2.0, 5.0, 8.0] and carried == pytest.approx(2.0)


def test_screenshot(qtbot, canvas, tmp_path):
    yy, xx = np.mgrid[0:H, 0:W]
    neutral = np.full((H, W), 235, np.uint8)
    neutral[(xx - 40) ** 2 / 900 + (yy - 30) ** 2 / 500 < 1] = 120
    canvas.set_onion_layer("neutral", neutral, opacity=0.6)
    canvas.set_colour(QColor(220, 40, 40))
    canvas.set_brush_size(8)
    drag(qtbot, canvas, [(20, 35), (30, 42), (40, 44), (50, 42), (60, 35)])
    canvas.set_hardness(0.0)
    canvas.set_colour(QColor(40, 90, 220))
    canvas.set_opacity(0.5)
    canvas.set_brush_size(16)
    drag(qtbot, canvas, [(25, 18), (55, 18)])
    qtbot.mouseMove(canvas, at(canvas, 65, 15))
    out = tmp_path / "paint_canvas.png"
    assert canvas.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    red = shot.pixelColor(at(canvas, 40, 44))     # on the red stroke
    paper = shot.pixelColor(at(canvas, 70, 55))   # the neutral drawing's light paper
    assert red.red() > red.green() + 80 and red.red() > red.blue() + 80
    assert min(paper.red(), paper.green(), paper.blue()) > 150


def test_nothing_to_commit_or_pick_outside_the_layer(qtbot, canvas):
    strokes, picked = record(canvas.strokeCommitted), record(canvas.colorPicked)
    outside = canvas.layer_to_widget(-5, -5).toPoint()
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=outside)
    qtbot.mouseMove(canvas, outside + QPoint(-10, 0))
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=outside + QPoint(-10, 0))
    qtbot.keyClick(canvas, Qt.Key.Key_E)
    drag(qtbot, canvas, [(10, 10), (30, 10)])                # erasing what is already clear
    qtbot.mouseClick(canvas, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier,
                     at(canvas, 10, 10))                      # nothing visible to pick
    assert strokes == [] and picked == []


@settings(max_examples=60, deadline=None)
@given(base=arrays(np.uint8, (4, 5, 4)), alpha=arrays(np.float32, (4, 5), elements=st.floats(0, 1, width=32)),
       rgb=arrays(np.float32, 3, elements=st.floats(0, 1, width=32)))
def test_over_and_erase_properties(base, alpha, rgb):
    painted = composite_over(base, rgb, alpha)
    untouched = alpha == 0
    np.testing.assert_array_equal(painted[untouched], base[untouched])
    assert np.all(painted[..., 3] >= base[..., 3])            # painting never makes it clearer
    opaque = alpha == 1
    np.testing.assert_array_equal(painted[opaque][:, :3], np.broadcast_to(
        np.rint(rgb * 255).astype(np.uint8), (int(opaque.sum()), 3)))
    erased = erase(base, alpha)
    np.testing.assert_array_equal(erased[..., :3], base[..., :3])
    assert np.all(erased[..., 3] <= base[..., 3])


def test_switching_tool_mid_drag_commits_the_stroke_so_far(qtbot, canvas):
    strokes = record(canvas.strokeCommitted)
    canvas.set_hardness(1.0)
    qtbot.mousePress(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 10, 10))
    qtbot.mouseMove(canvas, at(canvas, 40, 10))
    qtbot.keyClick(canvas, Qt.Key.Key_BracketRight)           # size may change while drawing
    qtbot.mouseMove(canvas, at(canvas, 60, 10))
    assert strokes == []
    qtbot.keyClick(canvas, Qt.Key.Key_E)
    assert len(strokes) == 1
    qtbot.mouseMove(canvas, at(canvas, 70, 40))
    qtbot.mouseRelease(canvas, Qt.MouseButton.LeftButton, pos=at(canvas, 70, 40))
    assert len(strokes) == 1 and canvas.layer()[10, 50, 3] == 255


# -- the brush engine: anti-aliased continuous strokes, smoothing, tablet pressure ------------

def test_a_mouse_drag_paints_a_continuous_antialiased_stroke(qtbot, canvas):
    canvas.set_layer(np.zeros((H, W, 4), np.uint8))
    canvas.set_colour(QColor(0, 0, 255))
    canvas.set_brush_size(7)
    canvas.set_hardness(0.5)
    strokes = record(canvas.strokeCommitted)
    # A diagonal drag with few, far-apart events: dabs must fill the gaps between them.
    drag(qtbot, canvas, [(8, 8), (30, 20), (52, 32), (72, 44)])
    assert len(strokes) == 1
    layer = canvas.layer()
    alpha = layer[:, :, 3].astype(int)
    for t in np.linspace(0.0, 1.0, 60):                 # every point of the path is covered
        x, y = 8 + t * 64, 8 + t * 36
        assert alpha[int(y), int(x)] >= 250, (x, y)
    edge = alpha[(alpha > 0) & (alpha < 255)]
    assert edge.size > 40 and len(np.unique(edge)) > 10   # soft, many intermediate alphas
    assert (layer[alpha > 0][:, :3] == (0, 0, 255)).all()  # colour not darkened at the edge
    x0, y0, old, new = strokes[0]
    canvas.apply_patch(x0, y0, old)                     # the stroke's undo patch
    assert not canvas.layer().any()


def test_smoothing_filters_a_trembling_pointer(qtbot, canvas):
    def spread(smoothing):
        canvas.set_layer(np.zeros((H, W, 4), np.uint8))
        canvas.set_smoothing(smoothing)
        canvas.set_brush_size(2)
        canvas.set_hardness(1.0)
        zigzag = [(10 + 3 * i, 30 + (6 if i % 2 else -6)) for i in range(18)]
        drag(qtbot, canvas, zigzag[:-1] + [(10 + 3 * 17, 30)])
        rows = np.flatnonzero(canvas.layer()[:, 20:55, 3].max(axis=1) > 128)
        return rows.max() - rows.min()

    assert spread(0.8) < spread(0.0) - 4


def tablet(kind, canvas, x, y, pressure):
    from PySide6.QtCore import QEvent
    from PySide6.QtGui import QInputDevice, QPointingDevice, QTabletEvent
    device = QPointingDevice("pen", 1, QInputDevice.DeviceType.Stylus,
                             QPointingDevice.PointerType.Pen,
                             QInputDevice.Capability.Position | QInputDevice.Capability.Pressure,
                             1, 3)
    pos = QPointF(canvas.layer_to_widget(x + 0.5, y + 0.5))
    button = Qt.MouseButton.LeftButton
    event = QTabletEvent(getattr(QEvent.Type, kind), device, pos, canvas.mapToGlobal(pos), pressure,
                         0.0, 0.0, 0.0, 0.0, 0.0, Qt.KeyboardModifier.NoModifier, button,
                         Qt.MouseButton.NoButton if kind == "TabletRelease" else button)
    QApplication.sendEvent(canvas, event)
    assert event.isAccepted()


def pen_stroke(canvas, pressure):
    canvas.set_layer(np.zeros((H, W, 4), np.uint8))
    tablet("TabletPress", canvas, 20, 30, pressure)
    for x in range(22, 62, 4):
        tablet("TabletMove", canvas, x, 30, pressure)
    tablet("TabletRelease", canvas, 60, 30, pressure)
    return canvas.layer()[:, :, 3]


def test_tablet_pressure_sets_the_dab_size_and_opacity(qtbot, canvas):
    canvas.set_brush_size(16)
    canvas.set_hardness(0.8)
    strokes = record(canvas.strokeCommitted)
    canvas.set_pressure_response(size=True, opacity=False)
    light, firm = pen_stroke(canvas, 0.2), pen_stroke(canvas, 1.0)
    assert len(strokes) == 2                             # one stroke per pen-down

    def width(alpha):
        return int((alpha[:, 40] > 0).sum())
    assert width(light) < width(firm) / 2 and light[30, 40] == firm[30, 40] == 255
    canvas.set_pressure_response(size=False, opacity=True)
    light, firm = pen_stroke(canvas, 0.2), pen_stroke(canvas, 1.0)
    assert width(light) == width(firm)
    assert firm[30, 40] == 255 and abs(int(light[30, 40]) - 51) <= 2   # 0.2 of full opacity
