"""Shared pyqtgraph configuration, colours and small helpers for every widget.

Importing this module configures pyqtgraph once for the whole process: images are row-major
(numpy ``(H, W)``, as everywhere in the project — otherwise they appear transposed) and lines are
antialiased. Every widget module imports it before building pyqtgraph items.
"""
from __future__ import annotations

import argparse
import sys
from typing import Callable, Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtGui, QtWidgets

pg.setConfigOptions(imageAxisOrder="row-major", antialias=True)

RGB = tuple[int, int, int]

# Phases of a gesture take (model.catalogue.PHASES): positive = onset, apex = hold,
# negative = release. Warm for the rising half, saturated for the hold, cool for the release.
PHASE_COLOURS: dict[str, RGB] = {
    "positive": (76, 175, 80),   # green
    "apex": (244, 67, 54),       # red
    "negative": (33, 150, 243),  # blue
}
# Keyboard / display letter of each phase.
PHASE_LETTERS: dict[str, str] = {"P": "positive", "A": "apex", "N": "negative"}

# One colour per catalogue muscle id (model.catalogue.MUSCLES, 16 of them), saturated enough for
# a dark background; muscles sharing a CR get clearly different hues: CR1 {1, 3}, CR3 {4, 6},
# CR4 {5, 7}, CR5 {9, 11, 13}, CR6 {10, 12, 14}.
MUSCLE_COLOURS: tuple[RGB, ...] = (
    (230, 25, 75), (60, 180, 75), (0, 130, 200), (245, 130, 48),
    (145, 30, 180), (70, 240, 240), (255, 225, 25), (240, 50, 230),
    (210, 245, 60), (255, 140, 0), (255, 90, 90), (0, 200, 255),
    (60, 220, 120), (200, 60, 255), (255, 235, 60), (255, 160, 200),
)
NEUTRAL_COLOUR: RGB = (160, 160, 160)  # the neutral state (muscle -1)
# Checkable tool buttons (brush/eraser, live/record) show their checked state the same way.
CHECKED_BUTTON_STYLE = "QPushButton:checked { background: #3d6fb6; color: white; }"

# Per-frame LED tracking status (model.leds.LedResult.status); None = not analysed yet.
LED_STATUS_COLOURS: dict[str | None, RGB] = {
    "tracked": (76, 175, 80),
    "seeded": (33, 150, 243),
    "redetected": (255, 193, 7),
    "lost": (244, 67, 54),
    None: (90, 90, 90),
}

# Polygons / regions cycle through these; the selected one is drawn in SELECTION_COLOUR.
REGION_COLOURS: tuple[RGB, ...] = (
    (255, 205, 0), (0, 200, 255), (255, 90, 200), (120, 255, 90), (255, 140, 40),
    (170, 130, 255), (0, 255, 170), (255, 80, 80), (200, 200, 255),
)
SELECTION_COLOUR: RGB = (255, 255, 255)
PROBLEM_COLOUR: RGB = (255, 60, 60)
PLAYHEAD_COLOUR: RGB = (255, 235, 59)


def muscle_colour(muscle: int) -> RGB:
    """Colour of a catalogue muscle id; -1 (neutral) is grey."""
    return NEUTRAL_COLOUR if muscle < 0 else MUSCLE_COLOURS[muscle % len(MUSCLE_COLOURS)]


def region_colour(index: int) -> RGB:
    return REGION_COLOURS[index % len(REGION_COLOURS)]


def qcolor(rgb: Sequence[int], alpha: int = 255) -> QtGui.QColor:
    return QtGui.QColor(int(rgb[0]), int(rgb[1]), int(rgb[2]), alpha)


def as_points(pts, *, minimum: int = 0, what: str = "points") -> np.ndarray:
    """``pts`` as a float64 ``(n, 2)`` array of (x, y); ValueError naming ``what`` otherwise."""
    arr = np.asarray(pts, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(0, 2)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{what}: expected an (n, 2) array of (x, y), got shape {arr.shape}")
    if len(arr) < minimum:
        raise ValueError(f"{what}: need at least {minimum} points, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{what}: points must be finite")
    return arr


def fit_axis_to_labels(axis: pg.AxisItem, labels: Sequence[str], margin: int = 16) -> None:
    """Widen a vertical axis so its longest tick label fits (pyqtgraph silently drops labels
    that do not fit the axis width)."""
    metrics = QtGui.QFontMetrics(axis.style.get("tickFont") or QtGui.QFont())
    axis.setWidth(max((metrics.horizontalAdvance(t) for t in labels), default=0) + margin)


def run_example(build: Callable[[], QtWidgets.QWidget], title: str) -> int:
    """Entry point shared by ``widgets/examples/*``: show the widget, or with
    ``--screenshot OUT.png`` render it (works offscreen) and exit."""
    parser = argparse.ArgumentParser(description=title)
    parser.add_argument("--screenshot", help="save a PNG of the widget and exit")
    args = parser.parse_args()
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    widget = build()
    widget.setWindowTitle(title)
    widget.show()
    if args.screenshot:
        app.processEvents()
        widget.grab().save(args.screenshot)
        return 0
    return app.exec()
