"""Plots for the Train page's per-CR report.

- ``ConfusionHeatmap(matrix, labels)``: rows = true state, columns = predicted state; cells are
  coloured by the row-normalised fraction (so rare states read as clearly as common ones) and
  print the raw count. Click a cell -> ``cellClicked(true_index, predicted_index)``.
- ``SignatureScatter(points, muscles, intensities)``: training signatures in 2-D (e.g. the first
  two ICA coordinates, or ``project_2d`` of the full signatures), coloured by muscle (catalogue
  colours, neutral grey) and sized by intensity. Click a point -> ``pointClicked(index)``.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtWidgets

from model.catalogue import muscle_name
from widgets.common import fit_axis_to_labels, muscle_colour

Qt = QtCore.Qt


class ConfusionHeatmap(pg.PlotWidget):
    cellClicked = QtCore.Signal(int, int)  # true index, predicted index

    def __init__(self, matrix: np.ndarray | None = None, labels: Sequence[str] | None = None,
                 parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self._counts = np.zeros((0, 0), np.int64)
        self._labels: list[str] = []
        self._texts: list[pg.TextItem] = []
        self.image = pg.ImageItem()
        self.image.setPos(-0.5, -0.5)  # cell (i, j) centred on (j, i)
        self.addItem(self.image)
        vb = self.plotItem.getViewBox()
        vb.invertY(True)
        vb.setAspectLocked(True)
        vb.setMouseEnabled(x=False, y=False)
        vb.setMenuEnabled(False)
        self.plotItem.hideButtons()
        self.plotItem.setLabel("left", "true state")
        self.plotItem.setLabel("bottom", "predicted state")
        self.scene().sigMouseClicked.connect(self._on_scene_click)
        if matrix is not None:
            self.set_matrix(matrix, labels)

    def set_matrix(self, matrix: np.ndarray, labels: Sequence[str] | None = None) -> None:
        """``matrix[i, j]`` = how many samples of true state i were predicted as j."""
        counts = np.asarray(matrix)
        if counts.ndim != 2 or counts.shape[0] != counts.shape[1]:
            raise ValueError(f"confusion matrix: expected a square array, got {counts.shape}")
        k = counts.shape[0]
        labels = [str(i) for i in range(k)] if labels is None else [str(s) for s in labels]
        if len(labels) != k:
            raise ValueError(f"confusion matrix: {k} states but {len(labels)} labels")
        self._counts, self._labels = counts, labels
        totals = counts.sum(axis=1, keepdims=True)
        fraction = np.divide(counts, totals, out=np.zeros(counts.shape, float), where=totals > 0)
        self.image.setImage(fraction.astype(np.float32), levels=(0.0, 1.0),
                            lut=pg.colormap.get("viridis").getLookupTable(nPts=256))
        self._write_cells(fraction)
        # full names on the rows; the columns are numbered to stay readable with many states
        row_names = [f"{name} ({i})" for i, name in enumerate(labels)]
        self.getAxis("left").setTicks([list(enumerate(row_names))])
        fit_axis_to_labels(self.getAxis("left"), row_names, margin=30)
        self.getAxis("bottom").setTicks([[(i, str(i)) for i in range(k)]])
        self.plotItem.getViewBox().setRange(xRange=(-0.5, k - 0.5), yRange=(-0.5, k - 0.5),
                                            padding=0.02)

    def matrix(self) -> np.ndarray:
        return self._counts.copy()

    def accuracy(self) -> float:
        total = self._counts.sum()
        return float(np.trace(self._counts) / total) if total else float("nan")

    def _write_cells(self, fraction: np.ndarray) -> None:
        for text in self._texts:
            self.removeItem(text)
        self._texts = []
        for i, j in zip(*np.nonzero(self._counts)):
            dark_cell = fraction[i, j] < 0.6  # viridis is dark below ~0.6: write in white
            text = pg.TextItem(str(self._counts[i, j]), anchor=(0.5, 0.5),
                               color="w" if dark_cell else "k")
            text.setPos(float(j), float(i))
            self.addItem(text)
            self._texts.append(text)

    def _on_scene_click(self, ev) -> None:
        k = len(self._labels)
        p = self.plotItem.getViewBox().mapSceneToView(ev.scenePos())
        i, j = round(p.y()), round(p.x())
        if ev.button() == Qt.MouseButton.LeftButton and 0 <= i < k and 0 <= j < k:
            self.cellClicked.emit(i, j)


def project_2d(signatures: np.ndarray) -> np.ndarray:
    """First two principal coordinates of ``(n, k)`` signatures (zero-padded when k < 2)."""
    x = np.asarray(signatures, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"signatures: expected (n, k), got shape {x.shape}")
    centred = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    coords = centred @ vt[:2].T
    return np.pad(coords, ((0, 0), (0, 2 - coords.shape[1])))


class SignatureScatter(pg.PlotWidget):
    pointClicked = QtCore.Signal(int)

    MIN_SIZE, MAX_SIZE = 5.0, 16.0  # point diameter (px) at intensity 0 and 1

    def __init__(self, points: np.ndarray | None = None, muscles: Sequence[int] | None = None,
                 intensities: Sequence[float] | None = None,
                 parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self.plotItem.setLabel("bottom", "component 1")
        self.plotItem.setLabel("left", "component 2")
        self.plotItem.showGrid(x=True, y=True, alpha=0.15)
        for side in ("bottom", "left"):
            self.getAxis(side).enableAutoSIPrefix(False)  # signatures are unit-scale numbers
        self.legend = self.plotItem.addLegend(offset=(-10, 10), labelTextSize="8pt")
        self.scatter = pg.ScatterPlotItem(pen=pg.mkPen(20, 20, 20), hoverable=True,
                                          tip="{data}".format)
        self.addItem(self.scatter)
        self.scatter.sigClicked.connect(self._on_click)
        if points is not None:
            self.set_points(points, muscles, intensities)

    def set_points(self, points: np.ndarray, muscles: Sequence[int] | None = None,
                  intensities: Sequence[float] | None = None) -> None:
        """``points`` (n, 2); ``muscles`` catalogue ids (-1 neutral, default all neutral);
        ``intensities`` in [0, 1] (default 1)."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"signature scatter: expected (n, 2) points, got {pts.shape}; "
                             "use project_2d for higher-dimensional signatures")
        n = len(pts)
        muscle = np.full(n, -1) if muscles is None else np.asarray(muscles, int)
        level = np.ones(n) if intensities is None else np.asarray(intensities, float)
        if muscle.shape != (n,) or level.shape != (n,):
            raise ValueError(f"signature scatter: {n} points need {n} muscles and intensities")
        sizes = self.MIN_SIZE + (self.MAX_SIZE - self.MIN_SIZE) * np.clip(level, 0.0, 1.0)
        brushes = [pg.mkBrush(*muscle_colour(m), 210) for m in muscle]
        tips = [self._describe(m, v) for m, v in zip(muscle, level)]
        self.scatter.setData(x=pts[:, 0], y=pts[:, 1], size=sizes, brush=brushes, data=tips)
        self._fill_legend(sorted(set(muscle.tolist())))
        self.plotItem.getViewBox().autoRange(padding=0.08)

    @staticmethod
    def _describe(muscle: int, intensity: float) -> str:
        return "neutral" if muscle < 0 else f"{muscle_name(muscle)} {intensity:.2f}"

    def _fill_legend(self, muscles: list[int]) -> None:
        self.legend.clear()
        for m in muscles:
            swatch = pg.ScatterPlotItem(size=9, brush=pg.mkBrush(*muscle_colour(m)),
                                        pen=pg.mkPen(20, 20, 20))
            self.legend.addItem(swatch, "neutral" if m < 0 else
                                f"{m} {muscle_name(m)}" if m < 16 else muscle_name(m))

    def _on_click(self, _item, points, _ev) -> None:
        if len(points):
            self.pointClicked.emit(int(points[0].index()))
