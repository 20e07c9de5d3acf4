"""The swap sets of a character (issue 16 §1, Character Animator's swap sets): which sample set
the state grid edits (the base samples or a set), and the sets themselves — new, rename, delete,
the CRs each covers.

The panel only shows and asks: it emits what the user wants and the page turns each request into
one undo command, then calls `show_sets` again with the character's new sets.

Signals: `editingChanged(name or None)` when the user picks the set to edit (None = the base
samples); `createRequested(name, [CR, ...])`, `renameRequested(old, new)`,
`deleteRequested(name)`, `regionsRequested(name, [CR, ...])` (a CR checked or unchecked while a
set is shown), `copyBaseRequested()` (start the selected state of the set from its base sample). While the base samples are shown, the CR checks choose the CRs of the next new set.
"""
from __future__ import annotations

from collections.abc import Sequence

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QComboBox, QGroupBox, QHBoxLayout, QLabel, QLineEdit,
                               QListWidget, QListWidgetItem, QPushButton, QVBoxLayout, QWidget)

BASE_TEXT = "Base samples"


class SwapSetPanel(QGroupBox):
    editingChanged = Signal(object)          # swap set name, or None for the base samples
    createRequested = Signal(str, list)
    renameRequested = Signal(str, str)
    deleteRequested = Signal(str)
    regionsRequested = Signal(str, list)
    copyBaseRequested = Signal()             # copy the base sample into the selected state

    def __init__(self, parent: QWidget | None = None):
        super().__init__("Swap sets", parent)
        self._sets: list[tuple[str, tuple[str, ...], int, int]] = []
        self._regions: list[str] = []
        self._showing = False
        self.set_combo = QComboBox()
        self.set_combo.setObjectName("swapSetCombo")
        self.set_combo.setToolTip("The samples the grid and the canvas edit: the base samples, "
                                  "or a swap set (an alternative set for some CRs, shown while "
                                  "a swap trigger is on)")
        self.set_combo.activated.connect(self._on_chosen)
        self.name_edit = QLineEdit()
        self.name_edit.setPlaceholderText("set name, e.g. surprised")
        self.new_button = QPushButton("New")
        self.new_button.setToolTip("A new swap set named as typed, covering the checked CRs")
        self.new_button.clicked.connect(self._on_new)
        self.rename_button = QPushButton("Rename")
        self.rename_button.setToolTip("Rename the shown swap set to the name typed")
        self.rename_button.clicked.connect(self._on_rename)
        self.delete_button = QPushButton("Delete")
        self.delete_button.setToolTip("Delete the shown swap set and its samples (undoable)")
        self.delete_button.clicked.connect(self._on_delete)
        self.copy_base_button = QPushButton("Start from the base sample")
        self.copy_base_button.setToolTip("Copy the base sample of the selected state into the "
                                         "swap set, to paint over")
        self.copy_base_button.clicked.connect(self.copyBaseRequested)
        self.region_list = QListWidget()
        self.region_list.setObjectName("swapSetRegions")
        # the CRs side by side, wrapped: a short list that does not widen the grid's column
        self.region_list.setFlow(QListWidget.Flow.LeftToRight)
        self.region_list.setWrapping(True)
        self.region_list.setResizeMode(QListWidget.ResizeMode.Adjust)
        self.region_list.setMaximumHeight(52)
        self.region_list.itemChanged.connect(self._on_region_toggled)
        self.status_label = QLabel()
        self.status_label.setObjectName("swapSetStatus")
        self.status_label.setWordWrap(True)
        self.set_combo.setSizeAdjustPolicy(QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.set_combo.setMinimumContentsLength(12)
        self.name_edit.setMinimumWidth(60)
        top = QHBoxLayout()
        top.addWidget(QLabel("Grid shows"))
        top.addWidget(self.set_combo, 1)
        buttons = QHBoxLayout()
        buttons.addWidget(self.name_edit, 1)
        for w in (self.new_button, self.rename_button, self.delete_button):
            buttons.addWidget(w)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(6, 4, 6, 4)
        layout.addLayout(top)
        layout.addLayout(buttons)
        layout.addWidget(QLabel("CRs (of the shown set, or of a new one)"))
        layout.addWidget(self.region_list)
        layout.addWidget(self.copy_base_button)
        layout.addWidget(self.status_label)
        self.show_sets([], [], None)

    # -- showing ------------------------------------------------------------------------------
    def show_sets(self, regions: Sequence[str], sets: Sequence[tuple[str, tuple[str, ...], int, int]],
                  editing: str | None) -> None:
        """The character's CRs and swap sets (name, CRs covered, filled, total states), with
        `editing` (None = base) current. Emits nothing."""
        self._showing = True
        try:
            checked_for_new = {self.region_list.item(i).text()
                               for i in range(self.region_list.count())
                               if self.region_list.item(i).checkState() == Qt.CheckState.Checked}
            self._sets, self._regions = list(sets), list(regions)
            self.set_combo.clear()
            self.set_combo.addItem(BASE_TEXT, None)
            for name, covered, filled, total in self._sets:
                self.set_combo.addItem(f"{name} — {', '.join(covered)} ({filled}/{total})", name)
            index = self.set_combo.findData(editing) if editing is not None else 0
            self.set_combo.setCurrentIndex(max(index, 0))
            shown = self.editing()
            covered = set(next((c for n, c, _, _ in self._sets if n == shown), ()))
            self.region_list.clear()
            for name in self._regions:
                item = QListWidgetItem(name)
                item.setFlags(item.flags() | Qt.ItemFlag.ItemIsUserCheckable)
                on = name in covered if shown is not None else name in checked_for_new
                item.setCheckState(Qt.CheckState.Checked if on else Qt.CheckState.Unchecked)
                self.region_list.addItem(item)
            self.rename_button.setEnabled(shown is not None)
            self.delete_button.setEnabled(shown is not None)
            self.copy_base_button.setVisible(shown is not None)
            self.new_button.setEnabled(bool(self._regions))
            self.status_label.setText(
                "Editing the base samples" if shown is None else
                f"Editing swap set “{shown}”: an empty state shows the base sample")
        finally:
            self._showing = False

    def editing(self) -> str | None:
        return self.set_combo.currentData()

    def checked_regions(self) -> list[str]:
        return [self.region_list.item(i).text() for i in range(self.region_list.count())
                if self.region_list.item(i).checkState() == Qt.CheckState.Checked]

    def set_checked_regions(self, regions: Sequence[str]) -> None:
        """Check exactly `regions` (while the base samples are shown: the next set's CRs)."""
        for i in range(self.region_list.count()):
            item = self.region_list.item(i)
            item.setCheckState(Qt.CheckState.Checked if item.text() in regions
                               else Qt.CheckState.Unchecked)

    # -- requests -----------------------------------------------------------------------------
    def choose(self, name: str | None) -> None:
        """Pick the set to edit as the user would (emits editingChanged)."""
        index = 0 if name is None else self.set_combo.findData(name)
        if index >= 0:
            self.set_combo.setCurrentIndex(index)
            self._on_chosen(index)

    def _on_chosen(self, _index: int) -> None:
        self.editingChanged.emit(self.editing())

    def _on_new(self) -> None:
        self.createRequested.emit(self.name_edit.text().strip(),
                                  self.checked_regions() if self.editing() is None else
                                  list(next((c for n, c, _, _ in self._sets
                                             if n == self.editing()), ())))

    def _on_rename(self) -> None:
        if self.editing() is not None:
            self.renameRequested.emit(self.editing(), self.name_edit.text().strip())

    def _on_delete(self) -> None:
        if self.editing() is not None:
            self.deleteRequested.emit(self.editing())

    def _on_region_toggled(self, _item) -> None:
        if not self._showing and self.editing() is not None:
            self.regionsRequested.emit(self.editing(), self.checked_regions())
