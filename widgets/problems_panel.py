"""ProblemsPanel: the Labels page's "Problems" box — one line per problem found in the labels
(or a line saying there are none); clicking line ``row`` emits ``problem_clicked(row)``."""
from __future__ import annotations

from typing import Sequence

from PySide6.QtCore import Signal
from PySide6.QtWidgets import QGroupBox, QListWidget, QVBoxLayout


class ProblemsPanel(QGroupBox):
    problem_clicked = Signal(int)

    def __init__(self, parent=None):
        super().__init__("Problems", parent)
        self.problem_list = QListWidget()
        self.problem_list.setObjectName("problemList")
        self.problem_list.setWordWrap(True)
        self.problem_list.setToolTip("Click a problem to jump to its frame and segment")
        QVBoxLayout(self).addWidget(self.problem_list)
        self._count = 0
        self.problem_list.itemClicked.connect(self._on_clicked)

    def show_problems(self, lines: Sequence[str], empty_text: str = "No problems") -> None:
        self.problem_list.clear()
        self._count = len(lines)
        self.problem_list.addItems(list(lines) if lines else [empty_text])

    def _on_clicked(self, item) -> None:
        row = self.problem_list.row(item)
        if row < self._count:
            self.problem_clicked.emit(row)
