"""Regions page: see where a gesture moves the face, draw and edit the co-articulation regions.

Pick a gesture (and one of its takes): the page shows the pose-normalised neutral frame with the
difference image (apex − neutral, raw or of the Laplacians the classifier sees) colour-mapped
over it. The CR polygons are drawn and edited on top (widgets.polygon_editor): click vertices,
Enter or a double-click closes, Esc cancels; drag a vertex or the whole polygon; Shift+drag on
an edge or a double-click inserts a vertex, right-click deletes one. The list on the right names
every CR with its muscles; check muscles to assign them (a muscle belongs to one CR: checking it
moves it here), rename, delete, merge overlapping ROIs into CRs, save and load templates
(regions.json, DESIGN §4; also File ▸ Import/Export CR template in the window). Under the
muscles, the selected CR's combinations (pseudo-muscles, docs/puppet.md §6): "Add…" picks two or
more of its muscles (widgets.combination_picker), "Remove" drops the selected one; either changes
what the CR's model classifies, so that model is dropped (Project.replace_template).

Every edit is one TemplateEditCommand (app/pages/regions_commands.py); the page redraws from
the project in refresh(), after every step of the undo stack.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt, Slot
from PySide6.QtWidgets import (QCheckBox, QComboBox, QFileDialog, QFormLayout, QGroupBox,
                               QHBoxLayout, QLabel, QLineEdit, QListWidget, QListWidgetItem,
                               QPushButton, QSlider, QSpinBox, QVBoxLayout, QWidget)

from app.pages.base import Page
from app.pages.regions_commands import TemplateEditCommand
from model.editing import copy_region, copy_template
from model.catalogue import (DEFAULT_REGION_TITLES, GESTURES, MUSCLES, N_MUSCLES,
                             combination_gesture, components, muscle_name, pseudo_id)
from model.errors import CoartError, RegionError
from model.pose_frames import GestureView, PoseFrames, gesture_takes
from model.regions import Region, Template, merge_rois
from widgets.combination_picker import CombinationPicker
from widgets.polygon_editor import MIN_VERTICES, PolygonEditor

TEMPLATE_FILTER = "CR templates (*.json)"
DEFAULT_OPACITY_PERCENT = 70
DIFFERENCE_COLORMAP = "CET-D1"   # diverging: blue where the apex is darker, red where brighter
# The colour map saturates at this percentile of |difference|: a few extreme pixels (LED glints,
# noise) would otherwise wash the gesture's own change out to near-transparent.
OVERLAY_PEAK_PERCENTILE = 99.5
# "Smooth": a 3x3 median then a Gaussian of this sigma (px) on the shown difference, so the
# video codec's 8x8 blocks do not dominate it (display only; training never sees it).
SMOOTH_SIGMA = 1.5
CR_FILL_ALPHA = 50   # "Fill CRs" ticked; unticked, only the outlines cover the image


def smoothed_difference(difference: np.ndarray) -> np.ndarray:
    import cv2
    image = cv2.medianBlur(np.ascontiguousarray(difference, np.float32), 3)
    return cv2.GaussianBlur(image, (0, 0), SMOOTH_SIGMA)


def colour_scale_pixmap(colormap: str, width: int = 120, height: int = 12):
    """The overlay's colour map as a horizontal bar (low on the left)."""
    import pyqtgraph as pg
    from PySide6.QtGui import QImage, QPixmap
    table = np.ascontiguousarray(pg.colormap.get(colormap).getLookupTable(nPts=width, alpha=False),
                                 np.uint8)
    strip = np.ascontiguousarray(np.repeat(table[None], height, axis=0))
    image = QImage(strip.data, width, height, 3 * width, QImage.Format.Format_RGB888).copy()
    return QPixmap.fromImage(image)


# ---- template edits (no Qt) ---------------------------------------------------------------------

def free_region_name(template: Template) -> str:
    taken = set(template.names())
    return next(f"CR{i}" for i in range(len(taken) + 1) if f"CR{i}" not in taken)


