"""PolygonEditor: draw and edit several named polygons over an image (the Regions page's CRs).

Interactions (every finished edit emits exactly one signal, so the app pushes one undo command):

- Drawing (after ``start_drawing(name)``): click to add vertices; Enter, a double-click or a click
  on the first vertex closes the polygon (>= 3 vertices) -> ``polygonAdded(name, pts)``;
  Esc cancels; Backspace removes the last vertex. Dragging still pans.
- Editing: click inside a polygon selects it (``polygonSelected(index)``, -1 = none); drag a
  vertex, or drag inside a polygon to move it whole -> ``polygonChanged(index, old, new)`` at the
  release, ``polygonPreview(index, pts)`` while dragging; Shift/Ctrl+press on an edge inserts a
  vertex there (and drags it) and a double-click on an edge inserts one; right-click on a vertex,
  or Delete with a vertex selected, deletes it (polygons keep >= 3 vertices); Delete with only
  the polygon selected removes it -> ``polygonRemoved(index, name, pts)``; Esc deselects.

The editor applies its own edits before emitting; the setters (``set_polygon``, ``add_polygon``,
``remove_polygon``, ...) emit nothing, so undo/redo can call them freely. Vertices are kept inside
the image (pixel-centre coordinates, see ``widgets.image_view``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from widgets.common import SELECTION_COLOUR, as_points, qcolor, region_colour
from widgets.image_view import ImageView

Qt = QtCore.Qt
MIN_VERTICES = 3


@dataclass
class _Shape:
    """One polygon and the graphics items that draw it."""
    name: str
    pts: np.ndarray
    outline: QtWidgets.QGraphicsPolygonItem
    handles: pg.ScatterPlotItem
    label: pg.TextItem


@dataclass
class _Drag:
    """A vertex or whole-polygon drag in progress."""
    index: int
    vertex: int | None          # None = the whole polygon moves
    start: np.ndarray           # image position of the press
    before: np.ndarray          # polygon before the interaction (old value of the signal)
    grabbed: np.ndarray         # polygon when the drag started (after an inserted vertex)


def _segment_distances(pts: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from ``p`` to every closed-polygon edge (i -> i+1) and the nearest points."""
    a, b = pts, np.roll(pts, -1, axis=0)
    ab = b - a
    length2 = np.maximum((ab ** 2).sum(axis=1), 1e-12)
    t = np.clip(((p - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
    nearest = a + t[:, None] * ab
    return np.hypot(*(nearest - p).T), nearest


def _qpolygon(pts: np.ndarray) -> QtGui.QPolygonF:
    return QtGui.QPolygonF([QtCore.QPointF(x, y) for x, y in pts])


DEFAULT_FILL_ALPHA = 50


class PolygonEditor(ImageView):
    polygonAdded = QtCore.Signal(str, object)            # name, pts (n, 2)
    polygonChanged = QtCore.Signal(int, object, object)  # index, old pts, new pts
    polygonRemoved = QtCore.Signal(int, str, object)     # index, name, pts
    polygonPreview = QtCore.Signal(int, object)          # index, pts (live, during a drag)
    polygonSelected = QtCore.Signal(int)                 # index, -1 = none
    drawingChanged = QtCore.Signal(bool)

    HANDLE_PX = 7  # hit distance around vertices and edges, in screen pixels

    def __init__(self, image: np.ndarray | None = None, parent: QtWidgets.QWidget | None = None):
        super().__init__(image, parent)
        self._shapes: list[_Shape] = []
        self._selected = -1
        self._selected_vertex: int | None = None
        self._drag: _Drag | None = None
        self._draft: list[np.ndarray] | None = None
        self._draft_name = ""
        self._cursor: np.ndarray | None = None
        self._draft_path = pg.PlotCurveItem(pen=pg.mkPen(SELECTION_COLOUR, width=2))
        self._draft_band = pg.PlotCurveItem(pen=pg.mkPen(SELECTION_COLOUR, width=1,
                                                         style=Qt.PenStyle.DashLine))
        self._draft_handles = pg.ScatterPlotItem(size=8, pen=pg.mkPen("k"),
                                                 brush=pg.mkBrush(SELECTION_COLOUR))
        for item in (self._draft_path, self._draft_band, self._draft_handles):
            item.setZValue(20)
            self.viewBox.addItem(item)
        self.imageClicked.connect(self._on_click)
        self.imageHovered.connect(self._on_hover)

    # ------------------------------------------------------------------ data (no signals)
    def set_polygons(self, polygons: Sequence[tuple[str, np.ndarray]]) -> None:
        """Replace every polygon by ``[(name, pts), ...]``; keeps the selection if it still
        exists."""
        for shape in self._shapes:
            self._remove_items(shape)
        self._shapes = []
        for name, pts in polygons:
            self._shapes.append(self._make_shape(name, self._checked(pts)))
        if self._selected >= len(self._shapes):
            self._selected, self._selected_vertex = -1, None
        self._restyle()

    def polygons(self) -> list[tuple[str, np.ndarray]]:
        return [(s.name, s.pts.copy()) for s in self._shapes]

    def count(self) -> int:
        return len(self._shapes)

    def polygon(self, index: int) -> np.ndarray:
        return self._shapes[index].pts.copy()

    def polygon_name(self, index: int) -> str:
        return self._shapes[index].name

    def add_polygon(self, name: str, pts: np.ndarray, index: int | None = None) -> int:
        """Insert a polygon (at the end by default); returns its index."""
        index = len(self._shapes) if index is None else index
        self._shapes.insert(index, self._make_shape(name, self._checked(pts)))
        if 0 <= self._selected and index <= self._selected:
            self._selected += 1
        self._restyle()
        return index

    def set_polygon(self, index: int, pts: np.ndarray) -> None:
        shape = self._shapes[index]
        shape.pts = self._checked(pts)
        if self._selected_vertex is not None and index == self._selected \
                and self._selected_vertex >= len(shape.pts):
            self._selected_vertex = None
        self._redraw(shape)
        self._restyle()

    def set_polygon_name(self, index: int, name: str) -> None:
        self._shapes[index].name = name
        self._shapes[index].label.setText(name)

    def remove_polygon(self, index: int) -> None:
        self._remove_items(self._shapes.pop(index))
        if index == self._selected:
            self._selected, self._selected_vertex = -1, None
        elif index < self._selected:
            self._selected -= 1
        self._restyle()

    def selected_index(self) -> int:
        return self._selected

    def selected_vertex(self) -> int | None:
        return self._selected_vertex

    def set_selected_index(self, index: int) -> None:
        """Select polygon ``index`` (-1 = none); emits polygonSelected when it changes."""
        index = index if 0 <= index < len(self._shapes) else -1
        changed = index != self._selected
        self._selected, self._selected_vertex = index, None
        self._restyle()
        if changed:
            self.polygonSelected.emit(index)

    # ------------------------------------------------------------------------- drawing
    def start_drawing(self, name: str = "") -> None:
        """Enter drawing mode; the closed polygon gets ``name`` (default ``ROI<n>``)."""
        self._draft = []
        self._draft_name = name or self._free_name()
        self.set_selected_index(-1)
        self._update_draft()
        self.setFocus()
        self.drawingChanged.emit(True)

    def is_drawing(self) -> bool:
        return self._draft is not None

    def draft_vertices(self) -> np.ndarray:
        return as_points(self._draft or [])

    def cancel_drawing(self) -> None:
        if self._draft is not None:
            self._end_draft()

    def finish_drawing(self) -> bool:
        """Close the polygon being drawn; False (and still drawing) with < 3 vertices."""
        if self._draft is None or len(self._draft) < MIN_VERTICES:
            return False
        name, pts = self._draft_name, as_points(self._draft)
        self._end_draft()
        index = self.add_polygon(name, pts)
        self.set_selected_index(index)
        self.polygonAdded.emit(name, pts.copy())
        return True

    def _end_draft(self) -> None:
        self._draft = None
        self._update_draft()
        self.drawingChanged.emit(False)

    def _free_name(self) -> str:
        taken = {s.name for s in self._shapes}
        return next(f"ROI{i}" for i in range(len(taken) + 1) if f"ROI{i}" not in taken)

    def _on_click(self, x: float, y: float) -> None:
        if self._draft is None:
            return
        p = self._clamped(np.array([x, y]))
        if len(self._draft) >= MIN_VERTICES and self._near(self._draft[0], p):
            self.finish_drawing()
            return
        self._draft.append(p)
        self._update_draft()

    def _on_hover(self, x: float, y: float) -> None:
        if self._draft is not None:
            self._cursor = self._clamped(np.array([x, y]))
            self._update_draft()

    def _update_draft(self) -> None:
        if not self._draft:
            for item in (self._draft_path, self._draft_band):
                item.setData([], [])
            self._draft_handles.setData([], [])
            return
        pts = as_points(self._draft)
        self._draft_path.setData(pts[:, 0], pts[:, 1])
        self._draft_handles.setData(pts[:, 0], pts[:, 1])
        if self._cursor is not None:
            band = np.vstack([pts[-1], self._cursor])
            self._draft_band.setData(band[:, 0], band[:, 1])

    # -------------------------------------------------------------------------- mouse
    def mousePressEvent(self, ev: QtGui.QMouseEvent) -> None:
        if self._draft is None and self._start_interaction(ev):
            ev.accept()
            return
        super().mousePressEvent(ev)

    def mouseMoveEvent(self, ev: QtGui.QMouseEvent) -> None:
        if self._drag is None:
            super().mouseMoveEvent(ev)
            return
        p = self._image_pos(ev)
        shape = self._shapes[self._drag.index]
        pts = self._drag.grabbed.copy()
        if self._drag.vertex is None:
            pts = self._moved_inside(pts, p - self._drag.start)
        else:
            pts[self._drag.vertex] = self._clamped(p)
        shape.pts = pts
        self._redraw(shape)
        self.polygonPreview.emit(self._drag.index, pts.copy())
        ev.accept()

    def mouseReleaseEvent(self, ev: QtGui.QMouseEvent) -> None:
        if self._drag is None:
            super().mouseReleaseEvent(ev)
            return
        drag, self._drag = self._drag, None
        new = self._shapes[drag.index].pts
        if new.shape != drag.before.shape or not np.array_equal(new, drag.before):
            self.polygonChanged.emit(drag.index, drag.before.copy(), new.copy())
        ev.accept()

    def mouseDoubleClickEvent(self, ev: QtGui.QMouseEvent) -> None:
        if ev.button() != Qt.MouseButton.LeftButton:
            super().mouseDoubleClickEvent(ev)
        elif self._draft is not None:
            # A real double-click arrives after the click that already added this vertex;
            # a bare double-click event (e.g. synthesised) still places it.
            p = self._clamped(self._image_pos(ev))
            if not self._draft or not self._near(self._draft[-1], p):
                self._draft.append(p)
            self.finish_drawing()
        elif self._hit_vertex(self._image_pos(ev)) is None:
            edge = self._hit_edge(self._image_pos(ev))
            if edge is not None:
                index, before, after, vertex = self._inserted(*edge)
                self._commit(index, before, after, vertex)
        ev.accept()

    def _start_interaction(self, ev: QtGui.QMouseEvent) -> bool:
        """Claim a press that starts an edit; False lets it through (pan, zoom)."""
        p = self._image_pos(ev)
        if ev.button() == Qt.MouseButton.RightButton:
            hit = self._hit_vertex(p)
            if hit is not None:
                self._delete_vertex(*hit)
            return hit is not None
        if ev.button() != Qt.MouseButton.LeftButton:
            return False
        inserting = ev.modifiers() & (Qt.KeyboardModifier.ShiftModifier
                                      | Qt.KeyboardModifier.ControlModifier)
        edge = self._hit_edge(p) if inserting else None
        if edge is not None:
            index, before, after, vertex = self._inserted(*edge)
            self._shapes[index].pts = after
            self._redraw(self._shapes[index])
            self._begin_drag(index, vertex, p, before)
            return True
        hit = self._hit_vertex(p)
        if hit is not None:
            self._begin_drag(hit[0], hit[1], p, self._shapes[hit[0]].pts.copy())
            return True
        inside = self._hit_inside(p)
        if inside is not None:
            self._begin_drag(inside, None, p, self._shapes[inside].pts.copy())
            return True
        self.set_selected_index(-1)
        return False

    def _begin_drag(self, index: int, vertex: int | None, p: np.ndarray,
                    before: np.ndarray) -> None:
        self.set_selected_index(index)
        self._selected_vertex = vertex
        self._restyle()
        self._drag = _Drag(index, vertex, p, before, self._shapes[index].pts.copy())

    # ----------------------------------------------------------------------- keyboard
    def keyPressEvent(self, ev: QtGui.QKeyEvent) -> None:
        key = ev.key()
        if self._draft is not None:
            if key in (Qt.Key.Key_Return, Qt.Key.Key_Enter):
                self.finish_drawing()
            elif key == Qt.Key.Key_Escape:
                self.cancel_drawing()
            elif key == Qt.Key.Key_Backspace:
                if self._draft:
                    self._draft.pop()
                self._update_draft()
            else:
                super().keyPressEvent(ev)
                return
        elif key in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace) and self._selected >= 0:
            if self._selected_vertex is not None:
                self._delete_vertex(self._selected, self._selected_vertex)
            else:
                self._remove_selected()
        elif key == Qt.Key.Key_Escape and self._selected >= 0:
            self.set_selected_index(-1)
        else:
            super().keyPressEvent(ev)
            return
        ev.accept()

    # -------------------------------------------------------------------------- edits
    def _delete_vertex(self, index: int, vertex: int) -> None:
        before = self._shapes[index].pts
        if len(before) <= MIN_VERTICES:
            return
        self._commit(index, before.copy(), np.delete(before, vertex, axis=0), None)

    def _remove_selected(self) -> None:
        index = self._selected
        name, pts = self._shapes[index].name, self._shapes[index].pts.copy()
        self.remove_polygon(index)
        self.polygonSelected.emit(-1)
        self.polygonRemoved.emit(index, name, pts)

    def _inserted(self, index: int, edge: int, point: np.ndarray):
        """(index, before, after, new vertex index) for a vertex inserted after ``edge``."""
        before = self._shapes[index].pts.copy()
        after = np.insert(before, edge + 1, self._clamped(point), axis=0)
        return index, before, after, edge + 1

    def _commit(self, index: int, before: np.ndarray, after: np.ndarray,
                vertex: int | None) -> None:
        self.set_polygon(index, after)
        self.set_selected_index(index)
        self._selected_vertex = vertex
        self._restyle()
        self.polygonChanged.emit(index, before, after.copy())

    # ------------------------------------------------------------------------ geometry
    def _image_pos(self, ev: QtGui.QMouseEvent) -> np.ndarray:
        p = self.map_to_image(ev.position())
        return np.array([p.x(), p.y()])

    def _tolerance(self) -> float:
        return self.HANDLE_PX * self.image_units_per_pixel()

    def _near(self, a: np.ndarray, b: np.ndarray) -> bool:
        return float(np.hypot(*(a - b))) <= self._tolerance()

    def _search_order(self) -> list[int]:
        """Selected polygon first, then the others from the top (last drawn) down."""
        order = list(range(len(self._shapes) - 1, -1, -1))
        if self._selected >= 0:
            order.remove(self._selected)
            order.insert(0, self._selected)
        return order

    def _hit_vertex(self, p: np.ndarray) -> tuple[int, int] | None:
        tol = self._tolerance()
        for index in self._search_order():
            d = np.hypot(*(self._shapes[index].pts - p).T)
            if d.min() <= tol:
                return index, int(d.argmin())
        return None

    def _hit_edge(self, p: np.ndarray) -> tuple[int, int, np.ndarray] | None:
        tol = self._tolerance()
        for index in self._search_order():
            d, nearest = _segment_distances(self._shapes[index].pts, p)
            if d.min() <= tol:
                return index, int(d.argmin()), nearest[d.argmin()]
        return None

    def _hit_inside(self, p: np.ndarray) -> int | None:
        point = QtCore.QPointF(*p)
        for index in self._search_order():
            if _qpolygon(self._shapes[index].pts).containsPoint(point, Qt.FillRule.OddEvenFill):
                return index
        return None

    def _bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        size = self.image_size()
        return None if size is None else (np.zeros(2), np.array(size, float) - 1.0)

    def _clamped(self, p: np.ndarray) -> np.ndarray:
        bounds = self._bounds()
        return p.astype(float) if bounds is None else np.clip(p, *bounds)

    def _moved_inside(self, pts: np.ndarray, delta: np.ndarray) -> np.ndarray:
        """``pts + delta`` with delta limited so that the polygon stays in the image."""
        bounds = self._bounds()
        if bounds is not None:
            delta = np.clip(delta, bounds[0] - pts.min(axis=0), bounds[1] - pts.max(axis=0))
        return pts + delta

    def _checked(self, pts) -> np.ndarray:
        return as_points(pts, minimum=MIN_VERTICES, what="polygon").copy()

    # ------------------------------------------------------------------------ drawing
    def _make_shape(self, name: str, pts: np.ndarray) -> _Shape:
        outline = QtWidgets.QGraphicsPolygonItem()
        handles = pg.ScatterPlotItem(size=7)
        label = pg.TextItem(name, anchor=(0.5, 0.5))
        for z, item in enumerate((outline, handles, label)):
            item.setZValue(10 + z)
            self.viewBox.addItem(item)
        shape = _Shape(name, pts, outline, handles, label)
        self._redraw(shape)
        return shape

    def _remove_items(self, shape: _Shape) -> None:
        for item in (shape.outline, shape.handles, shape.label):
            self.viewBox.removeItem(item)

    def _redraw(self, shape: _Shape) -> None:
        shape.outline.setPolygon(_qpolygon(shape.pts))
        shape.handles.setData(shape.pts[:, 0], shape.pts[:, 1])
        shape.label.setPos(*shape.pts.mean(axis=0))

    def fill_alpha(self) -> int:
        return getattr(self, "_fill_alpha", DEFAULT_FILL_ALPHA)

    def set_fill_alpha(self, alpha: int) -> None:
        """Opacity 0..255 of the polygons' fills (0: outlines only, the image stays visible)."""
        self._fill_alpha = int(alpha)
        self._restyle()

    def _restyle(self) -> None:
        """Colours: each polygon its own; the selected one white with bigger handles and its
        selected vertex filled."""
        for index, shape in enumerate(self._shapes):
            selected = index == self._selected
            colour = SELECTION_COLOUR if selected else region_colour(index)
            pen = QtGui.QPen(qcolor(colour), 3 if selected else 2)
            pen.setCosmetic(True)
            shape.outline.setPen(pen)
            shape.outline.setBrush(QtGui.QBrush(qcolor(region_colour(index), self.fill_alpha())))
            brushes = [pg.mkBrush(colour)] * len(shape.pts)
            if selected and self._selected_vertex is not None:
                brushes[self._selected_vertex] = pg.mkBrush(255, 60, 60)
            shape.handles.setBrush(brushes)
            shape.handles.setSize(9 if selected else 6)
            shape.handles.setPen(pg.mkPen("k"))
            shape.label.setColor(qcolor(colour))
