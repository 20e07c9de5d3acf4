"""Train page: train every CR (or one) in the background and judge each CR's model.

The LEDs of the calibration video are tracked once for all the CRs being trained; then, per CR,
the model is fitted and cross-validated leaving one repetition (take) out, each CR with its own
progress bar. The GUI thread only receives progress signals; Cancel stops the worker at its next
check (between frames while tracking, between CRs and steps after that).

Results replace ``project.models`` as one undoable ReplaceModelsCommand, together with the
per-CR reports (kept in ``project.extra["train_reports"]``, JSON, so they are saved with the
project): undo brings the previous models and reports back, so a technician can train with
pca, compare, and undo back to ica. A model set is a few MB at most (pixels: n_train x n_pix
floats per CR), small enough for the undo history.

Report per CR: state accuracy and mean intensity error of the held-out frames, the confusion
matrix (widgets.plots.ConfusionHeatmap) and the training signatures in the model's space,
projected to 2-D (widgets.plots.SignatureScatter, coloured by muscle, sized by intensity).
"""
from __future__ import annotations

import copy
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, Qt, Signal, Slot
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (QAbstractItemView, QComboBox, QHBoxLayout, QHeaderView, QLabel,
                               QProgressBar, QPushButton, QSplitter, QTableWidget,
                               QTableWidgetItem, QVBoxLayout, QWidget)

from app.commands import ProjectCommand, SetValueCommand
from app.pages.base import Page
from app.workers import Worker, while_alive
from model.catalogue import DEFAULT_REGION_TITLES, MUSCLES
from model.errors import CoartError
from model.project import REPORTS_KEY
from model.trainer import TrainingInputs, TrainingOutcome, train_regions
from model.training import METHODS, RegionModel
from widgets.plots import ConfusionHeatmap, SignatureScatter, project_2d

METHOD_TITLES = {"ica": "ICA (paper)", "pca": "PCA", "pixels": "raw pixels"}
STALE_COLOUR = QColor("#f0b35a")
COLUMNS = ("CR", "muscles", "model", "progress", "accuracy", "intensity err.")
PROGRESS_COLUMN = 3


def report_for(project: Any, name: str) -> dict | None:
    """The stored report of a CR if it describes the CR's current model."""
    report = project.extra.get(REPORTS_KEY, {}).get(name)
    model = project.models.get(name)
    if report is None or model is None:
        return None
    if report.get("method") != model.method or report.get("n_train") != len(model.muscle):
        return None
    return report


def per_state_recall_precision(report: dict) -> list[tuple[str, float | None, float | None, int]]:
    """(state, recall, precision, frames) of each state of a report's confusion matrix (rows =
    true state, columns = predicted): the overall accuracy hides a muscle called neutral."""
    confusion = np.asarray(report.get("confusion") or [], np.int64)
    if confusion.ndim != 2 or confusion.size == 0:
        return []
    truth, predicted, hits = confusion.sum(axis=1), confusion.sum(axis=0), np.diag(confusion)
    return [(state, hits[k] / truth[k] if truth[k] else None,
             hits[k] / predicted[k] if predicted[k] else None, int(truth[k]))
            for k, state in enumerate(report["states"])]


def per_state_lines(report: dict) -> list[str]:
    def pct(value):
        return "—" if value is None else f"{value:.0%}"
    return [f"  {state_title(state)}: recall {pct(recall)}, precision {pct(precision)} "
            f"({frames} frames)"
            for state, recall, precision, frames in per_state_recall_precision(report)]


def state_title(state: str) -> str:
    return state.replace("_", " ")


class ReplaceModelsCommand(ProjectCommand):
    """Trained models (and their reports) replace those of the same CRs
    (``Project.replace_models``); undo restores the previous models and reports."""

    def __init__(self, project: Any, models: dict[str, RegionModel], reports: dict[str, dict],
                 method: str, trained_on: dict[str, dict] | None = None):
        names = ", ".join(sorted(models))
        super().__init__(project, f"Train {names} ({method})" if len(models) < 4
                         else f"Train {len(models)} CRs ({method})")
        self.models, self.reports = dict(models), copy.deepcopy(reports)
        self.trained_on = copy.deepcopy(trained_on or {})
        self.before = project.snapshot("models")

    def apply(self) -> None:
        self.project.replace_models(self.models, self.reports, self.trained_on)

    def revert(self) -> None:
        self.project.restore(self.before)