def muscles_without_region(template: Template) -> list[int]:
    owned = {m for r in template.regions for m in r.muscles}
    return [m for m in range(N_MUSCLES) if m not in owned]


def with_muscle(template: Template, region_name: str, muscle: int, checked: bool) -> Template:
    """A copy where `muscle` is in `region_name` (and in no other CR) or out of it."""
    edited = copy_template(template)
    for region in edited.regions:
        if region.name == region_name:
            others = [m for m in region.muscles if m != muscle]
            region.muscles = tuple(sorted(others + [muscle])) if checked else tuple(others)
        elif checked and muscle in region.muscles:
            region.muscles = tuple(m for m in region.muscles if m != muscle)
        # A combination (pseudo-muscle) goes with any of its muscles.
        region.combinations = tuple(c for c in region.combinations
                                    if set(components(c)) <= set(region.muscles))
    return edited


def with_combination(template: Template, region_name: str, muscles, present: bool) -> Template:
    """A copy where the combination of `muscles` (ids, two or more of the CR's own) is listed in
    `region_name` (appended, once) or not."""
    combination = pseudo_id(muscles)
    edited = copy_template(template)
    region = edited.region(region_name)
    others = tuple(c for c in region.combinations if c != combination)
    region.combinations = others + (combination,) if present else others
    return edited


def combination_caption(combination: int) -> str:
    return f"{muscle_name(combination)}  ({combination_gesture(combination)})"


def describe_polygon_edit(old: np.ndarray, new: np.ndarray) -> str:
    if len(new) > len(old):
        return "insert a vertex in"
    if len(new) < len(old):
        return "delete a vertex of"
    moved = new - old
    return "move" if np.allclose(moved, moved[0]) else "move a vertex of"


def region_caption(region: Region) -> str:
    title = DEFAULT_REGION_TITLES.get(region.name)
    head = f"{region.name} ({title})" if title else region.name
    muscles = ", ".join(MUSCLES[m].name for m in region.muscles if 0 <= m < N_MUSCLES)
    polygon = "" if len(region.polygon) >= MIN_VERTICES else "  — no polygon: draw one"
    n = len(region.combinations)
    combined = f" + {n} combination{'s' * (n != 1)}" if n else ""
    return f"{head}: {muscles or 'no muscle'}{combined}{polygon}"


# ---- the page -----------------------------------------------------------------------------------

