"""Run: python -m widgets.examples.paint_panels [--screenshot OUT.png] — the Character page's
brush, onion-skin and import panels beside a paint canvas they drive.

Change the tool, size, hardness, opacity, smoothing or pressure response and paint; the onion
sliders set the neutral drawing's opacity under the layer.
"""
import sys

import numpy as np
from PySide6.QtWidgets import QHBoxLayout, QVBoxLayout, QWidget

from widgets.common import run_example
from widgets.examples.paint_canvas import sample_drawings
from widgets.paint_canvas import PaintCanvas
from widgets.paint_panels import BrushPanel, ImportPanel, OnionPanel


def build() -> QWidget:
    neutral, training = sample_drawings(320, 240)
    canvas = PaintCanvas(np.zeros_like(neutral))
    canvas.set_onion_layer("neutral", neutral, opacity=0.4)
    canvas.set_onion_layer("actor", training, opacity=0.2)
    brush = BrushPanel(canvas)
    onion = OnionPanel((("neutral", "Neutral drawing", 40, "The neutral drawing under the layer"),
                        ("actor", "Training frame", 20, "A gray frame under the layer")))
    onion.opacityChanged.connect(canvas.set_onion_opacity)
    side = QVBoxLayout()
    for panel in (brush, onion, ImportPanel()):
        side.addWidget(panel)
    side.addStretch(1)
    window = QWidget()
    layout = QHBoxLayout(window)
    layout.addWidget(canvas, 1)
    layout.addLayout(side)
    window.resize(900, 560)
    return window


if __name__ == "__main__":
    sys.exit(run_example(build, "Paint panels example"))
