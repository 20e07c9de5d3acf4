"""ImageView: image coordinates, clicks, overlay."""
import numpy as np
import pytest
from PySide6 import QtCore

from widgets.image_view import ImageView

pytestmark = pytest.mark.gui
LEFT = QtCore.Qt.MouseButton.LeftButton


@pytest.fixture
def view(qtbot):
    img = np.tile(np.arange(320, dtype=np.uint8), (240, 1))
    w = ImageView(img)
    w.resize(480, 380)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.fit_image()
    return w


def test_click_reports_image_coordinates(qtbot, view):
    with qtbot.waitSignal(view.imageClicked) as blocker:
        qtbot.mouseClick(view.viewport(), LEFT, pos=view.map_from_image(100, 50))
    x, y = blocker.args
    tol = view.image_units_per_pixel()
    assert abs(x - 100) <= tol and abs(y - 50) <= tol


def test_pixel_centres_map_to_integer_coordinates(view):
    # pixel (col 0, row 0) is centred on (0, 0): the image spans -0.5 .. w-0.5
    rect = view.imageItem.mapRectToView(view.imageItem.boundingRect())
    assert (rect.left(), rect.top(), rect.width(), rect.height()) == (-0.5, -0.5, 320, 240)


def test_drag_pans_instead_of_clicking(qtbot, view):
    clicks = []
    view.imageClicked.connect(lambda x, y: clicks.append((x, y)))
    start = view.map_from_image(160, 120)
    before = view.viewBox.viewRect()
    qtbot.mousePress(view.viewport(), LEFT, pos=start)
    for dx in (10, 20, 40):
        qtbot.mouseMove(view.viewport(), start + QtCore.QPoint(dx, 0))
    qtbot.mouseRelease(view.viewport(), LEFT, pos=start + QtCore.QPoint(40, 0))
    assert clicks == []
    assert view.viewBox.viewRect().left() < before.left()


def test_signed_overlay_is_transparent_at_zero(view):
    diff = np.zeros((240, 320), np.float32)
    diff[100:120, 100:140] = 5.0
    diff[10:20, 10:20] = -2.0
    view.set_overlay(diff, opacity=0.5)
    assert view.has_overlay() and view.overlay_opacity() == pytest.approx(0.5)
    lut = view.overlayItem.lut
    assert lut[128, 3] < 10 and lut[0, 3] == 255 and lut[255, 3] == 255
    assert view.overlayItem.levels[0] == pytest.approx(-5.0)


def test_overlay_of_wrong_shape_is_refused(view):
    with pytest.raises(ValueError, match="overlay"):
        view.set_overlay(np.zeros((10, 10)))


def test_new_image_of_other_size_drops_overlay_and_refits(view):
    view.set_overlay(np.ones((240, 320)))
    view.set_image(np.zeros((100, 50, 3), np.uint8))
    assert not view.has_overlay() and view.image_size() == (50, 100)
    assert view.viewBox.viewRect().contains(QtCore.QRectF(-0.5, -0.5, 50, 100))
