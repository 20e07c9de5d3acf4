"""Image preview pane and the full-screen character output window.

`PreviewPane` shows one numpy image scaled to fit with its aspect kept: grayscale (uint8 or
float, the latter stretched min..max for e.g. the Laplacian-normalised frame), RGB, or RGBA drawn
over a checkerboard so transparency is visible. Updates wrap the array's buffer in a QImage
(no Python-level pixel work), so a pane can be fed at video rate.

`OutputWindow` is a separate top-level window showing only the character, for streaming or
capture: full screen on a chosen display, Esc leaves full screen.
"""
from __future__ import annotations

import time

import numpy as np
from PySide6.QtCore import QRectF, Qt, QTimer, Signal
from PySide6.QtGui import QColor, QGuiApplication, QImage, QPainter, QPixmap, QScreen
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

HINT_MS = 4000      # how long the full-screen output window says how to leave

_QIMAGE_FORMATS = {1: QImage.Format.Format_Grayscale8, 3: QImage.Format.Format_RGB888,
                   4: QImage.Format.Format_RGBA8888}


def as_display_array(image: np.ndarray) -> np.ndarray:
    """Contiguous uint8 (H, W) / (H, W, 3|4) for display; float gray is stretched min..max."""
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[..., 0]
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] not in (3, 4)):
        raise ValueError(f"cannot display an image of shape {arr.shape}: "
                         "expected (H, W), (H, W, 3) or (H, W, 4)")
    if arr.dtype != np.uint8:
        arr = arr.astype(np.float32)
        lo, hi = float(arr.min(initial=0.0)), float(arr.max(initial=0.0))
        arr = ((arr - lo) * (255.0 / max(hi - lo, 1e-12))).astype(np.uint8)
    return np.ascontiguousarray(arr)


def qimage_from_array(arr: np.ndarray) -> QImage:
    """A QImage viewing `arr`'s memory (no copy): the caller must keep `arr` alive and
    contiguous while the image is in use. `arr` is uint8 (H, W), (H, W, 3) or (H, W, 4)."""
    channels = 1 if arr.ndim == 2 else arr.shape[2]
    h, w = arr.shape[:2]
    return QImage(arr.data, w, h, arr.strides[0], _QIMAGE_FORMATS[channels])


def checkerboard_pixmap(cell: int = 8, light: str = "#d8d8d8", dark: str = "#a8a8a8") -> QPixmap:
    """A 2x2-cell tile for a QBrush, the usual 'this is transparent' backdrop."""
    tile = QPixmap(2 * cell, 2 * cell)
    tile.fill(QColor(light))
    painter = QPainter(tile)
    painter.fillRect(0, 0, cell, cell, QColor(dark))
    painter.fillRect(cell, cell, cell, cell, QColor(dark))
    painter.end()
    return tile


def fit_rect(image_w: int, image_h: int, area: QRectF) -> QRectF:
    """The largest rectangle of the image's aspect centred in `area`."""
    scale = min(area.width() / image_w, area.height() / image_h)
    w, h = image_w * scale, image_h * scale
    return QRectF(area.x() + (area.width() - w) / 2, area.y() + (area.height() - h) / 2, w, h)


