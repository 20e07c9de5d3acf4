"""A small raster paint canvas for one RGBA layer (a CR sample), with Krita's conventions.

Tools and keys: B brush, E eraser (toggles back to the brush), I colour picker (or Ctrl-click with
any tool), [ and ] shrink / grow the brush, wheel zooms about the cursor, space-drag or
middle-drag pans, Esc cancels the stroke in progress. Onion-skin layers (neutral drawing,
actor's training frame, neighbouring level, ...) are drawn underneath, each with its own opacity.

The brush engine: a round dab with size, hardness (the width of its smooth fall-off; even a
hard brush keeps a one-pixel anti-aliased edge) and opacity, stamped every DAB_SPACING of its
diameter along the stroke; the pointer is smoothed (lazy mouse, `set_smoothing`); with a
tablet, the pen's pressure (QTabletEvent) sets each dab's size and/or strength
(`set_pressure_response`), interpolated between events. The Qt-free maths are in
model.character_editing (PointerSmoother, dab_shape) and below.

A stroke (press, moves, release) stamps round dabs along the brush path into a coverage mask
(max of the dab weights, so overlapping dabs never exceed the brush opacity — Krita's "wash"
mode), and the layer under the stroke is recomputed from its state at the press. On release the
canvas emits `strokeCommitted(x0, y0, old_patch, new_patch)`: only the changed bounding box, old
and new values, so one stroke is one undo step and `apply_patch(x0, y0, old_patch)` reverts it
exactly (napari's paint-undo scheme).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QEvent, QPointF, QRect, QRectF, Qt, Signal
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QWidget

from model.character_editing import PointerSmoother, dab_shape
from model.imaging import composite_over, erase  # noqa: F401 (the canvas's blends)
from widgets.preview import as_display_array, checkerboard_pixmap, fit_rect, qimage_from_array

TOOLS = ("brush", "eraser", "picker")
MIN_BRUSH_SIZE, MAX_BRUSH_SIZE = 1.0, 500.0
SIZE_STEP = 1.25            # [ and ] scale the brush diameter by this factor
DAB_SPACING = 0.1           # distance between dabs, as a fraction of the brush diameter
DEFAULT_SMOOTHING = 0.4     # lazy mouse: each event moves the brush 60 % of the way
MIN_ZOOM, MAX_ZOOM = 0.05, 64.0
WHEEL_ZOOM_STEP = 1.25
CRISP_PIXELS_ZOOM = 6.0     # from this zoom on, pixels are drawn as squares
CONTEXT_OPACITY = 0.45      # the drawing around the layer, dimmed
CONTEXT_FIT_MARGIN = 24     # screen pixels of context kept around the layer by fit_view
CONTEXT_FIT_MAX_ZOOM = 3.0  # with a context, fit_view shows more of it rather than zoom past this


# -- numpy painting core (no Qt) -------------------------------------------------------------

Box = tuple[int, int, int, int]   # (x0, y0, x1, y1), exclusive, in layer pixels


def union_box(a: Box | None, b: Box | None) -> Box | None:
    if a is None:
        return b
    if b is None:
        return a
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def stamp_dab(coverage: np.ndarray, cx: float, cy: float, diameter: float,
              hardness: float, strength: float = 1.0) -> Box | None:
    """Stamp one round dab centred at (cx, cy) (layer pixel coordinates, pixel centres at
    +0.5) into `coverage` (H, W) float32 by taking the maximum. The weight is 1 inside
    hardness x radius and falls smoothly to 0 at the radius; the fall-off is at least one
    pixel wide so a hard brush is still antialiased; the weight is scaled by `strength` (pen
    pressure). Returns the touched box or None."""
    h, w = coverage.shape
    radius = diameter / 2.0
    x0, y0 = max(int(np.floor(cx - radius)), 0), max(int(np.floor(cy - radius)), 0)
    x1, y1 = min(int(np.ceil(cx + radius)) + 1, w), min(int(np.ceil(cy + radius)) + 1, h)
    if x0 >= x1 or y0 >= y1:
        return None
    xs = np.arange(x0, x1, dtype=np.float32) + 0.5 - cx
    ys = np.arange(y0, y1, dtype=np.float32)[:, None] + 0.5 - cy
    distance = np.sqrt(xs * xs + ys * ys)
    falloff_width = max(radius * (1.0 - hardness), 1.0)
    t = np.clip((radius - distance) / falloff_width, 0.0, 1.0)
    weight = t * t * (3.0 - 2.0 * t)            # smoothstep: soft shoulder, no hard ring
    if strength != 1.0:
        weight *= np.float32(strength)
    np.maximum(coverage[y0:y1, x0:x1], weight, out=coverage[y0:y1, x0:x1])
    return (x0, y0, x1, y1)


def dab_centres(start: np.ndarray, end: np.ndarray, spacing: float,
                carried: float) -> tuple[np.ndarray, float]:
    """Dab positions along the segment start->end, `spacing` apart, the first one `spacing -
    carried` after start; returns them (n, 2) and the distance carried past the last dab."""
    length = float(np.hypot(*(end - start)))
    first = spacing - carried
    if length < first:
        return np.empty((0, 2)), carried + length
    distances = np.arange(first, length + 1e-9, spacing)
    fractions = (distances / length)[:, None]
    return start + fractions * (end - start), length - distances[-1]


# -- the widget ------------------------------------------------------------------------------

@dataclass
class _OnionLayer:
    pixels: np.ndarray        # display array kept alive for `image`
    image: QImage
    opacity: float
    visible: bool = True


@dataclass
class _Stroke:
    base: np.ndarray          # the whole layer as it was at the press
    coverage: np.ndarray      # (H, W) float32 max of the dab weights so far
    last_point: np.ndarray    # (2,) layer coordinates of the brush at the previous event
    smoother: PointerSmoother
    last_pressure: float = 1.0
    carried: float = 0.0      # distance travelled since the last dab
    dirty: Box | None = None


class PaintCanvas(QWidget):
    """Paint on one RGBA uint8 layer; see the module docstring for keys and signals."""

    strokeCommitted = Signal(int, int, object, object)   # x0, y0, old_patch, new_patch
    colorPicked = Signal(QColor)
    toolChanged = Signal(str)
    brushChanged = Signal()                              # size, hardness, opacity or colour
    zoomChanged = Signal(float)

    def __init__(self, layer: np.ndarray | None = None, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setMouseTracking(True)                      # brush outline follows the cursor
        self.setCursor(Qt.CursorShape.CrossCursor)
        self.setMinimumSize(120, 90)
        self._layer = np.zeros((0, 0, 4), np.uint8)
        self._layer_image = QImage()
        self._onions: dict[str, _OnionLayer] = {}
        self._context: tuple[np.ndarray, QImage, int, int] | None = None   # source, image, x, y
        self._tool = "brush"
        self._size = 12.0
        self._hardness = 0.7
        self._opacity = 1.0
        self._smoothing = DEFAULT_SMOOTHING
        self._size_follows_pressure = True
        self._opacity_follows_pressure = False
        self._colour = QColor(0, 0, 0)
        self._zoom = 1.0
        self._offset = QPointF(0, 0)          # widget position of the layer's top-left corner
        self._view_fitted = True              # refit on resize until the user zooms or pans
        self._stroke: _Stroke | None = None
        self._pan_anchor: QPointF | None = None
        self._space_held = False
        self._hover: QPointF | None = None
        self._checker = checkerboard_pixmap()
        if layer is not None:
            self.set_layer(layer)

    # -- layer data -------------------------------------------------------------------------
    def set_layer(self, rgba: np.ndarray) -> None:
        """Replace the layer (copied) with an (H, W, 4) uint8 image; a stroke in progress is
        committed first so it is not lost."""
        rgba = np.asarray(rgba)
        if rgba.ndim != 3 or rgba.shape[2] != 4 or rgba.dtype != np.uint8:
            raise ValueError(f"paint layer must be (H, W, 4) uint8, got {rgba.shape} {rgba.dtype}")
        self._finish_stroke()
        resized = rgba.shape[:2] != self._layer.shape[:2]
        self._layer = np.ascontiguousarray(rgba).copy()
        self._layer_image = qimage_from_array(self._layer)
        if resized or self._view_fitted:
            self.fit_view()
        self.update()

    def layer(self) -> np.ndarray:
        """A copy of the current layer."""
        return self._layer.copy()

    def layer_size(self) -> tuple[int, int]:
        """(width, height) of the layer."""
        return self._layer.shape[1], self._layer.shape[0]

    def apply_patch(self, x0: int, y0: int, patch: np.ndarray) -> None:
        """Write `patch` (h, w, 4) into the layer at (x0, y0): redo/undo of a stroke."""
        self._finish_stroke()
        h, w = patch.shape[:2]
        if x0 < 0 or y0 < 0 or y0 + h > self._layer.shape[0] or x0 + w > self._layer.shape[1]:
            raise ValueError(f"patch {w}x{h} at ({x0}, {y0}) does not fit the "
                             f"{self._layer.shape[1]}x{self._layer.shape[0]} layer")
        self._layer[y0:y0 + h, x0:x0 + w] = patch
        self.update()

    # -- onion skins ------------------------------------------------------------------------
    def set_onion_layer(self, name: str, image: np.ndarray | None, opacity: float = 0.5) -> None:
        """Add or replace the onion layer `name` (gray, RGB or RGBA; any size: it is stretched
        over the paint layer). Layers are drawn in the order first added, under the paint
        layer. None removes the layer."""
        if image is None:
            self._onions.pop(name, None)
        else:
            pixels = as_display_array(image)
            previous = self._onions.get(name)
            self._onions[name] = _OnionLayer(pixels, qimage_from_array(pixels), _unit(opacity),
                                             previous.visible if previous else True)
        self.update()

    def set_onion_opacity(self, name: str, opacity: float) -> None:
        self._onions[name].opacity = _unit(opacity)
        self.update()

    def set_onion_visible(self, name: str, visible: bool) -> None:
        self._onions[name].visible = visible
        self.update()

    def set_context(self, image: np.ndarray | None, x: int = 0, y: int = 0) -> None:
        """The drawing around the layer (e.g. the whole neutral drawing around a CR's sample),
        shown dimmed outside the layer so the artist sees where the rectangle sits; layer
        pixel (0, 0) is the image's pixel (x, y). None removes it. Not painted on."""
        if image is None:
            self._context = None
        elif self._context is None or self._context[0] is not image \
                or self._context[2:] != (x, y):
            pixels = as_display_array(image)
            self._context = (image, qimage_from_array(pixels), int(x), int(y))
        if self._view_fitted:
            self.fit_view()
        self.update()

    def has_context(self) -> bool:
        return self._context is not None

    def onion_names(self) -> list[str]:
        return list(self._onions)

    def onion_opacity(self, name: str) -> float:
        return self._onions[name].opacity

    # -- tool and brush ---------------------------------------------------------------------
    # Changing tool, colour or opacity mid-drag commits the stroke so far: the layer under a
    # stroke is recomputed from its base with the current settings, which would otherwise
    # repaint earlier parts of the stroke. Size and hardness only shape new dabs, so they may
    # change mid-stroke ([ and ] while drawing, as in Krita).
    def set_tool(self, tool: str) -> None:
        if tool not in TOOLS:
            raise ValueError(f"unknown tool {tool!r}; expected one of {TOOLS}")
        if tool != self._tool:
            self._finish_stroke()
            self._tool = tool
            self.toolChanged.emit(tool)
            self.update()

    def tool(self) -> str:
        return self._tool

    def set_brush_size(self, diameter: float) -> None:
        self._size = float(np.clip(diameter, MIN_BRUSH_SIZE, MAX_BRUSH_SIZE))
        self.brushChanged.emit()
        self.update()

    def brush_size(self) -> float:
        return self._size

    def set_hardness(self, hardness: float) -> None:
        self._hardness = _unit(hardness)
        self.brushChanged.emit()

    def hardness(self) -> float:
        return self._hardness

    def set_opacity(self, opacity: float) -> None:
        self._finish_stroke()
        self._opacity = _unit(opacity)
        self.brushChanged.emit()

    def opacity(self) -> float:
        return self._opacity

    def set_colour(self, colour: QColor | str | tuple[int, ...]) -> None:
        self._finish_stroke()
        self._colour = QColor(*colour) if isinstance(colour, tuple) else QColor(colour)
        self.brushChanged.emit()

    def colour(self) -> QColor:
        return QColor(self._colour)

    def set_smoothing(self, smoothing: float) -> None:
        """Lazy-mouse smoothing 0 (none) .. 0.95 (strong) of the strokes to come."""
        self._smoothing = float(np.clip(smoothing, 0.0, 0.95))
        self.brushChanged.emit()

    def smoothing(self) -> float:
        return self._smoothing

    def set_pressure_response(self, size: bool, opacity: bool) -> None:
        """Whether a tablet pen's pressure sets the dab size and/or its opacity."""
        self._size_follows_pressure, self._opacity_follows_pressure = bool(size), bool(opacity)
        self.brushChanged.emit()

    def pressure_response(self) -> tuple[bool, bool]:
        return self._size_follows_pressure, self._opacity_follows_pressure

    def grow_brush(self) -> None:
        self.set_brush_size(max(self._size + 1, round(self._size * SIZE_STEP)))

    def shrink_brush(self) -> None:
        self.set_brush_size(min(self._size - 1, round(self._size / SIZE_STEP)))

    # -- view -------------------------------------------------------------------------------
    def fit_view(self) -> None:
        """Zoom and centre so the whole layer is visible (with a context around it, at most
        CONTEXT_FIT_MAX_ZOOM: a big screen shows more of the drawing, not blown-up pixels)."""
        w, h = self.layer_size()
        if w == 0 or h == 0:
            return
        margin = CONTEXT_FIT_MARGIN if self._context is not None else 4
        fitted = fit_rect(w, h, QRectF(self.rect()).adjusted(margin, margin, -margin, -margin))
        self._zoom = fitted.width() / w
        if self._context is not None and self._zoom > CONTEXT_FIT_MAX_ZOOM:
            self._zoom = CONTEXT_FIT_MAX_ZOOM
            centre = fitted.center()
            fitted = QRectF(centre.x() - w * self._zoom / 2, centre.y() - h * self._zoom / 2,
                            w * self._zoom, h * self._zoom)
        self._offset = fitted.topLeft()
        self._view_fitted = True
        self.zoomChanged.emit(self._zoom)
        self.update()

    def set_zoom(self, zoom: float, anchor: QPointF | None = None) -> None:
        """Zoom to `zoom` screen pixels per layer pixel, keeping `anchor` (widget coordinates,
        default the centre) over the same layer point."""
        anchor = QPointF(self.rect().center()) if anchor is None else anchor
        zoom = float(np.clip(zoom, MIN_ZOOM, MAX_ZOOM))
        self._offset = anchor - (anchor - self._offset) * (zoom / self._zoom)
        self._zoom = zoom
        self._view_fitted = False
        self.zoomChanged.emit(zoom)
        self.update()

    def zoom(self) -> float:
        return self._zoom

    def widget_to_layer(self, pos: QPointF) -> np.ndarray:
        """Layer coordinates (float x, y) of a widget position."""
        return np.array([(pos.x() - self._offset.x()) / self._zoom,
                         (pos.y() - self._offset.y()) / self._zoom])

    def layer_to_widget(self, x: float, y: float) -> QPointF:
        return QPointF(self._offset.x() + x * self._zoom, self._offset.y() + y * self._zoom)

    # -- painting ---------------------------------------------------------------------------
    def _begin_stroke(self, pos: QPointF, pressure: float = 1.0) -> None:
        point = self.widget_to_layer(pos)
        self._stroke = _Stroke(base=self._layer.copy(),
                               coverage=np.zeros(self._layer.shape[:2], np.float32),
                               last_point=point, last_pressure=pressure,
                               smoother=PointerSmoother(point, pressure, self._smoothing))
        self._stamp([point], [pressure])

    def _continue_stroke(self, pos: QPointF, pressure: float = 1.0, finish: bool = False) -> None:
        """Dabs from the brush's last position to the smoothed pointer (to the pointer itself
        when `finish`), the pressure interpolated between the two events."""
        stroke = self._stroke
        raw = self.widget_to_layer(pos)
        if finish:
            point = raw
        else:
            point, pressure = stroke.smoother.follow(raw, pressure)
        spacing = max(self._size * DAB_SPACING, 0.5)
        start, start_pressure = stroke.last_point, stroke.last_pressure
        centres, stroke.carried = dab_centres(start, point, spacing, stroke.carried)
        length = float(np.hypot(*(point - start)))
        fractions = (np.hypot(*(centres - start).T) / length) if length > 0 else np.ones(len(centres))
        stroke.last_point, stroke.last_pressure = point, pressure
        self._stamp(centres, start_pressure + fractions * (pressure - start_pressure))

    def _stamp(self, centres, pressures) -> None:
        """Stamp dabs into the coverage and recompute the layer under them from the base."""
        stroke = self._stroke
        touched: Box | None = None
        for (cx, cy), pressure in zip(centres, pressures):
            diameter, strength = dab_shape(self._size, pressure, self._size_follows_pressure,
                                           self._opacity_follows_pressure)
            touched = union_box(touched, stamp_dab(stroke.coverage, cx, cy, diameter,
                                                   self._hardness, strength))
        if touched is None:
            return
        stroke.dirty = union_box(stroke.dirty, touched)
        x0, y0, x1, y1 = touched
        base = stroke.base[y0:y1, x0:x1]
        strength = stroke.coverage[y0:y1, x0:x1] * self._opacity
        if self._tool == "eraser":
            self._layer[y0:y1, x0:x1] = erase(base, strength)
        else:
            rgb = np.array(self._colour.getRgbF()[:3], np.float32)
            self._layer[y0:y1, x0:x1] = composite_over(base, rgb, strength * self._colour.alphaF())
        self.update(self._widget_rect(touched))

    def _finish_stroke(self) -> None:
        """End the stroke in progress: one strokeCommitted if any pixel changed."""
        stroke, self._stroke = self._stroke, None
        if stroke is None or stroke.dirty is None:
            return
        x0, y0, x1, y1 = stroke.dirty
        old = stroke.base[y0:y1, x0:x1].copy()
        new = self._layer[y0:y1, x0:x1].copy()
        if not np.array_equal(old, new):
            self.strokeCommitted.emit(x0, y0, old, new)

    def cancel_stroke(self) -> None:
        """Drop the stroke in progress, restoring the layer; nothing is emitted."""
        stroke, self._stroke = self._stroke, None
        if stroke is not None and stroke.dirty is not None:
            x0, y0, x1, y1 = stroke.dirty
            self._layer[y0:y1, x0:x1] = stroke.base[y0:y1, x0:x1]
            self.update()

    def pick_colour(self, pos: QPointF) -> QColor | None:
        """Take the visible colour (onion skins and layer, as composited on screen, without
        the checkerboard) under `pos` as the brush colour. None when nothing is visible."""
        x, y = self.widget_to_layer(pos)
        w, h = self.layer_size()
        if not (0 <= x < w and 0 <= y < h):
            return None
        premultiplied, alpha = np.zeros(3), 0.0
        layers = [(o.pixels, o.opacity) for o in self._onions.values() if o.visible]
        for pixels, opacity in layers + [(self._layer, 1.0)]:
            rgba = _sample(pixels, x / w, y / h)
            a = rgba[3] * opacity
            premultiplied = rgba[:3] * a + premultiplied * (1.0 - a)
            alpha = a + alpha * (1.0 - a)
        if alpha <= 0:
            return None
        rgb = np.rint(np.clip(premultiplied / alpha, 0, 1) * 255).astype(int)
        picked = QColor(*rgb.tolist())
        self.set_colour(picked)
        self.colorPicked.emit(picked)
        return picked

    # -- events -----------------------------------------------------------------------------
    def mousePressEvent(self, event) -> None:  # noqa: N802
        pos = event.position()
        panning = (event.button() == Qt.MouseButton.MiddleButton
                   or (event.button() == Qt.MouseButton.LeftButton and self._space_held))
        if panning:
            self._pan_anchor = pos
            self.setCursor(Qt.CursorShape.ClosedHandCursor)
        elif event.button() == Qt.MouseButton.LeftButton and self._layer.size:
            picking = (self._tool == "picker"
                       or event.modifiers() & Qt.KeyboardModifier.ControlModifier)
            if picking:
                self.pick_colour(pos)
            else:
                self._begin_stroke(pos)
        event.accept()

    def mouseMoveEvent(self, event) -> None:  # noqa: N802
        pos = event.position()
        previous_hover, self._hover = self._hover, pos
        if self._pan_anchor is not None:
            self._offset += pos - self._pan_anchor
            self._pan_anchor = pos
            self._view_fitted = False
            self.update()
        elif self._stroke is not None:
            self._continue_stroke(pos)
        else:
            self.update(self._outline_rect(previous_hover) | self._outline_rect(pos))

    def mouseReleaseEvent(self, event) -> None:  # noqa: N802
        if self._pan_anchor is not None and event.button() in (
                Qt.MouseButton.MiddleButton, Qt.MouseButton.LeftButton):
            self._pan_anchor = None
            self.setCursor(Qt.CursorShape.OpenHandCursor if self._space_held
                           else Qt.CursorShape.CrossCursor)
        elif event.button() == Qt.MouseButton.LeftButton and self._stroke is not None:
            self._continue_stroke(event.position(), self._stroke.last_pressure, finish=True)
            self._finish_stroke()

    def tabletEvent(self, event) -> None:  # noqa: N802
        """A pen: strokes with its pressure (accepted, so Qt sends no mouse events for it).
        Panning, picking and the keys stay with the mouse handlers."""
        kind = event.type()
        pos, pressure = event.position(), float(event.pressure())
        if kind == QEvent.Type.TabletPress and event.button() == Qt.MouseButton.LeftButton \
                and self._layer.size and self._tool != "picker" and not self._space_held \
                and not event.modifiers() & Qt.KeyboardModifier.ControlModifier:
            self._begin_stroke(pos, pressure)
        elif kind == QEvent.Type.TabletMove and self._stroke is not None:
            self._hover = pos
            self._continue_stroke(pos, pressure)
        elif kind == QEvent.Type.TabletRelease and self._stroke is not None:
            self._continue_stroke(pos, self._stroke.last_pressure, finish=True)
            self._finish_stroke()
        else:
            event.ignore()         # let Qt turn it into mouse events (pan, pick, hover)
            return
        event.accept()

    def wheelEvent(self, event) -> None:  # noqa: N802
        steps = event.angleDelta().y() / 120.0
        if steps:
            self.set_zoom(self._zoom * WHEEL_ZOOM_STEP ** steps, event.position())

    def keyPressEvent(self, event) -> None:  # noqa: N802
        key = event.key()
        if key == Qt.Key.Key_Space and not event.isAutoRepeat():
            self._space_held = True
            self.setCursor(Qt.CursorShape.OpenHandCursor)
        elif key == Qt.Key.Key_B:
            self.set_tool("brush")
        elif key == Qt.Key.Key_E:
            self.set_tool("brush" if self._tool == "eraser" else "eraser")
        elif key == Qt.Key.Key_I:
            self.set_tool("picker")
        elif key == Qt.Key.Key_BracketLeft:
            self.shrink_brush()
        elif key == Qt.Key.Key_BracketRight:
            self.grow_brush()
        elif key == Qt.Key.Key_Escape:
            self.cancel_stroke()
        else:
            super().keyPressEvent(event)

    def keyReleaseEvent(self, event) -> None:  # noqa: N802
        if event.key() == Qt.Key.Key_Space and not event.isAutoRepeat():
            self._space_held = False
            if self._pan_anchor is None:
                self.setCursor(Qt.CursorShape.CrossCursor)
        else:
            super().keyReleaseEvent(event)

    def leaveEvent(self, event) -> None:  # noqa: N802
        self._hover = None
        self.update()

    def resizeEvent(self, event) -> None:  # noqa: N802
        if self._view_fitted:
            self.fit_view()

    # -- drawing ----------------------------------------------------------------------------
    def _widget_rect(self, box: Box):
        x0, y0, x1, y1 = box
        top_left = self.layer_to_widget(x0, y0)
        bottom_right = self.layer_to_widget(x1, y1)
        return QRectF(top_left, bottom_right).toAlignedRect().adjusted(-2, -2, 2, 2)

    def _outline_rect(self, centre: QPointF | None) -> QRect:
        """Screen area of the brush outline at `centre` (empty for None)."""
        if centre is None:
            return QRect()
        reach = self._size / 2 * self._zoom + 3
        return QRectF(centre.x() - reach, centre.y() - reach, 2 * reach, 2 * reach).toAlignedRect()

    def paintEvent(self, event) -> None:  # noqa: N802
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor("#3a3a3a"))
        w, h = self.layer_size()
        if w and h:
            target = QRectF(self._offset, self.layer_to_widget(w, h))
            # Crisp pixels when zoomed in far enough to see them (what the artist paints),
            # smooth below that so line art at the drawing's resolution is not jagged.
            painter.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform,
                                  self._zoom < CRISP_PIXELS_ZOOM)
            if self._context is not None:
                _, image, cx, cy = self._context
                painter.setOpacity(CONTEXT_OPACITY)
                painter.drawImage(QRectF(self.layer_to_widget(-cx, -cy),
                                         self.layer_to_widget(image.width() - cx,
                                                              image.height() - cy)), image)
                painter.setOpacity(1.0)
            painter.fillRect(target, self._checker)
            for onion in self._onions.values():
                if onion.visible and onion.opacity > 0:
                    painter.setOpacity(onion.opacity)
                    painter.drawImage(target, onion.image)
            painter.setOpacity(1.0)
            painter.drawImage(target, self._layer_image)
            if self._context is not None:
                painter.setPen(QPen(QColor(255, 255, 255, 140), 1))
                painter.setBrush(Qt.BrushStyle.NoBrush)
                painter.drawRect(target.adjusted(-1, -1, 0, 0))
            self._draw_brush_outline(painter)
        painter.end()

    def _draw_brush_outline(self, painter: QPainter) -> None:
        if self._hover is None or self._tool == "picker" or self._pan_anchor is not None:
            return
        radius = self._size / 2 * self._zoom
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        for colour, width in ((QColor(0, 0, 0, 160), 3), (QColor(255, 255, 255, 220), 1)):
            pen = QPen(colour, width)
            if self._tool == "eraser":
                pen.setStyle(Qt.PenStyle.DashLine)
            painter.setPen(pen)
            painter.drawEllipse(self._hover, radius, radius)


def _unit(value: float) -> float:
    return float(np.clip(value, 0.0, 1.0))


def _sample(pixels: np.ndarray, u: float, v: float) -> np.ndarray:
    """RGBA in [0, 1] of the pixel at fractional position (u, v) of an image of any kind."""
    h, w = pixels.shape[:2]
    value = pixels[min(int(v * h), h - 1), min(int(u * w), w - 1)].astype(np.float64) / 255.0
    if pixels.ndim == 2:
        return np.array([value, value, value, 1.0])
    if pixels.shape[2] == 3:
        return np.append(value, 1.0)
    return value
