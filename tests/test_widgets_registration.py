"""The tracking strip marks low-confidence frames, the readout draws its confidence bar, and the
registration panel asks for a method only when the technician picks one (pixels and signals)."""
from __future__ import annotations

import pytest
from PySide6.QtGui import QColor

from widgets.common import LED_STATUS_COLOURS
from widgets.registration_panel import RegistrationPanel
from widgets.registration_readout import RegistrationReadout
from widgets.tracking_strip import LOW_CONFIDENCE_COLOUR, TrackingStrip

pytestmark = pytest.mark.gui


def rgb(image, x, y):
    c = QColor(image.pixel(x, y))
    return c.red(), c.green(), c.blue()


def test_low_confidence_frames_are_violet_below_their_status(qtbot):
    strip = TrackingStrip()
    qtbot.addWidget(strip)
    strip.resize(100, 12)
    statuses = ["tracked"] * 10
    statuses[7] = "lost"
    strip.set_track(statuses, [0.9] * 3 + [0.2] * 2 + [0.9] * 2 + [0.0] + [0.9] * 2)
    assert strip.low_confidence_frames() == [3, 4]          # a lost frame is lost, not weak
    image = strip.grab().toImage()
    assert rgb(image, 35, 2) == LED_STATUS_COLOURS["tracked"]
    assert rgb(image, 35, 10) == LOW_CONFIDENCE_COLOUR
    assert rgb(image, 15, 10) == LED_STATUS_COLOURS["tracked"]
    assert rgb(image, 75, 10) == LED_STATUS_COLOURS["lost"]
    assert "low confidence" in strip.toolTip()
    strip.set_frame_count(10)
    assert strip.low_confidence_frames() == []


def test_readout_bar_is_filled_in_proportion(qtbot):
    readout = RegistrationReadout()
    qtbot.addWidget(readout)
    readout.resize(300, 22)
    readout.show_registration("tracked", 0.5, "markerless")
    bar = readout.bar_rect()
    image = readout.grab().toImage()
    y = bar.center().y()
    filled = [rgb(image, x, y) == LED_STATUS_COLOURS["tracked"]
              for x in range(bar.left(), bar.right() + 1)]
    assert abs(sum(filled) - bar.width() / 2) <= 1 and filled[0] and not filled[-1]
    readout.show_registration("tracked", 0.2, "markerless")
    image = readout.grab().toImage()
    assert rgb(image, bar.left() + 2, y) == LOW_CONFIDENCE_COLOUR
    with pytest.raises(ValueError):
        readout.show_registration("wobbly")


def test_panel_emits_only_for_the_technicians_choice(qtbot):
    panel = RegistrationPanel()
    qtbot.addWidget(panel)
    chosen = []
    panel.method_chosen.connect(chosen.append)
    panel.show_method("markerless")
    assert chosen == [] and panel.method() == "markerless"
    panel.choose_method("leds")
    assert chosen == ["leds"]
