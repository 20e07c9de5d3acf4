"""CombinationPicker: the Regions page's small dialog that picks two or more of a CR's muscles
to combine into a pseudo-muscle (a co-articulation combination, docs/puppet.md §6).

``CombinationPicker(cr_name, muscles, taken)``: ``muscles`` are (id, name, gesture) rows of the
CR's own muscles, ``taken`` the id sets already combined in that CR. OK is enabled only when two
or more muscles are ticked and that set is not one of ``taken``; the hint under the list says
why not. ``chosen()`` gives the ticked ids (sorted). The page opens it with ``open()`` (window
modal, not blocking) and reads ``chosen()`` on ``accepted``.
"""
from __future__ import annotations

from typing import Iterable, Sequence

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (QDialog, QDialogButtonBox, QLabel, QListWidget, QListWidgetItem,
                               QVBoxLayout)


class CombinationPicker(QDialog):
    def __init__(self, cr_name: str, muscles: Sequence[tuple[int, str, str]],
                 taken: Iterable[Iterable[int]] = (), parent=None):
        super().__init__(parent)
        self.setWindowTitle(f"Combination in {cr_name}")
        self._taken = {frozenset(int(m) for m in ids) for ids in taken}
        self.muscle_list = QListWidget()
        self.muscle_list.setObjectName("combinationMuscles")
        for muscle_id, name, gesture in muscles:
            item = QListWidgetItem(f"{name}  ({gesture})")
            item.setData(Qt.ItemDataRole.UserRole, int(muscle_id))
            item.setFlags(Qt.ItemFlag.ItemIsEnabled | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Unchecked)
            self.muscle_list.addItem(item)
        self.hint = QLabel()
        self.hint.setWordWrap(True)
        self.buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok
                                        | QDialogButtonBox.StandardButton.Cancel)
        self.ok_button = self.buttons.button(QDialogButtonBox.StandardButton.Ok)
        self.ok_button.setText("Add combination")
        layout = QVBoxLayout(self)
        layout.addWidget(QLabel(f"Muscles of {cr_name} fired together (two or more):"))
        layout.addWidget(self.muscle_list)
        layout.addWidget(self.hint)
        layout.addWidget(self.buttons)
        self.buttons.accepted.connect(self.accept)
        self.buttons.rejected.connect(self.reject)
        self.muscle_list.itemChanged.connect(lambda _item: self._update())
        self._update()

    def chosen(self) -> tuple[int, ...]:
        items = (self.muscle_list.item(i) for i in range(self.muscle_list.count()))
        return tuple(sorted(int(item.data(Qt.ItemDataRole.UserRole)) for item in items
                            if item.checkState() == Qt.CheckState.Checked))

    def _update(self) -> None:
        chosen = self.chosen()
        if len(chosen) < 2:
            hint = "Tick two or more muscles."
        elif frozenset(chosen) in self._taken:
            hint = "This CR already has that combination."
        else:
            hint = "It becomes a state of its own; the CR's model must be retrained."
        self.hint.setText(hint)
        self.ok_button.setEnabled(len(chosen) >= 2 and frozenset(chosen) not in self._taken)
