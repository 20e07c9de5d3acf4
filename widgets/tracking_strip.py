"""TrackingStrip: the StatusStrip of a whole video's registration, which also marks the frames
registered with a low confidence.

Each frame's column is coloured by its status (``widgets.common.LED_STATUS_COLOURS``, lost in
red); a registered frame whose confidence is below ``low_confidence`` has the lower half of its
column in ``LOW_CONFIDENCE_COLOUR`` (violet), so weak registrations (markerless: few inliers or
a large residual) stand out before they cost a model its accuracy.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from PySide6 import QtCore, QtGui

from widgets.common import RGB, qcolor
from widgets.status_strip import StatusStrip

LOW_CONFIDENCE_COLOUR: RGB = (171, 71, 188)
DEFAULT_LOW_CONFIDENCE = 0.5


class TrackingStrip(StatusStrip):
    def __init__(self, parent=None):
        super().__init__(parent)
        self._low = np.zeros(0, bool)
        self.low_confidence = DEFAULT_LOW_CONFIDENCE

    def set_track(self, statuses: Sequence[str | None], confidence: Sequence[float] | None = None,
                  low_confidence: float = DEFAULT_LOW_CONFIDENCE) -> None:
        """Statuses per frame and, optionally, the confidence of each (in [0, 1])."""
        self.low_confidence = float(low_confidence)
        self._low = np.zeros(len(statuses), bool)
        if confidence is not None:
            conf = np.asarray(confidence, np.float64)
            if len(conf) != len(statuses):
                raise ValueError(f"tracking strip: {len(conf)} confidences for "
                                 f"{len(statuses)} frames")
            registered = np.array([s not in (None, "lost") for s in statuses], bool)
            self._low = registered & (conf < self.low_confidence)
        self.set_statuses(statuses)

    def set_frame_count(self, n_frames: int) -> None:
        self._low = np.zeros(int(n_frames), bool)
        super().set_frame_count(n_frames)

    def low_confidence_frames(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self._low)]

    def _refresh(self) -> None:
        super()._refresh()
        low = int(self._low.sum()) if len(self._low) == self.frame_count() else 0
        if low:
            self.setToolTip(f"{self.toolTip()}, low confidence (< {self.low_confidence:.2f}): {low}")

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:
        super().paintEvent(event)
        n = self.frame_count()
        if not n or len(self._low) != n or not self._low.any():
            return
        painter = QtGui.QPainter(self)
        colour = qcolor(LOW_CONFIDENCE_COLOUR)
        half = self.height() / 2
        width = self.width() / n
        for frame in np.flatnonzero(self._low):
            painter.fillRect(QtCore.QRectF(frame * width, half, max(width, 1.0), self.height() - half),
                             colour)
        painter.end()