class PreviewPane(QWidget):
    """Shows a numpy image fitted to the widget, with an optional caption and FPS readout.

    set_image(arr) at any rate; set_caption(text); set_show_fps(True) to overlay the rate at
    which new images are actually painted (frames displayed, not frames offered: several
    set_image calls between two repaints count once). `image_rect()` is where the image is
    drawn, in widget coordinates.
    """

    _FPS_SMOOTHING = 0.1   # weight of the newest frame interval in the average

    def __init__(self, image: np.ndarray | None = None, caption: str = "",
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setMinimumSize(64, 48)
        self.setAttribute(Qt.WidgetAttribute.WA_OpaquePaintEvent)
        self._array: np.ndarray | None = None
        self._qimage: QImage | None = None
        self._has_alpha = False
        self._caption = caption
        self._show_fps = False
        self._fps = 0.0
        self._last_frame_time: float | None = None
        self._generation = 0                 # bumped by set_image
        self._painted_generation = 0         # generation on screen
        self._smooth = True
        self._background = QColor("#202020")
        self._checker = checkerboard_pixmap()
        self._show_checker = True            # under transparent images
        if image is not None:
            self.set_image(image)

    # -- data -------------------------------------------------------------------------------
    def set_image(self, image: np.ndarray | None) -> None:
        """Show `image` (None clears). The pane keeps its own reference to the display array."""
        self._generation += 1
        if image is None:
            self._array, self._qimage = None, None
        else:
            self._array = as_display_array(image)
            self._qimage = qimage_from_array(self._array)
            self._has_alpha = self._array.ndim == 3 and self._array.shape[2] == 4
        self.update()

    def image(self) -> np.ndarray | None:
        return self._array

    def set_caption(self, text: str) -> None:
        self._caption = text
        self.update()

    def caption(self) -> str:
        return self._caption

    def set_show_fps(self, show: bool) -> None:
        self._show_fps = show
        self.update()

    def fps(self) -> float:
        """Average rate of newly painted images, frames per second."""
        return self._fps

    def set_smooth(self, smooth: bool) -> None:
        """Bilinear (True, default) or nearest-neighbour scaling (crisp pixels when zoomed)."""
        self._smooth = smooth
        self.update()

    def set_background(self, colour: QColor | str) -> None:
        self._background = QColor(colour)
        self.update()

    def set_checker(self, show: bool) -> None:
        """Draw a checkerboard under transparent images (default), or the background colour."""
        self._show_checker = show
        self.update()

    def image_rect(self) -> QRectF:
        if self._qimage is None:
            return QRectF()
        return fit_rect(self._qimage.width(), self._qimage.height(), QRectF(self.rect()))

    def _tick_fps(self) -> None:
        now = time.perf_counter()
        if self._last_frame_time is not None:
            interval = now - self._last_frame_time
            if interval > 0:
                rate = 1.0 / interval
                self._fps = rate if self._fps == 0 else (
                    (1 - self._FPS_SMOOTHING) * self._fps + self._FPS_SMOOTHING * rate)
        self._last_frame_time = now

    # -- drawing ----------------------------------------------------------------------------
    def paintEvent(self, event) -> None:  # noqa: N802 (Qt override)
        if self._generation != self._painted_generation:
            self._painted_generation = self._generation
            self._tick_fps()
        painter = QPainter(self)
        if self._background.alpha() < 255:
            painter.setCompositionMode(QPainter.CompositionMode.CompositionMode_Source)
        painter.fillRect(self.rect(), self._background)
        painter.setCompositionMode(QPainter.CompositionMode.CompositionMode_SourceOver)
        if self._qimage is not None:
            target = self.image_rect()
            if self._has_alpha and self._show_checker:
                painter.fillRect(target, self._checker)
            painter.setRenderHint(QPainter.RenderHint.SmoothPixmapTransform, self._smooth)
            painter.drawImage(target, self._qimage)
        self._draw_texts(painter)
        painter.end()

    def _draw_texts(self, painter: QPainter) -> None:
        lines = [self._caption] if self._caption else []
        if self._show_fps:
            lines.append(f"{self._fps:.1f} fps")
        if not lines:
            return
        text = "\n".join(lines)
        bounds = painter.fontMetrics().boundingRect(
            self.rect().adjusted(6, 4, -6, -4), Qt.AlignmentFlag.AlignLeft, text)
        painter.fillRect(bounds.adjusted(-4, -2, 4, 2), QColor(0, 0, 0, 150))
        painter.setPen(QColor("white"))
        painter.drawText(bounds, Qt.AlignmentFlag.AlignLeft, text)


class OutputWindow(QWidget):
    """A frameless-looking top-level window with only the character in it.

    show_on_screen(screen) moves it to that display (a QScreen or an index into
    available_screens()) and shows it full screen; Esc (or double-click) leaves full screen.
    `fullScreenChanged(bool)` tells the app when that happens.
    """

    fullScreenChanged = Signal(bool)

    def __init__(self, parent: QWidget | None = None, title: str = "CoArt output") -> None:
        super().__init__(parent, Qt.WindowType.Window)
        self.setWindowTitle(title)
        self.pane = PreviewPane()
        self.pane.set_background("black")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.pane)
        self.resize(640, 480)
        # How to leave full screen, shown for a few seconds each time it starts.
        self.hint = QLabel("Esc or double-click leaves full screen", self)
        self.hint.setObjectName("fullScreenHint")
        self.hint.setStyleSheet("QLabel#fullScreenHint { background: rgba(0, 0, 0, 170); "
                                "color: white; padding: 8px 14px; border-radius: 6px; }")
        self.hint.hide()
        self._hint_timer = QTimer(self)
        self._hint_timer.setSingleShot(True)
        self._hint_timer.timeout.connect(self.hint.hide)

    @staticmethod
    def available_screens() -> list[QScreen]:
        return QGuiApplication.screens()

    def set_image(self, image: np.ndarray | None) -> None:
        self.pane.set_image(image)

    def set_surround(self, colour: QColor | str | None) -> None:
        """What shows around and through the character: a colour (a chroma key for OBS window
        capture), None for a transparent window (needs a compositing window manager; takes
        effect when the window is next shown), or "checker" for the default look."""
        translucent = colour is None
        self.setAttribute(Qt.WidgetAttribute.WA_TranslucentBackground, translucent)
        self.pane.setAttribute(Qt.WidgetAttribute.WA_TranslucentBackground, translucent)
        if colour == "checker":
            self.pane.set_background("black")
            self.pane.set_checker(True)
            return
        self.pane.set_background(QColor(0, 0, 0, 0) if translucent else QColor(colour))
        self.pane.set_checker(False)

    def show_on_screen(self, screen: QScreen | int | None = None, full_screen: bool = True) -> None:
        """Show on `screen` (None = the primary one), full screen unless told otherwise."""
        target = self.resolve_screen(screen)
        self.setScreen(target)
        self.move(target.geometry().topLeft())
        if full_screen:
            self.showFullScreen()
            self._show_hint()
        else:
            self.showNormal()
            self.hint.hide()
        self.fullScreenChanged.emit(self.isFullScreen())

    def _show_hint(self) -> None:
        self.hint.adjustSize()
        self._place_hint()
        self.hint.raise_()
        self.hint.show()
        self._hint_timer.start(HINT_MS)

    def _place_hint(self) -> None:
        self.hint.move(max(0, (self.width() - self.hint.width()) // 2), 24)

    def resizeEvent(self, event) -> None:  # noqa: N802
        super().resizeEvent(event)
        self._place_hint()        # going full screen resizes the window after it is shown

    def leave_full_screen(self) -> None:
        if self.isFullScreen():
            self.showNormal()
            self.hint.hide()
            self.fullScreenChanged.emit(False)

    def resolve_screen(self, screen: QScreen | int | None) -> QScreen:
        if isinstance(screen, QScreen):
            return screen
        if screen is None:
            return QGuiApplication.primaryScreen()
        screens = self.available_screens()
        if not 0 <= screen < len(screens):
            raise IndexError(f"no screen {screen}: {len(screens)} screen(s) available")
        return screens[screen]

    def keyPressEvent(self, event) -> None:  # noqa: N802
        if event.key() == Qt.Key.Key_Escape:
            self.leave_full_screen()
        else:
            super().keyPressEvent(event)

    def mouseDoubleClickEvent(self, event) -> None:  # noqa: N802
        if self.isFullScreen():
            self.leave_full_screen()
        else:
            self.show_on_screen(self.screen())
