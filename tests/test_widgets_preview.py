"""PreviewPane and OutputWindow (offscreen): pixels shown, aspect, speed, full screen."""

import numpy as np
import pytest
from PySide6.QtCore import QPointF, Qt

from widgets.preview import OutputWindow, PreviewPane

pytestmark = pytest.mark.gui


@pytest.fixture
def pane(qtbot):
    widget = PreviewPane()
    widget.resize(400, 400)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def pixel(widget, point):
    return widget.grab().toImage().pixelColor(point.toPoint()).getRgb()[:3]


def test_rgb_image_is_shown_fitted_with_aspect_kept(pane):
    image = np.zeros((240, 320, 3), np.uint8)
    image[:, :160] = (255, 0, 0)
    image[:, 160:] = (0, 0, 255)
    pane.set_image(image)
    rect = pane.image_rect()
    assert (rect.width(), rect.height()) == (400, 300) and rect.top() == 50
    left = rect.center() - QPointF(100, 0)
    right = rect.center() + QPointF(100, 0)
    assert pixel(pane, left) == (255, 0, 0) and pixel(pane, right) == (0, 0, 255)
    assert pixel(pane, rect.topLeft() - QPointF(0, 20)) == (32, 32, 32)


def test_rgba_shows_checkerboard_through_transparency_and_gray_is_stretched(pane):
    rgba = np.zeros((100, 100, 4), np.uint8)
    rgba[:, 50:] = (0, 200, 0, 255)
    pane.set_image(rgba)
    rect = pane.image_rect()
    shot = pane.grab().toImage()
    left = shot.pixelColor(int(rect.left()) + 20, int(rect.center().y())).getRgb()[:3]
    assert left in {(216, 216, 216), (168, 168, 168)}
    assert shot.pixelColor(int(rect.right()) - 20, int(rect.center().y())).getRgb()[:3] == (0, 200, 0)

    laplacian = np.linspace(-3.0, 5.0, 100, dtype=np.float32)[None, :].repeat(50, axis=0)
    pane.set_image(laplacian)
    rect = pane.image_rect()
    shot = pane.grab().toImage()
    assert shot.pixelColor(int(rect.left()) + 1, int(rect.center().y())).getRgb()[:3] == (0, 0, 0)
    assert shot.pixelColor(int(rect.right()) - 1, int(rect.center().y())).getRgb()[:3] == (255,) * 3


def test_uint8_frames_are_not_copied(pane):
    frame = np.zeros((240, 320, 4), np.uint8)
    pane.set_image(frame)
    assert np.shares_memory(pane.image(), frame)
    pane.resize(640, 480)
    pane.set_show_fps(True)
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (240, 320, 4), dtype=np.uint8) for _ in range(4)]
    # How fast: tests/bench_gui.py. Here: each new frame is shown without a copy.
    for i in range(12):
        pane.set_image(frames[i % 4])
        pane.repaint()
        assert np.shares_memory(pane.image(), frames[i % 4])
    assert pane.fps() > 0


def test_caption_is_drawn(pane):
    pane.set_image(np.full((240, 320), 255, np.uint8))
    before = pane.grab().toImage()
    pane.set_caption("normalised frame")
    after = pane.grab().toImage()
    assert pane.caption() == "normalised frame" and before != after


def test_bad_shape_is_refused(pane):
    with pytest.raises(ValueError, match=r"\(4, 5, 2\)"):
        pane.set_image(np.zeros((4, 5, 2), np.uint8))


def test_output_window_full_screen_and_escape(qtbot):
    window = OutputWindow()
    qtbot.addWidget(window)
    changes = []
    window.fullScreenChanged.connect(changes.append)
    window.set_image(np.full((240, 320, 3), 90, np.uint8))
    assert OutputWindow.available_screens()
    window.show_on_screen(0)
    qtbot.waitExposed(window)
    assert window.isFullScreen() and window.isWindow()
    assert window.screen() is OutputWindow.available_screens()[0]
    assert window.hint.isVisible() and "Esc" in window.hint.text()   # how to leave, for a while
    qtbot.keyClick(window, Qt.Key.Key_Escape)
    assert not window.isFullScreen() and not window.hint.isVisible()
    assert changes == [True, False]
    with pytest.raises(IndexError, match="no screen 7"):
        window.show_on_screen(7)


def test_screenshot(qtbot, pane, tmp_path):
    yy, xx = np.mgrid[0:120, 0:160]
    rgba = np.zeros((120, 160, 4), np.uint8)
    rgba[..., 0] = xx * 255 // 160
    rgba[..., 1] = yy * 255 // 120
    rgba[..., 2] = 160
    rgba[..., 3] = np.where((xx - 80) ** 2 + (yy - 60) ** 2 < 55 ** 2, 255, 0)
    pane.resize(420, 300)
    pane.set_caption("character")
    pane.set_show_fps(True)
    for _ in range(10):               # about 60 frames per second, to give the readout a figure
        pane.set_image(rgba)
        pane.repaint()
        qtbot.wait(16)
    out = tmp_path / "preview.png"
    assert pane.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    rect = pane.image_rect()
    middle = shot.pixelColor(int(rect.center().x()), int(rect.center().y())).getRgb()[:3]
    assert abs(middle[0] - 127) < 12 and abs(middle[1] - 127) < 12 and abs(middle[2] - 160) < 12
