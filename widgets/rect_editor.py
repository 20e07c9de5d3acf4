"""Place and resize each CR's rectangle on the character's neutral drawing.

Rectangles are (x, y, w, h) in the drawing's pixels (model.character's `Rect`). Drag inside a
rectangle to move it, drag an edge or a corner to resize it; arrow keys nudge the selected one by
one pixel (Shift: ten), Esc cancels a drag. Rectangles stay inside the drawing and at least
MIN_SIZE pixels wide and high. Each finished drag (or nudge) that changed something emits one
`rectChanged(name, old, new)`; clicking a rectangle emits `rectSelected(name)`.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QPainter, QPen
from PySide6.QtWidgets import QWidget

from widgets.common import qcolor, region_colour
from widgets.preview import as_display_array, checkerboard_pixmap, fit_rect, qimage_from_array

Rect = tuple[int, int, int, int]       # (x, y, w, h) in drawing pixels
MIN_SIZE = 4
HANDLE = 6                             # grab distance of edges and corners, screen pixels
VIEW_MARGIN = 8

_CURSORS = {
    frozenset(): Qt.CursorShape.ArrowCursor,
    frozenset("lrtb"): Qt.CursorShape.SizeAllCursor,          # move
    frozenset("l"): Qt.CursorShape.SizeHorCursor, frozenset("r"): Qt.CursorShape.SizeHorCursor,
    frozenset("t"): Qt.CursorShape.SizeVerCursor, frozenset("b"): Qt.CursorShape.SizeVerCursor,
    frozenset("lt"): Qt.CursorShape.SizeFDiagCursor, frozenset("rb"): Qt.CursorShape.SizeFDiagCursor,
    frozenset("rt"): Qt.CursorShape.SizeBDiagCursor, frozenset("lb"): Qt.CursorShape.SizeBDiagCursor,
}


def dragged_rect(start: Rect, edges: frozenset[str], dx: int, dy: int,
                 bounds: tuple[int, int]) -> Rect:
    """`start` with the grabbed `edges` moved by (dx, dy) — all four edges means a move —
    kept inside `bounds` (w, h) and at least MIN_SIZE wide and high."""
    width, height = bounds
    x, y, w, h = start
    if edges == frozenset("lrtb"):
        return (int(np.clip(x + dx, 0, width - w)), int(np.clip(y + dy, 0, height - h)), w, h)
    x0, y0, x1, y1 = x, y, x + w, y + h
    if "l" in edges:
        x0 = int(np.clip(x0 + dx, 0, x1 - MIN_SIZE))
    if "r" in edges:
        x1 = int(np.clip(x1 + dx, x0 + MIN_SIZE, width))
    if "t" in edges:
        y0 = int(np.clip(y0 + dy, 0, y1 - MIN_SIZE))
    if "b" in edges:
        y1 = int(np.clip(y1 + dy, y0 + MIN_SIZE, height))
    return (x0, y0, x1 - x0, y1 - y0)


@dataclass
class _Drag:
    name: str
    edges: frozenset[str]
    start_rect: Rect
    start_point: np.ndarray            # drawing coordinates of the press


class RectEditor(QWidget):
    """The neutral drawing with one named, editable rectangle per CR."""

    rectChanged = Signal(str, object, object)     # name, old (x, y, w, h), new (x, y, w, h)
    rectSelected = Signal(str)

    def __init__(self, image: np.ndarray | None = None, rects: Mapping[str, Rect] | None = None,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setMouseTracking(True)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setMinimumSize(160, 120)
        self._pixels: np.ndarray | None = None
        self._image = None
        self._rects: dict[str, Rect] = {}
        self._selected: str | None = None
        self._drag: _Drag | None = None
        self._checker = checkerboard_pixmap()
        if image is not None:
            self.set_image(image)
        if rects:
            self.set_rects(rects)

    # -- data -------------------------------------------------------------------------------
    def set_image(self, image: np.ndarray) -> None:
        self._pixels = as_display_array(image)
        self._image = qimage_from_array(self._pixels)
        self.update()

    def image_size(self) -> tuple[int, int]:
        """(width, height) of the drawing; (0, 0) before set_image."""
        return (0, 0) if self._pixels is None else (self._pixels.shape[1], self._pixels.shape[0])

    def set_rects(self, rects: Mapping[str, Rect]) -> None:
        """Replace all rectangles (no signal); the drawing order is the mapping's order."""
        self._cancel_drag()
        self._rects = {name: tuple(int(v) for v in r) for name, r in rects.items()}
        if self._selected not in self._rects:
            self._selected = None
        self.update()

    def set_rect(self, name: str, rect: Rect) -> None:
        """Move one rectangle from code (undo/redo): no signal."""
        if name not in self._rects:
            raise KeyError(f"no rectangle named {name!r}")
        self._cancel_drag()
        self._rects[name] = tuple(int(v) for v in rect)
        self.update()

    def rects(self) -> dict[str, Rect]:
        return dict(self._rects)

    def select(self, name: str | None) -> None:
        """Select from code (no signal)."""
        if name is not None and name not in self._rects:
            raise KeyError(f"no rectangle named {name!r}")
        self._selected = name
        self.update()

    def selected(self) -> str | None:
        return self._selected

    # -- coordinates ------------------------------------------------------------------------
    def _view(self) -> QRectF:
        w, h = self.image_size()
        return fit_rect(w, h, QRectF(self.rect()).adjusted(VIEW_MARGIN, VIEW_MARGIN,
                                                           -VIEW_MARGIN, -VIEW_MARGIN))

    def _scale(self) -> float:
        return self._view().width() / self.image_size()[0]

    def image_to_widget(self, x: float, y: float) -> QPointF:
        view = self._view()
        return QPointF(view.x() + x * self._scale(), view.y() + y * self._scale())

    def widget_to_image(self, pos: QPointF) -> np.ndarray:
        view, scale = self._view(), self._scale()
        return np.array([(pos.x() - view.x()) / scale, (pos.y() - view.y()) / scale])

    def rect_on_screen(self, name: str) -> QRectF:
        x, y, w, h = self._rects[name]
        return QRectF(self.image_to_widget(x, y), self.image_to_widget(x + w, y + h))

    def _hit(self, pos: QPointF) -> tuple[str, frozenset[str]] | None:
        """The rectangle and edges under `pos`: the selected one wins, then the top-most."""
        names = list(self._rects)[::-1]
        if self._selected in self._rects:
            names.remove(self._selected)
            names.insert(0, self._selected)
        for name in names:
            r = self.rect_on_screen(name)
            if not r.adjusted(-HANDLE, -HANDLE, HANDLE, HANDLE).contains(pos):
                continue
            edges = {e for e, near in (("l", abs(pos.x() - r.left())), ("r", abs(pos.x() - r.right())),
                                       ("t", abs(pos.y() - r.top())), ("b", abs(pos.y() - r.bottom())))
                     if near <= HANDLE}
            if edges:
                # A tiny on-screen rect can be near opposite edges at once: keep the closer one.
                if {"l", "r"} <= edges:
                    edges.discard("l" if abs(pos.x() - r.left()) > abs(pos.x() - r.right()) else "r")
                if {"t", "b"} <= edges:
                    edges.discard("t" if abs(pos.y() - r.top()) > abs(pos.y() - r.bottom()) else "b")
                return name, frozenset(edges)
            if r.contains(pos):
                return name, frozenset("lrtb")
        return None

    # -- interaction ------------------------------------------------------------------------
    def mousePressEvent(self, event) -> None:  # noqa: N802
        if event.button() != Qt.MouseButton.LeftButton or self._pixels is None:
            return
        hit = self._hit(event.position())
        if hit is None:
            return
        name, edges = hit
        if name != self._selected:
            self._selected = name
            self.rectSelected.emit(name)
        self._drag = _Drag(name, edges, self._rects[name], self.widget_to_image(event.position()))
        self.update()

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        if self._drag is None:
            hit = self._hit(event.position()) if self._pixels is not None else None
            self.setCursor(_CURSORS[hit[1] if hit else frozenset()])
            return
        delta = np.rint(self.widget_to_image(event.position()) - self._drag.start_point)
        self._rects[self._drag.name] = dragged_rect(self._drag.start_rect, self._drag.edges,
                                                    int(delta[0]), int(delta[1]),
                                                    self.image_size())
        self.update()

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        if event.button() != Qt.MouseButton.LeftButton or self._drag is None:
            return
        self.mouseMoveEvent(event)
        drag, self._drag = self._drag, None
        new = self._rects[drag.name]
        if new != drag.start_rect:
            self.rectChanged.emit(drag.name, drag.start_rect, new)

    def keyPressEvent(self, event) -> None:  # noqa: N802
        steps = {Qt.Key.Key_Left: (-1, 0), Qt.Key.Key_Right: (1, 0),
                 Qt.Key.Key_Up: (0, -1), Qt.Key.Key_Down: (0, 1)}
        if event.key() == Qt.Key.Key_Escape and self._drag is not None:
            self._cancel_drag()
        elif event.key() in steps and self._selected is not None and self._drag is None:
            factor = 10 if event.modifiers() & Qt.KeyboardModifier.ShiftModifier else 1
            dx, dy = steps[event.key()]
            old = self._rects[self._selected]
            new = dragged_rect(old, frozenset("lrtb"), dx * factor, dy * factor, self.image_size())
            if new != old:
                self._rects[self._selected] = new
                self.update()
                self.rectChanged.emit(self._selected, old, new)
        else:
            super().keyPressEvent(event)

    def _cancel_drag(self) -> None:
        if self._drag is not None:
            self._rects[self._drag.name] = self._drag.start_rect
            self._drag = None
            self.update()

    # -- drawing ----------------------------------------------------------------------------
    def paintEvent(self, event) -> None:  # noqa: N802
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor("#3a3a3a"))
        if self._image is not None:
            view = self._view()
            painter.fillRect(view, self._checker)
            painter.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform)
            painter.drawImage(view, self._image)
            for index, name in enumerate(self._rects):
                if name != self._selected:
                    self._paint_rect(painter, name, qcolor(region_colour(index)), selected=False)
            if self._selected is not None:
                index = list(self._rects).index(self._selected)
                self._paint_rect(painter, self._selected, qcolor(region_colour(index)), selected=True)
        painter.end()

    def _paint_rect(self, painter: QPainter, name: str, colour: QColor, selected: bool) -> None:
        r = self.rect_on_screen(name)
        fill = QColor(colour)
        fill.setAlpha(60 if selected else 30)
        painter.fillRect(r, fill)
        painter.setPen(QPen(colour, 3 if selected else 1.5))
        painter.drawRect(r)
        label_rect = painter.fontMetrics().boundingRect(name).adjusted(-3, -1, 3, 1)
        label_rect.moveTopLeft(r.topLeft().toPoint() + QPointF(2, 2).toPoint())
        painter.fillRect(label_rect, QColor(0, 0, 0, 150))
        painter.setPen(colour)
        painter.drawText(label_rect, Qt.AlignmentFlag.AlignCenter, name)
        if selected:
            painter.setPen(QPen(QColor("black"), 1))
            painter.setBrush(QColor("white"))
            for corner in (r.topLeft(), r.topRight(), r.bottomLeft(), r.bottomRight()):
                painter.drawRect(QRectF(corner.x() - 3, corner.y() - 3, 6, 6))
            painter.setBrush(Qt.BrushStyle.NoBrush)
