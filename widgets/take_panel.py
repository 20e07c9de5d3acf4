"""TakePanel: the Labels page's "Selected take" box — which segment is selected, whether its
take holds for every CR of its gesture, the CRs it holds for (an asymmetric take), and Delete.

``show_take(text, regions, every)`` shows a take (``text`` None: nothing selected; ``regions``
as (CR name, checked) pairs); it emits ``every_region_toggled(bool)``,
``regions_checked(names)`` (the ticked CRs, in list order) and ``delete_requested()`` only for
the technician's clicks, never while showing.
"""
from __future__ import annotations

from typing import Sequence

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QCheckBox, QGroupBox, QLabel, QListWidget, QListWidgetItem,
                               QPushButton, QSizePolicy, QVBoxLayout)

NOTHING_SELECTED = "no segment selected"


class TakePanel(QGroupBox):
    every_region_toggled = Signal(bool)
    regions_checked = Signal(tuple)
    delete_requested = Signal()

    def __init__(self, parent=None):
        super().__init__("Selected take", parent)
        self.segment_label = QLabel(NOTHING_SELECTED)
        # One line, not word-wrapped: a wrapping label makes the page height-for-width, and its
        # scroll area would then scroll at 1280x800; the full text is in the tooltip.
        self.segment_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.all_regions_check = QCheckBox("Holds for every CR of the gesture")
        self.all_regions_check.setToolTip("Ticked: the take trains every CR of its gesture; "
                                          "untick to choose the CRs below (an asymmetric take)")
        self.region_list = QListWidget()
        self.region_list.setObjectName("overrideList")
        self.region_list.setToolTip("For an asymmetric gesture: the CRs this take holds for")
        self.delete_button = QPushButton("Delete segment")
        self.delete_button.setToolTip("Delete the selected segment (Delete)")
        column = QVBoxLayout(self)
        column.addWidget(self.segment_label)
        column.addWidget(self.all_regions_check)
        column.addWidget(self.region_list, 1)
        column.addWidget(self.delete_button)
        self.all_regions_check.toggled.connect(self.every_region_toggled)
        self.region_list.itemChanged.connect(self._on_item_changed)
        self.delete_button.clicked.connect(self.delete_requested)
        self.show_take(None)

    def show_take(self, text: str | None, regions: Sequence[tuple[str, bool]] = (),
                  every: bool = True) -> None:
        selected = text is not None
        self.delete_button.setEnabled(selected)
        self.all_regions_check.setEnabled(selected)
        self.region_list.setEnabled(selected and not every)
        self.segment_label.setText(text if selected else NOTHING_SELECTED)
        self.segment_label.setToolTip(text or "")
        self.region_list.blockSignals(True)
        self.region_list.clear()
        for name, checked in regions:
            item = QListWidgetItem(name)
            item.setFlags(Qt.ItemFlag.ItemIsEnabled | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Checked if checked else Qt.CheckState.Unchecked)
            self.region_list.addItem(item)
        self.region_list.blockSignals(False)
        self.all_regions_check.blockSignals(True)
        self.all_regions_check.setChecked(selected and every)
        self.all_regions_check.blockSignals(False)

    def checked_regions(self) -> tuple[str, ...]:
        return tuple(self.region_list.item(i).text() for i in range(self.region_list.count())
                     if self.region_list.item(i).checkState() == Qt.CheckState.Checked)

    def _on_item_changed(self, _item: QListWidgetItem) -> None:
        self.regions_checked.emit(self.checked_regions())
