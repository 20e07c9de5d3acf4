"""Run: python -m widgets.examples.curve_editor [--screenshot OUT.png] — a response curve with
three control points to drag, and the live marker sweeping the incoming intensity."""
import math
import sys

from PySide6.QtCore import QElapsedTimer, QTimer
from PySide6.QtWidgets import QWidget

from widgets.common import run_example
from widgets.curve_editor import CurveEditor


def build() -> QWidget:
    editor = CurveEditor()
    editor.resize(420, 320)
    editor.set_points([[0, 0], [0.3, 0.6], [0.7, 0.85], [1, 1]])
    editor.edited.connect(lambda points: print("edited", points))
    clock = QElapsedTimer()
    clock.start()
    timer = QTimer(editor)
    timer.setInterval(16)
    timer.timeout.connect(lambda: editor.set_live(0.5 + 0.5 * math.sin(clock.elapsed() / 700)))
    timer.start()
    editor.set_live(0.4)
    return editor


if __name__ == "__main__":
    sys.exit(run_example(build, "CurveEditor example"))
