"""CalibrationPanel: the Capture page's "Guided calibration session" box — how many takes per
gesture, Start and Stop, and a note saying what to do or what happened.

Emits ``start_requested()`` and ``stop_requested()``; the page runs the session
(app.pages.capture_session.CalibrationRun) and calls ``set_running`` / ``set_note``.
"""
from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QFormLayout, QGroupBox, QHBoxLayout, QLabel, QPushButton, QSpinBox

NO_CAMERA_NOTE = "Open a camera to record the actor's nine gestures."
CAMERA_NOTE = "Record the actor's gestures with on-screen prompts."

TOOLTIPS = {
    "reps_spin": "How many times the guided session asks for each gesture (↑/↓ with the box "
                 "focused)",
    "session_button": "Record the guided calibration session from the camera",
    "session_stop": "Stop the guided session (the complete takes recorded so far are kept)",
}


class CalibrationPanel(QGroupBox):
    start_requested = Signal()
    stop_requested = Signal()

    def __init__(self, parent=None):
        super().__init__("Guided calibration session", parent)
        self.reps_spin = QSpinBox()
        self.reps_spin.setRange(2, 12)
        self.reps_spin.setValue(6)
        self.session_button = QPushButton("Start session")
        self.session_button.clicked.connect(self.start_requested)
        self.session_stop = QPushButton("Stop")
        self.session_stop.setEnabled(False)
        self.session_stop.clicked.connect(self.stop_requested)
        self.session_note = QLabel(NO_CAMERA_NOTE)
        self.session_note.setWordWrap(True)
        buttons = QHBoxLayout()
        buttons.addWidget(self.session_button)
        buttons.addWidget(self.session_stop)
        form = QFormLayout(self)
        form.addRow("Takes per gesture", self.reps_spin)
        form.addRow(buttons)
        form.addRow(self.session_note)
        for name, tip in TOOLTIPS.items():
            getattr(self, name).setToolTip(tip)

    def takes_per_gesture(self) -> int:
        return self.reps_spin.value()

    def set_live(self, live: bool, can_record: bool) -> None:
        """A camera is (not) the source: the session can (not) start."""
        self.session_button.setEnabled(live and can_record)
        self.set_note(CAMERA_NOTE if live else NO_CAMERA_NOTE)

    def set_running(self, running: bool, can_start: bool = False) -> None:
        self.session_button.setEnabled(not running and can_start)
        self.session_stop.setEnabled(running)

    def set_note(self, text: str) -> None:
        self.session_note.setText(text)
