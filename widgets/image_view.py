"""ImageView: a zoomable, pannable view of one grayscale or RGB image in image-pixel coordinates.

Coordinates: the centre of pixel ``img[row, col]`` is at ``(x=col, y=row)`` — the same convention
as numpy indices, OpenCV centroids (LED points) and polygon vertices in ``regions.json``; the
image therefore spans ``[-0.5, w - 0.5] x [-0.5, h - 0.5]``. y grows downwards.

Mouse: wheel zooms, left-drag pans; a left click without dragging emits ``imageClicked(x, y)``.
An optional colour-mapped overlay (e.g. a signed difference image) is drawn over the image with
an opacity; with ``fade=True`` values near zero are transparent so the face stays visible.
"""
from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from widgets import common  # noqa: F401  (configures pyqtgraph: row-major images)

PIXEL_CENTRE_OFFSET = -0.5  # ImageItem draws pixel c over [c, c+1); shift so c is its centre


class ImageView(pg.GraphicsView):
    """One image (+ optional overlay) in a ViewBox with locked aspect ratio and y down."""

    imageClicked = QtCore.Signal(float, float)  # left click without drag, image coords
    imageHovered = QtCore.Signal(float, float)  # mouse moved over the view, image coords

    CLICK_SLOP_PX = 4  # a press/release further apart than this is a drag, not a click

    def __init__(self, image: np.ndarray | None = None, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent, background=(30, 30, 30))
        self.viewBox = pg.ViewBox(lockAspect=True, invertY=True, enableMenu=False)
        self.setCentralItem(self.viewBox)
        self.imageItem = pg.ImageItem()
        self.imageItem.setPos(PIXEL_CENTRE_OFFSET, PIXEL_CENTRE_OFFSET)
        self.overlayItem = pg.ImageItem()
        self.overlayItem.setPos(PIXEL_CENTRE_OFFSET, PIXEL_CENTRE_OFFSET)
        self.overlayItem.setZValue(1)
        self.overlayItem.hide()
        self.viewBox.addItem(self.imageItem)
        self.viewBox.addItem(self.overlayItem)
        self._image: np.ndarray | None = None
        self._press_pos: QtCore.QPointF | None = None
        self.setFocusPolicy(QtCore.Qt.FocusPolicy.StrongFocus)
        self.viewport().setMouseTracking(True)
        if image is not None:
            self.set_image(image)

    # ----------------------------------------------------------------------------- data
    def set_image(self, image: np.ndarray, *, fit: bool | None = None) -> None:
        """Show ``image`` (uint8/float ``(H, W)`` or ``(H, W, 3|4)``). The view is fitted to the
        image the first time and whenever its size changes, unless ``fit`` says otherwise."""
        img = np.asarray(image)
        if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] in (3, 4))):
            raise ValueError(f"image: expected (H, W) or (H, W, 3|4), got shape {img.shape}")
        size_changed = self._image is None or self._image.shape[:2] != img.shape[:2]
        self._image = img
        if img.dtype == np.uint8:
            self.imageItem.setImage(img, levels=(0, 255))
        else:
            finite = img[np.isfinite(img)]
            lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
            self.imageItem.setImage(img, levels=(lo, hi if hi > lo else lo + 1.0))
        if self.overlayItem.image is not None and self.overlayItem.image.shape[:2] != img.shape[:2]:
            self.clear_overlay()
        if fit if fit is not None else size_changed:
            self.fit_image()

    def image(self) -> np.ndarray | None:
        return self._image

    def image_size(self) -> tuple[int, int] | None:
        """(width, height) of the current image, or None."""
        return None if self._image is None else (self._image.shape[1], self._image.shape[0])

    def fit_image(self) -> None:
        """Zoom so the whole image is visible."""
        size = self.image_size()
        if size is not None:
            rect = QtCore.QRectF(PIXEL_CENTRE_OFFSET, PIXEL_CENTRE_OFFSET, size[0], size[1])
            self.viewBox.setRange(rect=rect, padding=0.02)

    def set_overlay(self, data: np.ndarray, *, colormap: str = "CET-D1",
                   levels: tuple[float, float] | None = None, opacity: float = 0.7,
                   fade: bool = True) -> None:
        """Colour-map ``data`` (float ``(H, W)``, the image's size) over the image.

        ``levels`` default to ``(-m, m)`` with ``m = max |data|`` when data has negative values
        (a signed difference image on a diverging map) and to ``(0, max)`` otherwise. With
        ``fade`` the colours' alpha grows with the distance from the map's zero, so unchanged
        pixels leave the image underneath visible."""
        arr = np.asarray(data, dtype=np.float32)
        size = self.image_size()
        if arr.ndim != 2 or (size is not None and arr.shape != (size[1], size[0])):
            raise ValueError(f"overlay: expected a 2-D array of the image's shape "
                             f"{None if size is None else (size[1], size[0])}, got {arr.shape}")
        signed = levels[0] < 0 if levels is not None else bool(np.nanmin(arr) < 0)
        if levels is None:
            peak = float(np.nanmax(np.abs(arr))) or 1.0
            levels = (-peak, peak) if signed else (0.0, peak)
        lut = pg.colormap.get(colormap).getLookupTable(nPts=256, alpha=True)
        if fade:
            ramp = np.linspace(-1.0, 1.0, 256) if signed else np.linspace(0.0, 1.0, 256)
            lut[:, 3] = np.clip(np.abs(ramp) * 1.5, 0.0, 1.0) * 255
        self.overlayItem.setImage(arr, levels=levels, lut=lut)
        self.overlayItem.setOpacity(opacity)
        self.overlayItem.show()

    def set_overlay_opacity(self, opacity: float) -> None:
        self.overlayItem.setOpacity(float(np.clip(opacity, 0.0, 1.0)))

    def overlay_opacity(self) -> float:
        return self.overlayItem.opacity()

    def clear_overlay(self) -> None:
        self.overlayItem.clear()
        self.overlayItem.hide()

    def has_overlay(self) -> bool:
        return self.overlayItem.isVisible()

    # ----------------------------------------------------------------------- coordinates
    def map_to_image(self, viewport_pos: QtCore.QPointF | QtCore.QPoint) -> QtCore.QPointF:
        """Viewport (widget) position -> image coordinates."""
        return self.viewBox.mapSceneToView(self.mapToScene(QtCore.QPoint(
            round(viewport_pos.x()), round(viewport_pos.y()))))

    def map_from_image(self, x: float, y: float) -> QtCore.QPoint:
        """Image coordinates -> viewport position (for overlays and tests driving the mouse)."""
        return self.mapFromScene(self.viewBox.mapViewToScene(QtCore.QPointF(x, y)))

    def image_units_per_pixel(self) -> float:
        """How many image pixels one screen pixel spans at the current zoom."""
        return float(self.viewBox.viewPixelSize()[0])

    # ---------------------------------------------------------------------------- mouse
    def mousePressEvent(self, ev: QtGui.QMouseEvent) -> None:
        if ev.button() == QtCore.Qt.MouseButton.LeftButton:
            self._press_pos = ev.position()
        super().mousePressEvent(ev)

    def mouseMoveEvent(self, ev: QtGui.QMouseEvent) -> None:
        p = self.map_to_image(ev.position())
        self.imageHovered.emit(p.x(), p.y())
        super().mouseMoveEvent(ev)

    def mouseReleaseEvent(self, ev: QtGui.QMouseEvent) -> None:
        press, self._press_pos = self._press_pos, None
        if (ev.button() == QtCore.Qt.MouseButton.LeftButton and press is not None
                and (ev.position() - press).manhattanLength() <= self.CLICK_SLOP_PX):
            p = self.map_to_image(ev.position())
            self.imageClicked.emit(p.x(), p.y())
        super().mouseReleaseEvent(ev)
