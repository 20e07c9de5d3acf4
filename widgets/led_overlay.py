"""LedOverlay: the four glasses LEDs drawn on an ImageView, and manual seeding by four clicks.

Markers are rings in the tracking status colour (``widgets.common.LED_STATUS_COLOURS``) labelled
with their order and name (1 TL, 2 TR, 3 BL, 4 BR), joined by the glasses quadrilateral; the
status is also written in the image's top-left corner. With markerless registration
(``set_method("markerless")``) the four points are the corners of the face box, not LEDs: they
are labelled "face TL" … "face BR" (no LED numbering) and the status line says "face box".

Seed mode (``start_seeding``): a prompt names the LED to click next, in TL, TR, BL, BR order; the
fourth click emits ``seedPoints(pts)`` with a float64 ``(4, 2)`` array in that order and shows
them as "seeded". Backspace takes back the last click, Esc cancels; dragging still pans.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore

from widgets.common import LED_STATUS_COLOURS, as_points, qcolor
from widgets.image_view import ImageView

Qt = QtCore.Qt
LED_NAMES = ("TL", "TR", "BL", "BR")
LED_TITLES = ("top-left", "top-right", "bottom-left", "bottom-right")
# What the four reference points are called, per registration method (model.registration).
POINT_LABELS = {"leds": tuple(f"{i + 1} {name}" for i, name in enumerate(LED_NAMES)),
                "markerless": tuple(f"face {name}" for name in LED_NAMES)}
QUAD_ORDER = [0, 1, 3, 2, 0]  # TL -> TR -> BR -> BL -> TL draws the outline without crossing


class LedOverlay(QtCore.QObject):
    seedPoints = QtCore.Signal(object)   # float64 (4, 2), TL, TR, BL, BR
    seedingChanged = QtCore.Signal(bool)

    def __init__(self, view: ImageView):
        super().__init__(view)
        self.view = view
        self._points: np.ndarray | None = None
        self._status: str | None = None
        self._seeds: list[np.ndarray] | None = None
        self._method = "leds"
        self._markers = pg.ScatterPlotItem(size=16, brush=pg.mkBrush(None))
        self._quad = pg.PlotCurveItem()
        self._labels = [pg.TextItem(text, anchor=(-0.25, 1.1)) for text in POINT_LABELS["leds"]]
        self._status_text = pg.TextItem(anchor=(0, 0))
        seed_colour = LED_STATUS_COLOURS["seeded"]  # blue reads on the white LED blobs
        self._seed_markers = pg.ScatterPlotItem(symbol="+", size=22,
                                                pen=pg.mkPen(seed_colour, width=1),
                                                brush=pg.mkBrush(seed_colour))
        self._prompt = pg.TextItem(anchor=(0.5, 1.0), fill=pg.mkBrush(0, 0, 0, 170))
        for z, item in enumerate([self._quad, self._markers, *self._labels, self._status_text,
                                  self._seed_markers, self._prompt]):
            item.setZValue(40 + z)
            view.viewBox.addItem(item)
        view.imageClicked.connect(self._on_click)
        view.installEventFilter(self)
        self._redraw()

    # ----------------------------------------------------------------------------- data
    def set_leds(self, points: np.ndarray | None, status: str | None = None) -> None:
        """Show four LEDs ``(4, 2)`` TL, TR, BL, BR (None hides them) with their status."""
        if status not in LED_STATUS_COLOURS:
            raise ValueError(f"LED overlay: unknown status {status!r}")
        self._points = None if points is None else as_points(points, what="LED points")
        if self._points is not None and len(self._points) != 4:
            raise ValueError(f"LED points: expected 4 (TL, TR, BL, BR), got {len(self._points)}")
        self._status = status
        self._redraw()

    def set_method(self, method: str) -> None:
        """What the points are: "leds" (the glasses' LEDs) or "markerless" (the face box)."""
        if method not in POINT_LABELS:
            raise ValueError(f"LED overlay: unknown registration method {method!r} "
                             f"(known: {', '.join(POINT_LABELS)})")
        if method == getattr(self, "_method", None):
            return                  # unchanged: no repaint (pages call this on every refresh)
        self._method = method
        for label, text in zip(self._labels, POINT_LABELS[method]):
            label.setText(text)
        self._redraw()

    def method(self) -> str:
        return self._method

    def pointLabels(self) -> list[str]:
        """The texts beside the four points (TL, TR, BL, BR)."""
        return [label.toPlainText() for label in self._labels]

    def statusText(self) -> str:
        return self._status_text.toPlainText()

    def leds(self) -> np.ndarray | None:
        return None if self._points is None else self._points.copy()

    def status(self) -> str | None:
        return self._status

    # ---------------------------------------------------------------------------- seeding
    def start_seeding(self) -> None:
        self._seeds = []
        self.view.setFocus()
        self._redraw()
        self.seedingChanged.emit(True)

    def cancel_seeding(self) -> None:
        if self._seeds is not None:
            self._seeds = None
            self._redraw()
            self.seedingChanged.emit(False)

    def is_seeding(self) -> bool:
        return self._seeds is not None

    def prompt_text(self) -> str:
        """What the seeding prompt asks for ("" outside seed mode)."""
        return self._prompt.toPlainText() if self._seeds is not None else ""

    def seed_clicks(self) -> np.ndarray:
        return as_points(self._seeds or [])

    def _on_click(self, x: float, y: float) -> None:
        if self._seeds is None:
            return
        self._seeds.append(np.array([x, y]))
        if len(self._seeds) < 4:
            self._redraw()
            return
        pts = as_points(self._seeds)
        self._seeds = None
        self.set_leds(pts, "seeded")
        self.seedingChanged.emit(False)
        self.seedPoints.emit(pts.copy())

    def eventFilter(self, watched: QtCore.QObject, event: QtCore.QEvent) -> bool:
        if (watched is self.view and self._seeds is not None
                and event.type() == QtCore.QEvent.Type.KeyPress):
            if event.key() == Qt.Key.Key_Escape:
                self.cancel_seeding()
                return True
            if event.key() == Qt.Key.Key_Backspace:
                if self._seeds:
                    self._seeds.pop()
                self._redraw()
                return True
        return super().eventFilter(watched, event)

    # --------------------------------------------------------------------------- drawing
    def _redraw(self) -> None:
        colour = LED_STATUS_COLOURS[self._status]
        pts = self._points
        if pts is None:
            self._markers.setData([], [])
            self._quad.setData([], [])
        else:
            self._markers.setData(pts[:, 0], pts[:, 1], pen=pg.mkPen(colour, width=2.5))
            self._quad.setData(pts[QUAD_ORDER, 0], pts[QUAD_ORDER, 1],
                               pen=pg.mkPen(colour, width=1, style=Qt.PenStyle.DashLine))
        for label, p in zip(self._labels, pts if pts is not None else [None] * 4):
            label.setVisible(p is not None)
            if p is not None:
                label.setPos(*p)
                label.setColor(qcolor(colour))
        what = "face box: " if self._method == "markerless" and self._status else ""
        self._status_text.setText(what + (self._status or ""))
        self._status_text.setColor(qcolor(colour))
        self._status_text.setPos(-0.5, -0.5)
        self._redraw_seeding()

    def _redraw_seeding(self) -> None:
        seeds = self.seed_clicks()
        self._seed_markers.setData(seeds[:, 0], seeds[:, 1])
        self._prompt.setVisible(self._seeds is not None)
        if self._seeds is None:
            return
        k = len(self._seeds)
        self._prompt.setHtml(
            f'<span style="font-size:12pt; color:white">Click LED {k + 1} of 4: '
            f'<b>{LED_NAMES[k]}</b> ({LED_TITLES[k]})</span>')
        size = self.view.image_size() or (320, 240)
        self._prompt.setPos(size[0] / 2 - 0.5, size[1] - 1)

