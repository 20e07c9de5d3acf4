"""LedOverlay example: the sample face with its four LEDs tracked; press S to seed by clicks.

    python -m widgets.examples.led_overlay [--screenshot OUT.png]
"""
from PySide6 import QtGui

from widgets.common import run_example
from widgets.examples.sample_data import SAMPLE_LEDS, face
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay


def build() -> ImageView:
    view = ImageView(face())
    overlay = LedOverlay(view)
    overlay.set_leds(SAMPLE_LEDS, "tracked")
    overlay.seedPoints.connect(lambda pts: print("seed", pts.round(1).tolist()))
    QtGui.QShortcut(QtGui.QKeySequence("S"), view, activated=overlay.start_seeding)
    view.resize(640, 480)
    return view


if __name__ == "__main__":
    raise SystemExit(run_example(build, "LedOverlay example (S: seed)"))
