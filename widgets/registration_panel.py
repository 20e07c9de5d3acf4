"""RegistrationPanel: the Capture page's "Registration" box — the registration method (LEDs on
the glasses, or markerless), the current frame's status and confidence
(widgets.registration_readout), and tracking the whole video (button, Cancel, progress and a
summary of the statuses).

Emits ``method_chosen(method)`` when the technician picks another method (the page pushes the
undoable change, or refuses it and calls ``show_method`` with the method in use),
``track_requested()`` and ``cancel_requested()``.
"""
from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (QComboBox, QGroupBox, QHBoxLayout, QLabel, QProgressBar,
                               QPushButton, QVBoxLayout)

from widgets.registration_readout import RegistrationReadout

# (method, what the technician reads); the methods of model.registration.METHODS
METHOD_CHOICES = (("leds", "LEDs on the glasses"), ("markerless", "Markerless (no glasses)"))
METHOD_NOTES = {
    "leds": "Four IR LEDs on the glasses give each frame's pose; seed them below where they "
            "are not found.",
    "markerless": "The face's rigid parts (hair line, outline) give each frame's pose: nothing "
                  "to seed.",
}

TOOLTIPS = {
    "method_combo": "How each frame is registered to the neutral frame. Changing it drops the "
                    "trained models (the poses change); Ctrl+Z brings them back",
    "track_button": "Register the whole video in the background (the strip under the video "
                    "shows each frame)",
    "track_cancel": "Stop tracking (what is tracked so far is not kept)",
}


class RegistrationPanel(QGroupBox):
    method_chosen = Signal(str)
    track_requested = Signal()
    cancel_requested = Signal()

    def __init__(self, parent=None):
        super().__init__("Registration", parent)
        self._updating = False
        self.method_combo = QComboBox()
        for method, title in METHOD_CHOICES:
            self.method_combo.addItem(title, method)
        self.method_combo.currentIndexChanged.connect(self._on_index_changed)
        self.method_note = QLabel()
        self.method_note.setWordWrap(True)
        self.readout = RegistrationReadout()
        self.track_button = QPushButton("Track all frames")
        self.track_button.clicked.connect(self.track_requested)
        self.track_cancel = QPushButton("Cancel")
        self.track_cancel.setEnabled(False)
        self.track_cancel.clicked.connect(self.cancel_requested)
        self.track_progress = QProgressBar()
        self.track_progress.setRange(0, 1000)
        self.track_progress.setTextVisible(False)
        self.track_summary = QLabel("not tracked yet")
        self.track_summary.setWordWrap(True)
        column = QVBoxLayout(self)
        column.addWidget(self.method_combo)
        column.addWidget(self.method_note)
        column.addWidget(self.readout)
        row = QHBoxLayout()
        row.addWidget(self.track_button)
        row.addWidget(self.track_cancel)
        column.addLayout(row)
        column.addWidget(self.track_progress)
        column.addWidget(self.track_summary)
        for name, tip in TOOLTIPS.items():
            getattr(self, name).setToolTip(tip)
        self.show_method("leds")

    def method(self) -> str:
        return self.method_combo.currentData()

    def show_method(self, method: str) -> None:
        """Show `method` as the one in use (no method_chosen)."""
        index = self.method_combo.findData(method)
        if index < 0:
            raise ValueError(f"registration panel: unknown method {method!r}")
        self._updating = True
        try:
            self.method_combo.setCurrentIndex(index)
        finally:
            self._updating = False
        self.method_note.setText(METHOD_NOTES[method])

    def choose_method(self, method: str) -> None:
        """As if the technician picked `method` in the box."""
        self.method_combo.setCurrentIndex(self.method_combo.findData(method))

    def set_tracking(self, running: bool, can_track: bool) -> None:
        self.track_button.setEnabled(not running and can_track)
        self.track_cancel.setEnabled(running)

    def set_progress(self, fraction: float) -> None:
        self.track_progress.setValue(round(fraction * self.track_progress.maximum()))

    def set_summary(self, text: str) -> None:
        self.track_summary.setText(text)

    def _on_index_changed(self, _index: int) -> None:
        if not self._updating:
            self.method_chosen.emit(self.method())
