"""LedOverlay on an ImageView: drawing and seeding by four real clicks."""
import numpy as np
import pytest
from PySide6 import QtCore

from widgets.examples.sample_data import SAMPLE_LEDS, face
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay

pytestmark = pytest.mark.gui
Qt = QtCore.Qt
LEFT = Qt.MouseButton.LeftButton


@pytest.fixture
def view(qtbot):
    w = ImageView(face())
    w.resize(640, 480)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.fit_image()
    return w


def click(qtbot, view, x, y):
    qtbot.mouseClick(view.viewport(), LEFT, pos=view.map_from_image(x, y))


def test_seed_by_four_clicks_emits_points_in_click_order(qtbot, view):
    overlay = LedOverlay(view)
    overlay.set_leds(None, "lost")
    overlay.start_seeding()
    for x, y in SAMPLE_LEDS[:3]:
        click(qtbot, view, x, y)
    assert overlay.is_seeding() and len(overlay.seed_clicks()) == 3
    with qtbot.waitSignal(overlay.seedPoints) as blocker:
        click(qtbot, view, *SAMPLE_LEDS[3])
    pts = blocker.args[0]
    assert pts.shape == (4, 2) and pts.dtype == np.float64
    np.testing.assert_allclose(pts, SAMPLE_LEDS, atol=view.image_units_per_pixel())
    assert not overlay.is_seeding() and overlay.status() == "seeded"
    np.testing.assert_array_equal(overlay.leds(), pts)


def test_backspace_takes_back_a_click_and_escape_cancels(qtbot, view):
    overlay = LedOverlay(view)
    seeds = []
    overlay.seedPoints.connect(seeds.append)
    overlay.start_seeding()
    click(qtbot, view, 10, 10)
    click(qtbot, view, 20, 10)
    qtbot.keyClick(view, Qt.Key.Key_Backspace)
    assert len(overlay.seed_clicks()) == 1
    qtbot.keyClick(view, Qt.Key.Key_Escape)
    assert not overlay.is_seeding()
    click(qtbot, view, 30, 10)  # clicks outside seed mode do nothing
    assert seeds == [] and overlay.leds() is None


def test_seeding_screenshot_shows_prompt(qtbot, view, tmp_path):
    overlay = LedOverlay(view)
    before = view.grab().toImage()
    overlay.start_seeding()
    click(qtbot, view, *SAMPLE_LEDS[0])
    assert "LED 2 of 4: TR" in overlay.prompt_text()
    out = tmp_path / "led_seeding.png"
    assert view.grab().save(str(out))
    from PySide6.QtGui import QImage
    assert QImage(str(out)).convertToFormat(before.format()) != before   # prompt and marker drawn


def test_markers_follow_points_and_status(view):
    overlay = LedOverlay(view)
    overlay.set_leds(SAMPLE_LEDS, "redetected")
    assert overlay.status() == "redetected"
    xs, ys = overlay._markers.getData()
    np.testing.assert_array_equal(np.c_[xs, ys], SAMPLE_LEDS)
    with pytest.raises(ValueError, match="status"):
        overlay.set_leds(SAMPLE_LEDS, "great")
    with pytest.raises(ValueError, match="LED points"):
        overlay.set_leds(SAMPLE_LEDS[:3], "tracked")


def test_markerless_labels_the_points_as_the_face_box(qtbot, view, tmp_path):
    overlay = LedOverlay(view)
    overlay.set_leds(SAMPLE_LEDS, "tracked")
    assert overlay.pointLabels() == ["1 TL", "2 TR", "3 BL", "4 BR"]
    assert overlay.statusText() == "tracked"
    leds = view.grab().toImage()
    overlay.set_method("markerless")
    assert overlay.method() == "markerless"
    assert overlay.pointLabels() == ["face TL", "face TR", "face BL", "face BR"]
    assert overlay.statusText() == "face box: tracked"
    qtbot.wait(10)
    face_box = view.grab().toImage()
    face_box.save(str(tmp_path / "markerless.png"))
    # The label beside the TL point is drawn differently (wider text): pixels there change.
    x, y = (int(v) for v in view.map_from_image(*SAMPLE_LEDS[0]).toTuple())
    box = [(x + dx, y - dy) for dx in range(0, 60, 2) for dy in range(0, 24, 2)]
    changed = sum(leds.pixel(px, py) != face_box.pixel(px, py) for px, py in box)
    assert changed > 10
    overlay.set_method("leds")
    assert overlay.pointLabels()[0] == "1 TL" and overlay.statusText() == "tracked"
    with pytest.raises(ValueError, match="unknown registration method"):
        overlay.set_method("magnets")