class RegionsPage(Page):
    title = "Regions"
    aspects = frozenset({"template", "labels", "leds", "video", "settings", "models"})

    def refresh_for(self, aspects: frozenset) -> None:
        # Of the settings, the difference images use only the Laplacian size.
        if aspects == {"settings"} and self._shown_ksize == self._project_ksize():
            return
        self.refresh()

    def _project_ksize(self) -> int:
        return int(self.project.settings.get("laplacian_ksize", 3)) if self.project else 3

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._shown_ksize: int | None = None
        self._frames: PoseFrames | None = None
        self._frames_error = ""
        self._views: dict[tuple, GestureView] = {}
        self._shown_view_key: tuple | None = None
        self._editor_rows: list[int] = []      # template index of each polygon in the editor
        self._selected_name: str | None = None
        self._draw_target: str | None = None   # a polygon-less CR that the next drawing fills
        self._syncing = False
        self._build()

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        self.gesture_combo = QComboBox()
        self.gesture_combo.addItems(GESTURES)
        self.take_spin = QSpinBox()
        self.take_spin.setPrefix("take ")
        self.take_spin.setRange(1, 1)
        self.gesture_combo.setToolTip("The gesture whose apex is compared with the neutral frame")
        self.take_spin.setToolTip("Which take of the gesture is shown (↑/↓ with the box focused)")
        self.laplacian_check = QCheckBox("Laplacian")
        self.laplacian_check.setToolTip("Difference of the Laplacian-filtered frames (what the "
                                        "classifier sees) instead of the raw frames")
        self.smooth_check = QCheckBox("Smooth")
        self.smooth_check.setChecked(True)
        self.smooth_check.setToolTip("Median 3×3 and a small blur of the difference, so the "
                                     "video's 8×8 compression blocks do not dominate it")
        self.fill_check = QCheckBox("Fill CRs")
        self.fill_check.setToolTip("Tint the inside of each CR (unticked: outlines only, the "
                                   "difference image stays visible)")
        self.scale_low = QLabel()
        self.scale_bar = QLabel()
        self.scale_bar.setObjectName("differenceScale")
        self.scale_bar.setPixmap(colour_scale_pixmap(DIFFERENCE_COLORMAP))
        self.scale_high = QLabel()
        self.scale_bar.setToolTip("Colour scale of the difference: blue where the apex is "
                                  "darker than the neutral frame, red where it is brighter")
        self.opacity_slider = QSlider(Qt.Orientation.Horizontal)
        self.opacity_slider.setRange(0, 100)
        self.opacity_slider.setValue(DEFAULT_OPACITY_PERCENT)
        self.opacity_slider.setFixedWidth(140)
        self.opacity_slider.setToolTip("Opacity of the difference image over the neutral frame "
                                       "(←/→ with the slider focused)")
        self.note_label = QLabel()
        self.note_label.setObjectName("regionsNote")
        self.note_label.setWordWrap(True)

        bar = QHBoxLayout()
        bar.addWidget(QLabel("Gesture"))
        bar.addWidget(self.gesture_combo)
        bar.addWidget(self.take_spin)
        bar.addWidget(self.laplacian_check)
        bar.addSpacing(12)
        bar.addWidget(QLabel("Overlay"))
        bar.addWidget(self.opacity_slider)
        bar.addStretch(1)
        scale = QHBoxLayout()
        scale.addWidget(self.smooth_check)
        scale.addWidget(self.fill_check)
        scale.addStretch(1)
        scale.addWidget(QLabel("difference"))
        scale.addWidget(self.scale_low)
        scale.addWidget(self.scale_bar)
        scale.addWidget(self.scale_high)

        self.editor = PolygonEditor()
        self.editor.setMinimumSize(420, 320)

        self.editor.set_fill_alpha(0)
        left = QVBoxLayout()
        left.addLayout(bar)
        left.addLayout(scale)
        left.addWidget(self.editor, 1)
        left.addWidget(self.note_label)

        layout = QHBoxLayout(self)
        layout.addLayout(left, 1)
        layout.addWidget(self._build_side_panel())

        self.gesture_combo.currentIndexChanged.connect(self._on_view_options)
        self.take_spin.valueChanged.connect(self._on_view_options)
        self.laplacian_check.toggled.connect(self._on_view_options)
        self.smooth_check.toggled.connect(self._on_view_options)
        self.fill_check.toggled.connect(
            lambda on: self.editor.set_fill_alpha(CR_FILL_ALPHA if on else 0))
        self.opacity_slider.valueChanged.connect(
            lambda value: self.editor.set_overlay_opacity(value / 100.0))
        self.editor.polygonAdded.connect(self._on_polygon_added)
        self.editor.polygonChanged.connect(self._on_polygon_changed)
        self.editor.polygonRemoved.connect(self._on_polygon_removed)
        self.editor.polygonSelected.connect(self._on_editor_selected)
        self.editor.drawingChanged.connect(self._on_drawing_changed)

    def _build_side_panel(self) -> QWidget:
        panel = QWidget()
        panel.setFixedWidth(330)
        self.region_list = QListWidget()
        self.region_list.setObjectName("regionList")
        self.region_list.setWordWrap(True)
        self.name_edit = QLineEdit()
        self.name_edit.setPlaceholderText("name of the selected CR")
        self.name_edit.setToolTip("Rename the selected CR (Enter); its model and label "
                                  "overrides follow the new name")
        self.muscle_list = QListWidget()
        self.muscle_list.setObjectName("muscleList")
        for muscle in MUSCLES:
            item = QListWidgetItem()
            item.setData(Qt.ItemDataRole.UserRole, muscle.id)
            item.setFlags(Qt.ItemFlag.ItemIsEnabled | Qt.ItemFlag.ItemIsUserCheckable)
            item.setCheckState(Qt.CheckState.Unchecked)
            self.muscle_list.addItem(item)
        self.combination_list = QListWidget()
        self.combination_list.setObjectName("combinationList")
        self.combination_list.setToolTip("Combinations of the selected CR's muscles trained as "
                                         "states of their own (pseudo-muscles), e.g. a wide "
                                         "smile firing zygomatic and risorius together")
        self.combination_list.setMaximumHeight(72)
        self.combination_list.setWordWrap(True)
        self.combination_list.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.add_combination_button = QPushButton("Add…")
        self.add_combination_button.setToolTip("Combine two or more of the selected CR's muscles "
                                               "into a pseudo-muscle (its model is dropped)")
        self.remove_combination_button = QPushButton("Remove")
        self.remove_combination_button.setToolTip("Remove the selected combination (the CR's "
                                                  "model is dropped; Ctrl+Z undoes)")
        self.combination_picker: CombinationPicker | None = None
        self.draw_button = QPushButton("Draw CR")
        self.draw_button.setToolTip("Click the vertices; Enter or a double-click closes, Esc "
                                    "cancels")
        self.delete_button = QPushButton("Delete CR")
        self.delete_button.setToolTip("Delete the selected CR and its model (Delete on the "
                                      "canvas)")
        self.merge_button = QPushButton("Merge")
        self.merge_button.setToolTip("Merge CRs whose polygons overlap into one CR (convex hull, "
                                     "union of the muscles)")
        self.load_button = QPushButton("Load template…")
        self.save_button = QPushButton("Save template…")
        self.load_button.setToolTip("Replace the CR template by a regions.json (models of "
                                    "changed CRs are dropped; Ctrl+Z undoes)")
        self.save_button.setToolTip("Save the CR template as a regions.json for another session")
        self.problems_label = QLabel()
        self.problems_label.setObjectName("regionsProblems")
        self.problems_label.setWordWrap(True)

        crs = QGroupBox("Co-articulation regions")
        crs_layout = QVBoxLayout(crs)
        crs_layout.addWidget(self.region_list, 2)
        row = QHBoxLayout()
        for button in (self.draw_button, self.delete_button, self.merge_button):
            row.addWidget(button)
        crs_layout.addLayout(row)
        form = QFormLayout()
        form.addRow("Name", self.name_edit)
        crs_layout.addLayout(form)
        crs_layout.addWidget(QLabel("Muscles of the selected CR"))
        crs_layout.addWidget(self.muscle_list, 3)
        combination_row = QHBoxLayout()
        combination_row.addWidget(QLabel("Combinations"), 1)
        combination_row.addWidget(self.add_combination_button)
        combination_row.addWidget(self.remove_combination_button)
        crs_layout.addLayout(combination_row)
        crs_layout.addWidget(self.combination_list, 1)
        files = QHBoxLayout()
        files.addWidget(self.load_button)
        files.addWidget(self.save_button)

        layout = QVBoxLayout(panel)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(crs, 1)
        layout.addLayout(files)
        layout.addWidget(self.problems_label)

        self.region_list.currentRowChanged.connect(self._on_list_selected)
        self.name_edit.editingFinished.connect(self._on_rename)
        self.muscle_list.itemChanged.connect(self._on_muscle_toggled)
        self.add_combination_button.clicked.connect(self.ask_combination)
        self.remove_combination_button.clicked.connect(self.remove_selected_combination)
        self.combination_list.currentRowChanged.connect(lambda _row: self._sync_combination_buttons())
        self.draw_button.clicked.connect(self.start_drawing)
        self.delete_button.clicked.connect(self._on_delete_clicked)
        self.merge_button.clicked.connect(self.merge_overlapping)
        self.load_button.clicked.connect(self._on_load_clicked)
        self.save_button.clicked.connect(self._on_save_clicked)
        return panel

    # -- Page interface -------------------------------------------------------------------------
    def set_project(self, project, undo_stack) -> None:
        if self._frames is not None:
            self._frames.close()
        self._frames = None
        self._views.clear()
        self._shown_view_key = None
        self._selected_name = None
        self._frames_error = ""
        if project is not None:
            try:
                self._frames = PoseFrames(project)
            except CoartError as err:
                self._frames_error = str(err)
        super().set_project(project, undo_stack)

    def refresh(self) -> None:
        if self.project is None:
            return
        self._shown_ksize = self._project_ksize()
        self._show_gesture()
        self._sync_regions()

    def needs(self) -> str | None:
        if self.project is None:
            return None
        template = self.project.template
        parts = []
        missing = len(muscles_without_region(template))
        if missing:
            parts.append(f"{missing} muscle{'s' if missing > 1 else ''} without a CR")
        problems = len(template.problems())
        if problems:
            parts.append(f"{problems} template problem{'s' if problems > 1 else ''}")
        return ", ".join(parts) or None

    # -- the image ------------------------------------------------------------------------------
    def _view_key(self) -> tuple:
        labels = self.project.labels
        segments = tuple((s.gesture, s.phase, s.start, s.end, s.regions)
                         for s in (labels.segments if labels else ()))
        neutral = labels.neutral_frame if labels else 0
        return (self.gesture_combo.currentText(), self.take_spin.value(),
                self.laplacian_check.isChecked(), neutral, hash(segments),
                self.smooth_check.isChecked())

    def _show_gesture(self) -> None:
        self._update_take_range()
        key = self._view_key()
        if key == self._shown_view_key:
            return
        self._shown_view_key = key
        view = self._gesture_view(key)
        self.editor.set_image(view.neutral)
        if view.difference is None:
            self.editor.clear_overlay()
            self.scale_low.setText("")
            self.scale_high.setText("")
        else:
            difference = (smoothed_difference(view.difference) if self.smooth_check.isChecked()
                          else view.difference)
            peak = float(np.percentile(np.abs(difference), OVERLAY_PEAK_PERCENTILE)) or 1.0
            self.editor.set_overlay(difference, colormap=DIFFERENCE_COLORMAP,
                                   levels=(-peak, peak),
                                   opacity=self.opacity_slider.value() / 100.0)
            self.scale_low.setText(f"−{peak:.3g}")
            self.scale_high.setText(f"+{peak:.3g}")
        self.note_label.setText(view.note)

    def _gesture_view(self, key: tuple) -> GestureView:
        if key in self._views:
            return self._views[key]
        w, h = self.project.template.frame_size
        if self._frames is None:
            return GestureView(np.zeros((h, w), np.float32), None,
                               f"no calibration video: {self._frames_error}")
        gesture, take, laplacian = key[0], key[1] - 1, key[2]
        try:
            view = self._frames.gesture_view(self.project.labels, gesture, take, laplacian)
        except CoartError as err:
            return GestureView(np.zeros((h, w), np.float32), None, str(err))
        self._views[key] = view
        return view

    def _update_take_range(self) -> None:
        n = len(gesture_takes(self.project.labels, self.gesture_combo.currentText()))
        self.take_spin.blockSignals(True)
        self.take_spin.setRange(1, max(1, n))
        self.take_spin.setSuffix(f" of {n}")
        self.take_spin.setEnabled(n > 1)
        self.take_spin.blockSignals(False)

    @Slot()
    def _on_view_options(self) -> None:
        if self.project is not None:
            self._show_gesture()

    # -- regions: model -> widgets --------------------------------------------------------------
    def _regions(self) -> list[Region]:
        return self.project.template.regions

    def _selected_region(self) -> Region | None:
        names = self.project.template.names() if self.project is not None else []
        return self._regions()[names.index(self._selected_name)] \
            if self._selected_name in names else None

    def _sync_regions(self) -> None:
        self._syncing = True
        try:
            regions = self._regions()
            self._editor_rows = [i for i, r in enumerate(regions) if len(r.polygon) >= MIN_VERTICES]
            self.editor.set_polygons([(regions[i].name, regions[i].polygon)
                                     for i in self._editor_rows])
            self.region_list.clear()
            for region in regions:
                self.region_list.addItem(region_caption(region))
            if self._selected_name not in self.project.template.names():
                self._selected_name = None
            self._sync_selection()
            problems = self.project.template.problems()
            self.problems_label.setText("\n".join(problems[:4]) +
                                        (f"\n(and {len(problems) - 4} more)"
                                         if len(problems) > 4 else ""))
        finally:
            self._syncing = False

    def _sync_selection(self) -> None:
        """List row, editor selection, name field and muscle checks of the selected CR."""
        was_syncing, self._syncing = self._syncing, True
        try:
            names = self.project.template.names()
            row = names.index(self._selected_name) if self._selected_name in names else -1
            self.region_list.setCurrentRow(row)
            editor_index = self._editor_rows.index(row) if row in self._editor_rows else -1
            if self.editor.selected_index() != editor_index:
                self.editor.set_selected_index(editor_index)
            region = self._selected_region()
            self.name_edit.setText(region.name if region else "")
            self.name_edit.setEnabled(region is not None)
            self.muscle_list.setEnabled(region is not None)
            self.delete_button.setEnabled(region is not None)
            self._sync_muscles(region)
            self._sync_combinations(region)
        finally:
            self._syncing = was_syncing

    def _sync_muscles(self, region: Region | None) -> None:
        owner = {m: r.name for r in self._regions() for m in r.muscles}
        self.muscle_list.blockSignals(True)
        for row, muscle in enumerate(MUSCLES):
            item = self.muscle_list.item(row)
            held = region is not None and muscle.id in region.muscles
            elsewhere = owner.get(muscle.id)
            where = "" if held or elsewhere is None else f"  (in {elsewhere})"
            item.setText(f"{muscle.id:2d}  {muscle.name}{where}")
            item.setToolTip(f"{muscle.name}: exercised by {muscle.gesture}")
            item.setCheckState(Qt.CheckState.Checked if held else Qt.CheckState.Unchecked)
        self.muscle_list.blockSignals(False)

    def _sync_combinations(self, region: Region | None) -> None:
        self.combination_list.blockSignals(True)
        self.combination_list.clear()
        for combination in (region.combinations if region is not None else ()):
            item = QListWidgetItem(combination_caption(combination))
            item.setData(Qt.ItemDataRole.UserRole, int(combination))
            self.combination_list.addItem(item)
        self.combination_list.blockSignals(False)
        self.combination_list.setEnabled(region is not None)
        self._sync_combination_buttons()

    def _sync_combination_buttons(self) -> None:
        region = self._selected_region() if self.project is not None else None
        self.add_combination_button.setEnabled(region is not None and len(region.muscles) >= 2)
        self.remove_combination_button.setEnabled(
            region is not None and self.combination_list.currentRow() >= 0)

    # -- selection ------------------------------------------------------------------------------
    @Slot(int)
    def _on_list_selected(self, row: int) -> None:
        if self._syncing or self.project is None:
            return
        names = self.project.template.names()
        self._selected_name = names[row] if 0 <= row < len(names) else None
        self._sync_selection()

    @Slot(int)
    def _on_editor_selected(self, index: int) -> None:
        if self._syncing or self.project is None:
            return
        self._selected_name = (self._regions()[self._editor_rows[index]].name
                               if 0 <= index < len(self._editor_rows) else None)
        self._sync_selection()

    # -- edits ----------------------------------------------------------------------------------
    def _push(self, template: Template, text: str, renames: dict[str, str] | None = None) -> None:
        command = TemplateEditCommand(self.project, template, text, renames)
        if command.isObsolete():
            return
        dropped = command.dropped_models()
        self.undo_stack.push(command)
        if dropped:
            self.status_message.emit(f"{text}: the trained model of {', '.join(dropped)} no longer "
                                     f"fits; retrain on the Train page")

    def start_drawing(self) -> None:
        """Draw a new CR (or the polygon of the selected CR that has none)."""
        region = self._selected_region()
        if region is not None and len(region.polygon) < MIN_VERTICES:
            self._draw_target = region.name
        else:
            self._draw_target = None
        self.editor.start_drawing(self._draw_target or free_region_name(self.project.template))

    @Slot(bool)
    def _on_drawing_changed(self, drawing: bool) -> None:
        self.draw_button.setEnabled(not drawing)
        if drawing:
            self.status_message.emit("Click the vertices of the CR; Enter or a double-click "
                                     "closes it, Esc cancels")

    @Slot(str, object)
    def _on_polygon_added(self, name: str, pts: np.ndarray) -> None:
        edited = copy_template(self.project.template)
        if self._draw_target is not None and self._draw_target in edited.names():
            edited.region(self._draw_target).polygon = np.asarray(pts, np.float64)
            text = f"Draw the polygon of {self._draw_target}"
        else:
            name = name if name not in edited.names() else free_region_name(edited)
            edited.regions.append(Region(name, (), np.asarray(pts, np.float64)))
            text = f"Draw {name}"
        self._selected_name = self._draw_target or name
        self._draw_target = None
        self._push(edited, text)

    @Slot(int, object, object)
    def _on_polygon_changed(self, index: int, old: np.ndarray, new: np.ndarray) -> None:
        edited = copy_template(self.project.template)
        region = edited.regions[self._editor_rows[index]]
        region.polygon = np.asarray(new, np.float64)
        self._selected_name = region.name
        self._push(edited, f"{describe_polygon_edit(old, new).capitalize()} {region.name}")

    @Slot(int, str, object)
    def _on_polygon_removed(self, index: int, name: str, _pts: np.ndarray) -> None:
        self._remove_region(self._editor_rows[index])

    @Slot()
    def _on_delete_clicked(self) -> None:
        region = self._selected_region()
        if region is not None:
            self._remove_region(self.project.template.names().index(region.name))

    def _remove_region(self, template_index: int) -> None:
        edited = copy_template(self.project.template)
        removed = edited.regions.pop(template_index)
        self._selected_name = None
        self._push(edited, f"Delete {removed.name}")

    @Slot()
    def _on_rename(self) -> None:
        region = self._selected_region()
        if self._syncing or region is None:
            return
        new_name = self.name_edit.text().strip()
        if new_name == region.name:
            return
        try:   # the model's one name rule (model.names), also for the GUI
            edited = self.project.template.renamed(region.name, new_name)
        except RegionError as err:
            self.name_edit.setText(region.name)
            self.report_error("Rename CR", err)
            return
        old_name, self._selected_name = region.name, new_name
        self._push(edited, f"Rename {old_name} to {new_name}", renames={old_name: new_name})

    @Slot(QListWidgetItem)
    def _on_muscle_toggled(self, item: QListWidgetItem) -> None:
        region = self._selected_region()
        if self._syncing or region is None:
            return
        muscle = int(item.data(Qt.ItemDataRole.UserRole))
        checked = item.checkState() == Qt.CheckState.Checked
        previous_owner = next((r.name for r in self.project.template.regions
                               if r.name != region.name and muscle in r.muscles), None)
        edited = with_muscle(self.project.template, region.name, muscle, checked)
        verb = "Assign" if checked else "Unassign"
        name = MUSCLES[muscle].name
        if checked and previous_owner:  # a muscle belongs to one CR: say it left the other
            text = f"Move {name} from {previous_owner} to {region.name}"
            self._push(edited, text)
            self.status_message.emit(f"{name} moved out of {previous_owner} into {region.name} "
                                     "(a muscle belongs to one CR)")
            return
        self._push(edited, f"{verb} {name} {'to' if checked else 'from'} {region.name}")

    def ask_combination(self) -> None:
        """Open the picker of the selected CR's muscles (window modal, not blocking); its OK
        adds the combination as one command."""
        region = self._selected_region()
        if region is None or len(region.muscles) < 2:
            return
        muscles = [(m, MUSCLES[m].name, MUSCLES[m].gesture) for m in region.muscles
                   if 0 <= m < N_MUSCLES]
        picker = CombinationPicker(region.name, muscles,
                                   [components(c) for c in region.combinations], self)
        picker.accepted.connect(lambda: self.add_combination(region.name, picker.chosen()))
        picker.finished.connect(lambda _result: picker.deleteLater())
        self.combination_picker = picker
        picker.open()

    def add_combination(self, region_name: str, muscles) -> None:
        """List the combination of `muscles` in `region_name` (one undoable command)."""
        if region_name not in self.project.template.names():
            return
        combination = pseudo_id(muscles)
        self._selected_name = region_name
        self._push(with_combination(self.project.template, region_name, muscles, True),
                   f"Add combination {muscle_name(combination)} to {region_name}")

    @Slot()
    def remove_selected_combination(self) -> None:
        region = self._selected_region()
        item = self.combination_list.currentItem()
        if region is None or item is None:
            return
        combination = int(item.data(Qt.ItemDataRole.UserRole))
        self._push(with_combination(self.project.template, region.name, components(combination),
                                    False),
                   f"Remove combination {muscle_name(combination)} from {region.name}")

    def merge_overlapping(self) -> None:
        """Merge every group of overlapping polygons into one CR (model.regions.merge_rois)."""
        template = self.project.template
        drawn = [copy_region(r) for r in template.regions if len(r.polygon) >= MIN_VERTICES]
        undrawn = [copy_region(r) for r in template.regions if len(r.polygon) < MIN_VERTICES]
        merged = merge_rois(drawn)
        if len(merged) == len(drawn):
            self.status_message.emit("No overlapping CRs to merge")
            return
        kept = {r.name for r in merged}
        absorbed = [r.name for r in drawn if r.name not in kept]
        self._push(Template(template.frame_size, merged + undrawn),
                   f"Merge overlapping CRs ({', '.join(absorbed)} absorbed)")

    # -- template files -------------------------------------------------------------------------
    def ask_template_to_load(self) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(self, "Load CR template", "", TEMPLATE_FILTER)
        return Path(path) if path else None

    def ask_template_save_path(self) -> Path | None:
        path, _ = QFileDialog.getSaveFileName(self, "Save CR template", "regions.json",
                                              TEMPLATE_FILTER)
        return Path(path) if path else None

    @Slot()
    def _on_load_clicked(self) -> None:
        path = self.ask_template_to_load()
        if path is not None:
            self.load_template(path)

    def load_template(self, path: Path) -> None:
        """Replace the CRs by those of a regions.json, as one undoable edit."""
        try:
            template = Template.load(path)
            own_size = tuple(self.project.template.frame_size)
            if tuple(template.frame_size) != own_size:
                raise RegionError(f"{path}: the template is for {template.frame_size[0]}x"
                                  f"{template.frame_size[1]} frames, this project's are "
                                  f"{own_size[0]}x{own_size[1]}")
        except CoartError as err:
            self.report_error("Load CR template", err)
            return
        self._push(template, f"Load template {Path(path).name}")

    @Slot()
    def _on_save_clicked(self) -> None:
        path = self.ask_template_save_path()
        if path is not None:
            self.save_template(path)

    def save_template(self, path: Path) -> None:
        try:
            try:
                self.project.template.save(path)
            except OSError as err:
                raise RegionError(f"{path}: cannot write the CR template ({err})") from err
        except CoartError as err:
            self.report_error("Save CR template", err)
            return
        self.status_message.emit(f"Wrote {path}")
