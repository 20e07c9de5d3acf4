"""New ▸ Blank: the size of a new character's drawing, independent of the analysis frame.

Height (default 1024 px) and width, the width following the template frame's aspect while
"Keep the template's aspect" is ticked; the size is checked with model.character
.check_drawing_size and OK is disabled (the reason shown) while it is not valid.
"""
from __future__ import annotations

from PySide6.QtWidgets import (QCheckBox, QDialog, QDialogButtonBox, QFormLayout, QLabel,
                               QSpinBox, QWidget)

from model.character import MAX_DRAWING_SIDE, check_drawing_size
from model.errors import CharacterError


class CanvasSizeDialog(QDialog):
    def __init__(self, default: tuple[int, int], aspect: float, parent: QWidget | None = None):
        """`default` (width, height); `aspect` = width / height of the template frame."""
        super().__init__(parent)
        self.setWindowTitle("New blank character")
        self.aspect = aspect
        self.width_spin, self.height_spin = QSpinBox(), QSpinBox()
        for spin, tip in ((self.width_spin, "Width of the drawing in pixels"),
                          (self.height_spin, "Height of the drawing in pixels: 1024 or more "
                                             "gives room for clean line art")):
            spin.setRange(1, 2 * MAX_DRAWING_SIDE)
            spin.setSuffix(" px")
            spin.setToolTip(tip)
        self.keep_aspect = QCheckBox("Keep the template's aspect")
        self.keep_aspect.setChecked(True)
        self.keep_aspect.setToolTip("The width follows the height with the analysis frame's "
                                    "aspect, so each CR maps onto the drawing unstretched")
        self.problem = QLabel()
        self.problem.setObjectName("hint")
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                        | QDialogButtonBox.StandardButton.Cancel)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        form = QFormLayout(self)
        form.addRow("Height", self.height_spin)
        form.addRow("Width", self.width_spin)
        form.addRow(self.keep_aspect)
        form.addRow(self.problem)
        form.addRow(self.buttons)
        self.width_spin.setValue(default[0])
        self.height_spin.setValue(default[1])
        self.height_spin.valueChanged.connect(self._on_height)
        self.width_spin.valueChanged.connect(self._validate)
        self.keep_aspect.toggled.connect(self._on_keep_aspect)
        self._on_keep_aspect(True)

    def _on_height(self, height: int) -> None:
        if self.keep_aspect.isChecked():
            self.width_spin.setValue(max(1, round(height * self.aspect)))
        self._validate()

    def _on_keep_aspect(self, keep: bool) -> None:
        self.width_spin.setEnabled(not keep)
        self._on_height(self.height_spin.value())

    def _validate(self, *_args) -> None:
        try:
            check_drawing_size(*self.drawing_size())
            self.problem.setText("")
            ok = True
        except CharacterError as err:
            self.problem.setText(str(err))
            ok = False
        self.buttons.button(QDialogButtonBox.StandardButton.Ok).setEnabled(ok)

    def drawing_size(self) -> tuple[int, int]:
        return self.width_spin.value(), self.height_spin.value()
