"""Run: python -m widgets.examples.paint_canvas [--screenshot OUT.png] — paint a CR sample over
onion skins.

Keys: B brush, E eraser, I picker (or Ctrl-click), [ ] size, wheel zoom, space/middle-drag pan,
Ctrl+Z / Ctrl+Shift+Z undo/redo (the example's own tiny patch stack, as the app's undo would).
"""
import sys

import cv2
import numpy as np
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

from widgets.common import run_example
from widgets.paint_canvas import PaintCanvas


def sample_drawings(w: int = 160, h: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """A cartoon neutral face (RGBA) and a gray 'training frame' for the onion skins."""
    neutral = np.zeros((h, w, 4), np.uint8)
    cv2.ellipse(neutral, (w // 2, h // 2), (w // 3, h // 2 - 6), 0, 0, 360, (250, 215, 170, 255), -1)
    cv2.ellipse(neutral, (w // 2, h // 2), (w // 3, h // 2 - 6), 0, 0, 360, (60, 40, 30, 255), 2)
    for x in (w // 2 - 18, w // 2 + 18):
        cv2.circle(neutral, (x, h // 2 - 12), 5, (30, 30, 30, 255), -1)
    cv2.line(neutral, (w // 2 - 15, h // 2 + 25), (w // 2 + 15, h // 2 + 25), (120, 40, 40, 255), 2)
    training = cv2.GaussianBlur(cv2.cvtColor(neutral, cv2.COLOR_RGBA2GRAY), (0, 0), 3)
    return neutral, training


def build() -> QWidget:
    neutral, training = sample_drawings()
    canvas = PaintCanvas(np.zeros_like(neutral))
    canvas.set_onion_layer("neutral", neutral, opacity=0.5)
    canvas.set_onion_layer("training", training, opacity=0.25)
    status = QLabel()

    def show_status(*_):
        status.setText(f"tool {canvas.tool()}  size {canvas.brush_size():.0f}  "
                       f"colour {canvas.colour().name()}  zoom {canvas.zoom():.2f}")

    undo_stack, redo_stack = [], []
    canvas.strokeCommitted.connect(lambda x, y, old, new: (undo_stack.append((x, y, old, new)),
                                                           redo_stack.clear()))

    def undo():
        if undo_stack:
            x, y, old, new = undo_stack.pop()
            canvas.apply_patch(x, y, old)
            redo_stack.append((x, y, old, new))

    def redo():
        if redo_stack:
            x, y, old, new = redo_stack.pop()
            canvas.apply_patch(x, y, new)
            undo_stack.append((x, y, old, new))

    for signal in (canvas.toolChanged, canvas.brushChanged, canvas.zoomChanged):
        signal.connect(show_status)
    window = QWidget()
    layout = QVBoxLayout(window)
    layout.addWidget(canvas, 1)
    layout.addWidget(status)
    QShortcut(QKeySequence.StandardKey.Undo, window, undo)
    QShortcut(QKeySequence.StandardKey.Redo, window, redo)
    window.resize(720, 560)
    show_status()
    return window


if __name__ == "__main__":
    sys.exit(run_example(build, "PaintCanvas example"))
