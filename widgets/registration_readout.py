"""RegistrationReadout: how the current frame is registered, as one line on the Capture page.

A chip in the status colour (``widgets.common.LED_STATUS_COLOURS``), the status in words, and,
when the method gives one, a confidence bar (filled in proportion, green when confident, violet
below ``low_confidence``, grey when empty) with the figure written beside it. Without a
confidence (LEDs: the tracker reports status only) the bar is not drawn. The tooltip names the
method and what the figure means.
"""
from __future__ import annotations

from PySide6 import QtCore, QtGui, QtWidgets

from widgets.common import LED_STATUS_COLOURS, qcolor
from widgets.tracking_strip import DEFAULT_LOW_CONFIDENCE, LOW_CONFIDENCE_COLOUR

CHIP = 14              # px: the status chip's side
BAR_WIDTH = 70         # px: the confidence bar at full confidence
BAR_EMPTY = (70, 70, 70)
BAR_FULL = LED_STATUS_COLOURS["tracked"]


class RegistrationReadout(QtWidgets.QWidget):
    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self._status: str | None = None
        self._confidence: float | None = None
        self._method = ""
        self.low_confidence = DEFAULT_LOW_CONFIDENCE
        self.setMinimumHeight(CHIP + 8)
        self.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding,
                           QtWidgets.QSizePolicy.Policy.Fixed)

    def sizeHint(self) -> QtCore.QSize:
        return QtCore.QSize(280, CHIP + 8)

    def show_registration(self, status: str | None, confidence: float | None = None,
                          method: str = "") -> None:
        """`status` from model.registration.STATUSES (None: nothing shown yet); `confidence`
        in [0, 1] or None when the method reports none."""
        if status not in LED_STATUS_COLOURS:
            raise ValueError(f"registration readout: unknown status {status!r}")
        self._status = status
        self._confidence = None if confidence is None else min(max(float(confidence), 0.0), 1.0)
        self._method = method
        self.setToolTip(self.description())
        self.update()

    def status(self) -> str | None:
        return self._status

    def confidence(self) -> float | None:
        return self._confidence

    def text(self) -> str:
        """The short line drawn (the method is named by the box above it)."""
        if self._status is None:
            return "no frame registered yet"
        if self._confidence is None:
            return f"{self._status} · status only" if self._method else self._status
        return f"{self._status} · {self._confidence:.2f}"

    def description(self) -> str:
        """The long form, for the tooltip."""
        if self._status is None:
            return "The current frame's registration (none yet)"
        method = f"{self._method} registration" if self._method else "registration"
        if self._confidence is None:
            return f"This frame: {self._status} ({method}; it reports no confidence figure)"
        return (f"This frame: {self._status}, confidence {self._confidence:.2f} ({method}: the "
                "share of the rigid points that fit, lower with their residual)")

    def chip_rect(self) -> QtCore.QRect:
        return QtCore.QRect(2, (self.height() - CHIP) // 2, CHIP, CHIP)

    def bar_rect(self) -> QtCore.QRect:
        """Where the confidence bar is drawn (empty when there is no confidence)."""
        if self._confidence is None:
            return QtCore.QRect()
        return QtCore.QRect(CHIP + 8, (self.height() - CHIP) // 2 + 2, BAR_WIDTH, CHIP - 4)

    def paintEvent(self, event: QtGui.QPaintEvent) -> None:
        painter = QtGui.QPainter(self)
        painter.fillRect(self.chip_rect(), qcolor(LED_STATUS_COLOURS[self._status]))
        x = CHIP + 8
        bar = self.bar_rect()
        if not bar.isEmpty():
            painter.fillRect(bar, qcolor(BAR_EMPTY))
            filled = round(bar.width() * self._confidence)
            colour = BAR_FULL if self._confidence >= self.low_confidence else LOW_CONFIDENCE_COLOUR
            if filled:
                painter.fillRect(QtCore.QRect(bar.left(), bar.top(), filled, bar.height()),
                                 qcolor(colour))
            x = bar.right() + 8
        painter.setPen(self.palette().color(QtGui.QPalette.ColorRole.WindowText))
        painter.drawText(QtCore.QRect(x, 0, max(self.width() - x, 0), self.height()),
                         int(QtCore.Qt.AlignmentFlag.AlignVCenter | QtCore.Qt.AlignmentFlag.AlignLeft),
                         self.text())
        painter.end()
