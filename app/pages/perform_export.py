"""The Perform page's export dialog: a take's video at a chosen size (WxH), frame rate and
background ('#RRGGBB' or transparent), the options `coart render --size/--fps/--background`
takes, checked by the same model code (model.take_export.ExportOptions.parsed)."""
from __future__ import annotations

from PySide6.QtWidgets import (QComboBox, QDialog, QDialogButtonBox, QDoubleSpinBox, QFormLayout,
                               QLabel, QLineEdit, QWidget)

from model.errors import CoartError
from model.take_export import ExportOptions

BACKGROUNDS = (("White", "#ffffff"), ("Green key", "#00ff00"), ("Blue key", "#0000ff"),
               ("Magenta key", "#ff00ff"), ("Transparent (mov, webm, PNG)", "transparent"))
ALPHA_KINDS = ("mov", "webm", "png")


class ExportOptionsDialog(QDialog):
    def __init__(self, parent: QWidget | None, kind: str, options: ExportOptions,
                 character_size: tuple[int, int]):
        super().__init__(parent)
        self.setWindowTitle(f"Export take as {kind}")
        self.kind = kind
        self.size_edit = QLineEdit(options.size)
        self.size_edit.setPlaceholderText(f"{character_size[0]}x{character_size[1]} (the character's)")
        self.size_edit.setToolTip("Frame size WIDTHxHEIGHT (aspect kept, the margin is the "
                                  "background), as coart render --size; empty: the character's")
        self.fps_spin = QDoubleSpinBox()
        self.fps_spin.setRange(1.0, 240.0)
        self.fps_spin.setDecimals(3)
        self.fps_spin.setValue(options.fps or 30.0)
        self.fps_spin.setToolTip("Frames per second, as coart render --fps (the take keeps its "
                                 "duration and its sound stays in sync)")
        self.background_combo = QComboBox()
        self.background_combo.setEditable(True)
        for text, value in BACKGROUNDS:
            if value != "transparent" or kind in ALPHA_KINDS:
                self.background_combo.addItem(text, value)
        index = self.background_combo.findData(options.background)
        if index >= 0:
            self.background_combo.setCurrentIndex(index)
        else:
            self.background_combo.setEditText(options.background)
        self.background_combo.setToolTip("What fills the character's transparent surround: "
                                         "'#RRGGBB' or transparent, as coart render --background")
        self.problem = QLabel("")
        self.problem.setObjectName("exportProblem")
        self.problem.setWordWrap(True)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                   | QDialogButtonBox.StandardButton.Cancel, parent=self)
        buttons.accepted.connect(self._accept_if_valid)
        buttons.rejected.connect(self.reject)
        form = QFormLayout(self)
        form.addRow("Size", self.size_edit)
        form.addRow("Frame rate", self.fps_spin)
        form.addRow("Background", self.background_combo)
        form.addRow(self.problem)
        form.addRow(buttons)

    def options(self) -> ExportOptions:
        text = self.background_combo.currentText()
        index = self.background_combo.findText(text)
        background = self.background_combo.itemData(index) if index >= 0 else text.strip()
        return ExportOptions(self.size_edit.text().strip(), round(self.fps_spin.value(), 3),
                             background)

    def _accept_if_valid(self) -> None:
        try:
            self.options().parsed()
        except CoartError as err:
            self.problem.setText(str(err))
            return
        self.accept()
