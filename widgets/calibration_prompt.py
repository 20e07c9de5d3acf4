"""CalibrationPrompt: what the guided calibration session asks of the actor, large enough to
read from the chair — the headline ("Smile — 3 of 6"), the take's steps with the current one
underlined (relax … smile … hold … relax) and the seconds left in this step.

``show_prompt(prompt, seconds_left)`` takes a ``model.calibration.Prompt``; hidden until then.
"""
from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget


class CalibrationPrompt(QWidget):
    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.prompt_label = QLabel()
        self.prompt_label.setObjectName("capturePrompt")
        self.prompt_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.prompt_label.setWordWrap(True)
        self.prompt_label.setStyleSheet("font-size: 26pt; font-weight: bold; padding: 6px;")
        self.countdown_label = QLabel()
        self.countdown_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.countdown_label.setStyleSheet("font-size: 20pt;")
        column = QVBoxLayout(self)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.prompt_label)
        column.addWidget(self.countdown_label)
        self.hide()

    def show_prompt(self, prompt, seconds_left: float) -> None:
        steps = " … ".join(f"<u>{word}</u>" if current else word
                           for word, current in prompt.step_words())
        self.prompt_label.setText(f"{prompt.headline()}<br><span style='font-size:16pt; "
                                  f"font-weight:normal'>{steps}</span>")
        self.countdown_label.setText(f"{seconds_left:.1f} s")
        self.show()
