"""A response-curve editor (issue 16 §4): the monotone curve of model.response through a few
draggable control points on a unit square, and a live marker of the incoming intensity on it.

Drag a point (pyqtgraph TargetItem): x stays between its neighbours, y is clamped so the curve
never decreases; the end points keep x = 0 and 1. `edited(points)` is emitted when a drag ends
(one undo step per drag); `set_points` does not emit. `set_live(value)` moves the marker.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from model.response import IDENTITY, ResponseCurve

SAMPLES = np.linspace(0.0, 1.0, 101)
GAP = 0.02     # smallest x distance between control points


class CurveEditor(pg.PlotWidget):
    edited = QtCore.Signal(list)         # [[x, y], ...]

    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self.setBackground("#202020")
        self.setXRange(0, 1, padding=0.04)
        self.setYRange(0, 1, padding=0.04)
        self.setLabel("bottom", "analysed intensity")
        self.setLabel("left", "output")
        vb = self.plotItem.getViewBox()
        vb.setMouseEnabled(x=False, y=False)
        vb.setMenuEnabled(False)
        self.plotItem.hideButtons()
        self.addItem(pg.PlotDataItem([0, 1], [0, 1], pen=pg.mkPen((90, 90, 90), style=QtCore.Qt.PenStyle.DashLine)))
        self.line = pg.PlotDataItem(pen=pg.mkPen((240, 200, 60), width=2))
        self.addItem(self.line)
        self.live = pg.ScatterPlotItem(size=11, brush=pg.mkBrush(80, 220, 255), pen=None)
        self.addItem(self.live)
        self.handles: list[pg.TargetItem] = []
        self._points: list[list[float]] = [list(p) for p in IDENTITY]
        self._building = False
        self.set_points(IDENTITY)

    def points(self) -> list[list[float]]:
        return [list(p) for p in self._points]

    def set_points(self, points) -> None:
        self._points = [[float(x), float(y)] for x, y in points]
        self._building = True
        for h in self.handles:
            self.removeItem(h)
        self.handles = []
        for i, (x, y) in enumerate(self._points):
            h = pg.TargetItem((x, y), size=12, movable=True, pen=pg.mkPen("w"),
                              brush=pg.mkBrush(240, 200, 60, 160))
            h.sigPositionChanged.connect(lambda item, i=i: self._dragged(i))
            h.sigPositionChangeFinished.connect(lambda item: self._finished())
            self.addItem(h)
            self.handles.append(h)
        self._building = False
        self._draw()

    def move_point(self, index: int, x: float, y: float) -> None:
        """What a drag does (tests use it): constrained, redrawn, `edited` emitted."""
        self.handles[index].setPos(x, y)
        self._finished()

    def set_live(self, value: float | None) -> None:
        if value is None:
            self.live.setData([], [])
            return
        out = float(ResponseCurve(self._points)(value))
        self.live.setData([float(value)], [out])

    def _constrained(self, i: int, x: float, y: float) -> tuple[float, float]:
        n = len(self._points)
        if i == 0:
            x = 0.0
        elif i == n - 1:
            x = 1.0
        else:
            x = min(max(x, self._points[i - 1][0] + GAP), self._points[i + 1][0] - GAP)
        low = self._points[i - 1][1] if i > 0 else 0.0
        high = self._points[i + 1][1] if i < n - 1 else 1.0
        return x, min(max(y, low), high)

    def _dragged(self, i: int) -> None:
        if self._building:
            return
        pos = self.handles[i].pos()
        x, y = self._constrained(i, pos.x(), pos.y())
        self._points[i] = [round(x, 4), round(y, 4)]
        if (x, y) != (pos.x(), pos.y()):
            self._building = True
            self.handles[i].setPos(x, y)
            self._building = False
        self._draw()

    def _finished(self) -> None:
        for i in range(len(self.handles)):
            self._dragged(i)
        self.edited.emit(self.points())

    def _draw(self) -> None:
        self.line.setData(SAMPLES, ResponseCurve(self._points)(SAMPLES))
