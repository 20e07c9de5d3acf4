"""StatusStrip: a thin bar of per-frame LED tracking status; click or drag on it to jump.

Each frame is one column coloured by its status (``widgets.common.LED_STATUS_COLOURS``:
tracked, seeded, redetected, lost; None = not analysed yet), stretched to the widget's width
(a scrubber sits above it, so frame 0 is at the left edge and the last frame at the right).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from PySide6 import QtCore, QtGui, QtWidgets

from widgets.common import LED_STATUS_COLOURS, PLAYHEAD_COLOUR, qcolor

STATUSES: tuple[str | None, ...] = tuple(LED_STATUS_COLOURS)
_CODE = {status: code for code, status in enumerate(STATUSES)}
_PALETTE = np.array([LED_STATUS_COLOURS[s] for s in STATUSES], np.uint8)


class StatusStrip(QtWidgets.QWidget):
    frameClicked = QtCore.Signal(int)

    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self._codes = np.zeros(0, np.uint8)
        self._current: int | None = None
        self.setMinimumHeight(8)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding,
                           QtWidgets.QSizePolicy.Policy.Fixed)
        self.setCursor(QtCore.Qt.CursorShape.PointingHandCursor)

    def sizeHint(self) -> QtCore.QSize:
        return QtCore.QSize(400, 12)

    # ----------------------------------------------------------------------------- data
    def set_statuses(self, statuses: Sequence[str | None]) -> None:
        """One status per frame; the length sets the frame count."""
        unknown = set(statuses) - set(_CODE)
        if unknown:
            raise ValueError(f"status strip: unknown status {sorted(map(str, unknown))}")
        self._codes = np.array([_CODE[s] for s in statuses], np.uint8)
        self._refresh()

    def set_frame_count(self, n_frames: int) -> None:
        """Start over with ``n_frames`` frames, none analysed yet."""
        self._codes = np.full(int(n_frames), _CODE[None], np.uint8)
        self._refresh()

    def set_status(self, frame: int, status: str | None) -> None:
        """Update one frame (e.g. as the tracker advances)."""
        if status not in _CODE:
            raise ValueError(f"status strip: unknown status {status!r}")
        self._codes[frame] = _CODE[status]
        self._refresh()

    def statuses(self) -> list[str | None]:
        return [STATUSES[c] for c in self._codes]

    def frame_count(self) -> int:
        return len(self._codes)

    def set_current_frame(self, frame: int | None) -> None:
        self._current = frame
        self.update()

    def counts(self) -> dict[str | None, int]:
        per_code = np.bincount(self._codes, minlength=len(STATUSES))
        return {s: int(n) for s, n in zip(STATUSES, per_code) if n}

    def _refresh(self) -> None:
        self.setToolTip(", ".join(f"{s or 'not analysed'}: {n}" for s, n in self.counts().items()))
        self.update()

    # ------------------------------------------------------------------------ drawing
    def frame_at(self, x: float) -> int | None:
        n = len(self._codes)
        if n == 0 or self.width() <= 0:
            return None
        return int(np.clip(np.floor(x / self.width() * n), 0, n - 1))

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:
        painter = QtGui.QPainter(self)
        painter.fillRect(self.rect(), qcolor(LED_STATUS_COLOURS[None]))
        n = len(self._codes)
        if n:
            row = np.ascontiguousarray(_PALETTE[self._codes][None, :, :])
            image = QtGui.QImage(row.data, n, 1, 3 * n, QtGui.QImage.Format.Format_RGB888)
            painter.drawImage(QtCore.QRectF(self.rect()), image)  # nearest: no smoothing hint
        if self._current is not None and n:
            x = (self._current + 0.5) / n * self.width()
            painter.setPen(QtGui.QPen(qcolor(PLAYHEAD_COLOUR), 2))
            painter.drawLine(QtCore.QPointF(x, 0), QtCore.QPointF(x, self.height()))
        painter.end()

    # -------------------------------------------------------------------------- mouse
    def mousePressEvent(self, ev: QtGui.QMouseEvent) -> None:
        if ev.button() == QtCore.Qt.MouseButton.LeftButton:
            self._jump(ev.position().x())

    def mouseMoveEvent(self, ev: QtGui.QMouseEvent) -> None:
        if ev.buttons() & QtCore.Qt.MouseButton.LeftButton:
            self._jump(ev.position().x())

    def _jump(self, x: float) -> None:
        frame = self.frame_at(x)
        if frame is not None and frame != self._current:
            self.set_current_frame(frame)
            self.frameClicked.emit(frame)