# ---- the page ------------------------------------------------------------------------------------

class RegionProgress(QObject):
    """Carries the worker's per-CR progress to the GUI thread (a queued signal)."""
    changed = Signal(str, float, str)


class TrainPage(Page):
    title = "Train"
    aspects = frozenset({"template", "labels", "leds", "video", "settings", "models"})

    def refresh_for(self, aspects: frozenset) -> None:
        if aspects == {"settings"}:   # only the method combo shows a setting
            self._show_method()
            return
        self.refresh()

    def _show_method(self) -> None:
        index = self.method_combo.findData(self.project.settings.get("method", "ica"))
        self.method_combo.setCurrentIndex(max(index, 0))

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.worker: Worker | None = None
        self.region_progress = RegionProgress(self)
        self.region_progress.changed.connect(self._on_region_progress)
        self.bars: dict[str, QProgressBar] = {}
        self.last_failures: dict[str, str] = {}
        self._build()

    def _build(self) -> None:
        self.method_combo = QComboBox()
        for method in METHODS:
            self.method_combo.addItem(METHOD_TITLES[method], method)
        self.method_combo.activated.connect(self._on_method_chosen)
        self.train_all_button = QPushButton("Train all CRs")
        self.train_all_button.clicked.connect(lambda: self.start_training(None))
        self.train_one_button = QPushButton("Train selected CR")
        self.train_one_button.clicked.connect(self._train_selected)
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel_training)
        self.method_combo.setToolTip("How each CR's frames are described: ICA (the paper), "
                                     "PCA, or the raw pixels")
        self.train_all_button.setToolTip("Train every CR in the background (one undo step)")
        self.train_one_button.setToolTip("Train only the CR selected in the table")
        self.cancel_button.setToolTip("Stop training; the models stay as they were")
        self.status_label = QLabel()
        top = QHBoxLayout()
        top.addWidget(QLabel("Method"))
        for w in (self.method_combo, self.train_all_button, self.train_one_button,
                  self.cancel_button):
            top.addWidget(w)
        top.addWidget(self.status_label, 1)

        self.table = QTableWidget(0, len(COLUMNS))
        self.table.setHorizontalHeaderLabels(COLUMNS)
        self.table.verticalHeader().hide()
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(QHeaderView.ResizeMode.ResizeToContents)
        header.setSectionResizeMode(PROGRESS_COLUMN, QHeaderView.ResizeMode.Stretch)
        self.table.itemSelectionChanged.connect(self._show_report)

        self.report_title = QLabel()
        self.report_title.setStyleSheet("font-size: 15pt; font-weight: bold;")
        self.report_summary = QLabel()
        self.report_summary.setWordWrap(True)
        self.heatmap = ConfusionHeatmap()
        self.scatter = SignatureScatter()
        self.scatter.plotItem.setTitle("training signatures (2-D projection)")
        self.heatmap.plotItem.setTitle("held-out frames: true vs predicted state")
        plots = QSplitter(Qt.Orientation.Vertical)
        plots.addWidget(self.heatmap)
        plots.addWidget(self.scatter)
        report = QWidget()
        column = QVBoxLayout(report)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(self.report_title)
        column.addWidget(self.report_summary)
        column.addWidget(plots, 1)

        split = QSplitter(Qt.Orientation.Horizontal)
        split.addWidget(self.table)
        split.addWidget(report)
        split.setSizes([700, 520])
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addWidget(split, 1)

    # ---- training ------------------------------------------------------------------------------
    def method(self) -> str:
        return self.method_combo.currentData()

    def is_training(self) -> bool:
        return self.worker is not None

    def selected_region(self) -> str | None:
        rows = self.table.selectionModel().selectedRows() if self.table.selectionModel() else []
        return self.table.item(rows[0].row(), 0).data(Qt.ItemDataRole.UserRole) if rows else None

    def _train_selected(self) -> None:
        name = self.selected_region()
        if name is None:
            self.status_label.setText("Select a CR in the table first.")
            return
        self.start_training([name])

    def start_training(self, regions: list[str] | None) -> None:
        if self.project is None or self.is_training():
            return
        try:
            inputs = TrainingInputs.from_project(self.project)
        except CoartError as err:   # no labels, no LED reference, no video
            self.report_error("Cannot train", err)
            return
        names = regions or inputs.template.names()
        for name in names:
            self._set_bar(name, 0.0, "waiting")
        self.last_failures = {k: v for k, v in self.last_failures.items() if k not in names}
        worker = Worker(train_regions, inputs, self.method(), regions,
                        on_region=self.region_progress.changed.emit)
        worker.signals.returned.connect(self._on_trained)
        worker.signals.errored.connect(while_alive(
                self, lambda err: self.report_error("Training failed", err)))
        worker.signals.cancelled.connect(while_alive(
                self, lambda: self._on_stopped(names, "cancelled")))
        worker.signals.errored.connect(while_alive(
                self, lambda _err: self._on_stopped(names, "failed")))
        worker.signals.finished.connect(self._on_finished)
        self.worker = worker
        self._show_busy(True, f"Training {len(names)} CR{'s' * (len(names) != 1)} "
                              f"with {METHOD_TITLES[self.method()]}…")
        worker.start()

    def cancel_training(self) -> None:
        if self.worker is not None:
            self.worker.cancel()
            self.cancel_button.setEnabled(False)
            self.status_label.setText("Cancelling…")

    def _show_busy(self, busy: bool, text: str) -> None:
        self.train_all_button.setEnabled(not busy)
        self.train_one_button.setEnabled(not busy)
        self.method_combo.setEnabled(not busy)
        self.cancel_button.setEnabled(busy)
        self.status_label.setText(text)

    @Slot(str, float, str)
    def _on_region_progress(self, name: str, fraction: float, text: str) -> None:
        self._set_bar(name, fraction, text)

    def _set_bar(self, name: str, fraction: float, text: str) -> None:
        bar = self.bars.get(name)
        if bar is not None:
            bar.setValue(round(fraction * bar.maximum()))
            bar.setFormat(f"{text} %p%" if 0 < fraction < 1 else text)

    def _on_trained(self, outcome: TrainingOutcome) -> None:
        if self.project is None:
            return
        try:
            current = TrainingInputs.from_project(self.project).fingerprint()
        except CoartError:  # the project lost its labels / reference / video meanwhile
            current = None
        if current != outcome.inputs.fingerprint():
            self.status_label.setText("The template, labels or LEDs changed while training: "
                                      "results discarded, train again.")
            return
        self.last_failures.update(outcome.failures)
        if outcome.models:
            self.undo_stack.push(ReplaceModelsCommand(
                self.project, outcome.models, outcome.reports, outcome.method,
                {name: outcome.inputs.record(name) for name in outcome.models}))
        failed = "; ".join(f"{n}: {why}" for n, why in outcome.failures.items())
        self.status_label.setText(f"Trained {len(outcome.models)} CR"
                                  f"{'s' * (len(outcome.models) != 1)}."
                                  + (f" Not trained: {failed}" if failed else ""))
        self.refresh()

    def _on_stopped(self, names: list[str], how: str) -> None:
        for name in names:
            self._set_bar(name, 0.0, how)
        self.status_label.setText(f"Training {how}; the models are unchanged.")

    def _on_finished(self) -> None:
        self.worker = None
        self._show_busy(False, self.status_label.text())

    @Slot(int)
    def _on_method_chosen(self, index: int) -> None:
        method = self.method_combo.itemData(index)
        if self.project is None or method == self.project.settings["method"]:
            return
        settings = self.project.settings
        self.undo_stack.push(SetValueCommand.from_getter(
            self.project, lambda: settings["method"],
            lambda value: self.project.set_setting("method", value), method,
            f"Training method {method}"))

    # ---- table and report ----------------------------------------------------------------------
    def _fill_table(self) -> None:
        selected = self.selected_region()
        names = self.project.template.names()
        if [self.table.item(r, 0).data(Qt.ItemDataRole.UserRole)
                for r in range(self.table.rowCount())] != names:
            self.table.setRowCount(len(names))
            self.bars = {}
            for row, name in enumerate(names):
                bar = QProgressBar()
                bar.setRange(0, 1000)
                bar.setFormat("")
                self.table.setCellWidget(row, PROGRESS_COLUMN, bar)
                self.bars[name] = bar
        stale = self.project.stale_regions()
        for row, region in enumerate(self.project.template.regions):
            title = DEFAULT_REGION_TITLES.get(region.name)
            cr = QTableWidgetItem(region.name + (f" {title}" if title else ""))
            cr.setData(Qt.ItemDataRole.UserRole, region.name)
            muscles = QTableWidgetItem(", ".join(str(m) for m in region.muscles))
            muscles.setToolTip("\n".join(f"{m} {MUSCLES[m].name}" for m in region.muscles))
            model = self.project.models.get(region.name)
            report = report_for(self.project, region.name)
            if model is not None:
                state = f"{model.method} · {model.signatures.shape[1]} comp."
                if region.name in stale:
                    state = f"stale ({stale[region.name]}): retrain"
            elif region.name in self.project.damaged_regions:
                state = "damaged: retrain"
            else:
                state = self.last_failures.get(region.name, "untrained")
            accuracy = report and report.get("accuracy")
            mae = report and report.get("intensity_mae")
            cells = (cr, muscles, QTableWidgetItem(state), None,
                     QTableWidgetItem("—" if accuracy is None else f"{accuracy:.0%}"),
                     QTableWidgetItem("—" if mae is None else f"{mae:.3f}"))
            for col, item in enumerate(cells):
                if item is not None:
                    if region.name in stale:
                        item.setForeground(STALE_COLOUR)
                        item.setToolTip(f"Trained before: {stale[region.name]}. Train again.")
                    self.table.setItem(row, col, item)
            if not self.is_training():
                self._set_bar(region.name, 1.0 if model is not None else 0.0,
                              "trained" if model is not None else "")
        if selected in names:
            self.table.selectRow(names.index(selected))
        elif names and self.selected_region() is None:
            self.table.selectRow(0)

    def _show_report(self) -> None:
        name = self.selected_region()
        if self.project is None or name is None:
            return
        region = self.project.template.region(name)
        title = DEFAULT_REGION_TITLES.get(name)
        self.report_title.setText(name + (f" — {title}" if title else ""))
        model = self.project.models.get(name)
        report = report_for(self.project, name)
        self.scatter.setVisible(model is not None)
        self.heatmap.setVisible(report is not None)
        if model is None:
            self.report_summary.setText(self.last_failures.get(name, "Not trained yet."))
            return
        lines = [f"{model.method}, {model.signatures.shape[1]} components, "
                 f"{len(model.muscle)} training frames; muscles: "
                 + ", ".join(MUSCLES[m].name for m in region.muscles)]
        stale = self.project.stale_regions().get(name)
        if stale:
            lines.insert(0, f"Stale: {stale} since this model was trained — train it again.")
        if report is None:
            lines.append("No cross-validation report for this model (train it here to get one).")
        else:
            lines.append(self._report_line(report))
            lines += per_state_lines(report)
            self.heatmap.set_matrix(np.asarray(report["confusion"], np.int64),
                                   [state_title(s) for s in report["states"]])
        self.report_summary.setText("\n".join(lines))
        self.scatter.set_points(project_2d(model.signatures),   # pseudo-muscles by their ids
                               [model.state_id(int(m)) for m in model.muscle], model.intensity)

    @staticmethod
    def _report_line(report: dict) -> str:
        accuracy, mae = report.get("accuracy"), report.get("intensity_mae")
        if accuracy is None:
            return (f"Cross-validation needs at least two takes of a gesture "
                    f"({report['n_folds']} found).")
        return (f"Leave one take out ({report['n_folds']} folds): state accuracy {accuracy:.1%}, "
                "intensity error " + ("—" if mae is None else f"{mae:.3f}")
                + (f"; {report['lost']} training frames lost their LEDs" if report.get("lost")
                   else ""))

    # ---- Page interface ------------------------------------------------------------------------
    def set_project(self, project: Any, undo_stack) -> None:
        self.cancel_training()
        self.last_failures = {}
        super().set_project(project, undo_stack)

    def refresh(self) -> None:
        if self.project is None:
            return
        self._show_method()
        self._fill_table()
        self._show_report()

    def needs(self) -> str | None:
        if self.project is None:
            return None
        n = len(self.project.untrained_regions())
        stale = len(self.project.stale_regions())
        parts = ([f"{n} CR{'s' * (n != 1)} untrained"] if n else []) \
            + ([f"{stale} stale" if n else f"{stale} CR{'s' * (stale != 1)} stale"] if stale else [])
        return ", ".join(parts) or None
