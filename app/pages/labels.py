"""Labels page: mark where each take of each gesture rises (P), holds (A) and falls (N).

The pyqtgraph timeline (widgets.timeline) shows the calibration video's motion energy — the mean
|Laplacian of the pose-normalised frame − that of the neutral frame| inside the face or one CR,
computed once in a background worker and cached — and one row of P/A/N bands per gesture.
Drag a band's edge or body; ←/→ step the playhead; P/A/N start that phase of the chosen gesture
at the playhead; [ and ] set the selected segment's start / end; Delete removes it. The frame
under the playhead is shown beside the per-CR override of the selected take (for asymmetric
gestures) and the list of problems (click one to jump to it). "Propose" segments the video from
the motion energy (model.segmentation.propose_segments); the proposal is a draft until "Accept" makes it the
labels in one undoable step. The gestures are the nine of the catalogue and the template's
combinations (pseudo-muscles: "smile+cheek_pinch" for a CR combining zygomatic and risorius,
model.calibration.session_gestures), each with a timeline row; a combination take holds for the
CRs that list that combination.

Every edit of the project is one LabelsEditCommand (app/pages/labels_commands.py).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from PySide6.QtCore import QTimer, Slot
from PySide6.QtWidgets import (QComboBox, QHBoxLayout, QLabel, QProgressBar, QPushButton,
                               QVBoxLayout, QWidget)

from app.pages.base import Page
from app.pages.labels_commands import LabelsEditCommand
from model.editing import copy_labels
from app.workers import Worker
from model.calibration import session_gestures
from model.catalogue import GESTURES
from model.errors import CoartError
from model.labels import Labels, Segment
from model.registration import registrar_for
from model.segmentation import (FACE, Problem, drawn_regions, find_problems, motion_energy,
                                propose_segments, start_phase, take_of)
from widgets.image_view import ImageView
from widgets.phase_legend import PhaseLegend
from widgets.problems_panel import ProblemsPanel
from widgets.take_panel import TakePanel
from widgets.timeline import Timeline

class LabelsPage(Page):
    title = "Labels"
    aspects = frozenset({"labels", "template", "leds", "video", "settings"})

    def refresh_for(self, aspects: frozenset) -> None:
        # Of the settings, the motion energy uses only the Laplacian size (its cache key).
        if aspects == {"settings"}:
            self._show_energy()
            self._start_energy_if_needed()
            return
        self.refresh()

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._source = None
        self._n_frames = 1
        self._energy_cache: dict[tuple, dict[str, np.ndarray]] = {}
        self._failed_keys: set[tuple] = set()
        self._worker: Worker | None = None
        self._worker_key: tuple | None = None
        self._proposal: list[Segment] | None = None
        self._selected = -1
        self._problems: list[Problem] = []
        self._syncing = False
        self._thumbnail_timer = QTimer(self)
        self._thumbnail_timer.setSingleShot(True)
        self._thumbnail_timer.timeout.connect(self._show_thumbnail)
        self._build()

    # -- construction ---------------------------------------------------------------------------
    def _build(self) -> None:
        self.gesture_combo = QComboBox()
        self.gesture_combo.addItems(GESTURES)   # and the template's combinations: _sync_gestures
        self.gesture_combo.setToolTip("The gesture that P, A and N start a phase of (a "
                                      "combination, a+b, is a CR's pseudo-muscle)")
        self.scope_combo = QComboBox()
        self.scope_combo.setToolTip("Motion energy of the whole face or of one CR")
        self.propose_button = QPushButton("Propose segments")
        self.accept_button = QPushButton("Accept proposal")
        self.discard_button = QPushButton("Discard")
        self.neutral_button = QPushButton("Neutral = playhead")
        self.propose_button.setToolTip("Find the takes in the motion energy and give each to "
                                       "the gesture whose CRs move (a draft until accepted)")
        self.accept_button.setToolTip("Make the proposal the labels (one undo step)")
        self.discard_button.setToolTip("Throw the proposal away; the labels stay as they were")
        self.neutral_button.setToolTip("The frame at the playhead is the neutral face (the "
                                       "motion energy is measured from it)")
        self.energy_bar = QProgressBar()
        self.energy_bar.setRange(0, 1000)
        self.energy_bar.setFormat("motion energy %p%")
        self.energy_bar.setFixedWidth(180)
        self.energy_cancel = QPushButton("Cancel")
        self.energy_cancel.setToolTip("Stop measuring the motion energy")
        self.frame_label = QLabel()

        bar = QHBoxLayout()
        bar.addWidget(QLabel("Gesture"))
        bar.addWidget(self.gesture_combo)
        bar.addWidget(QLabel("Energy"))
        bar.addWidget(self.scope_combo)
        for button in (self.propose_button, self.accept_button, self.discard_button,
                       self.neutral_button):
            bar.addWidget(button)
        bar.addWidget(self.energy_bar)
        bar.addWidget(self.energy_cancel)
        bar.addStretch(1)
        self.phase_legend = PhaseLegend()
        status_row = QHBoxLayout()   # a row of its own, so the page still fits 1280 px
        status_row.addWidget(self.frame_label)
        status_row.addStretch(1)
        status_row.addWidget(self.phase_legend)

        self.timeline = Timeline()
        self.timeline.setMinimumHeight(300)

        layout = QVBoxLayout(self)
        layout.addLayout(bar)
        layout.addLayout(status_row)
        layout.addWidget(self.timeline, 3)
        layout.addLayout(self._build_bottom(), 2)

        self.timeline.segmentEdited.connect(self._on_segment_edited)
        self.timeline.segmentSelected.connect(self._on_segment_selected)
        self.timeline.segmentDeleteRequested.connect(self._on_delete_requested)
        self.timeline.playheadMoved.connect(self._on_playhead_moved)
        self.timeline.segmentPreview.connect(self._on_edge_dragged)
        self.timeline.phaseStartRequested.connect(self._on_phase_start)
        self.timeline.problemClicked.connect(lambda i: self.jump_to_problem(i))
        self.scope_combo.currentIndexChanged.connect(self._show_energy)
        self.propose_button.clicked.connect(self.propose)
        self.accept_button.clicked.connect(self.accept_proposal)
        self.discard_button.clicked.connect(self.discard_proposal)
        self.neutral_button.clicked.connect(self._on_set_neutral)
        self.energy_cancel.clicked.connect(self._cancel_energy)

    def _build_bottom(self) -> QHBoxLayout:
        self.thumbnail = ImageView()
        self.thumbnail.setFixedSize(280, 210)
        self.thumbnail.setInteractive(False)

        self.take_panel = TakePanel()
        self.problems_panel = ProblemsPanel()
        # the panels' controls under the page's names (tests and scripts drive them)
        self.segment_label = self.take_panel.segment_label
        self.all_regions_check = self.take_panel.all_regions_check
        self.region_list = self.take_panel.region_list
        self.delete_button = self.take_panel.delete_button
        self.problem_list = self.problems_panel.problem_list

        bottom = QHBoxLayout()
        bottom.addWidget(self.thumbnail)
        bottom.addWidget(self.take_panel, 1)
        bottom.addWidget(self.problems_panel, 2)

        self.take_panel.every_region_toggled.connect(self._on_all_regions_toggled)
        self.take_panel.regions_checked.connect(self._on_override_toggled)
        self.take_panel.delete_requested.connect(lambda: self._on_delete_requested(self._selected))
        self.problems_panel.problem_clicked.connect(self.jump_to_problem)
        return bottom

    # -- Page interface -------------------------------------------------------------------------
    def set_project(self, project, undo_stack) -> None:
        self._cancel_energy()
        if self._source is not None:
            self._source.close()
        self._source, self._proposal, self._selected = None, None, -1
        self._source_error = ""
        if project is not None:
            try:
                self._source = project.training_source()
                self._n_frames = len(self._source)
            except CoartError as err:
                self._source_error = str(err)
        self.timeline.set_frame_count(max(1, self._frames_from_labels(project)))
        self.timeline.set_playhead(0)
        super().set_project(project, undo_stack)
        self._show_thumbnail()

    def _frames_from_labels(self, project) -> int:
        if self._source is not None:
            return self._n_frames
        labels = getattr(project, "labels", None)
        self._n_frames = 1 + max([s.end for s in labels.segments] if labels else [0])
        return self._n_frames

    def refresh(self) -> None:
        if self.project is None:
            return
        shown_needs = self.needs()
        self._syncing = True
        try:
            self._sync_scopes()
            self._sync_gestures()
            segments = self._segments()
            self.timeline.set_segments(segments)
            self._selected = self._selected if self._selected < len(segments) else -1
            self.timeline.set_selected_index(self._selected)
            self._sync_problems()
            self._sync_selection()
            self._sync_buttons()
        finally:
            self._syncing = False
        self._show_energy()
        self._start_energy_if_needed()
        if self.needs() != shown_needs:   # refreshed late (page hidden): the badge follows
            self.needs_changed.emit()

    def needs(self) -> str | None:
        if self.project is None:
            return None
        if self.project.labels is None:
            return "no labels"
        n = len(self._problems)
        return f"{n} problem{'s' if n > 1 else ''}" if n else None

    def on_activated(self) -> None:
        self._start_energy_if_needed()
        self.timeline.setFocus()

    # -- what is shown --------------------------------------------------------------------------
    def _labels(self) -> Labels | None:
        """The labels being shown: the draft proposal or the project's."""
        if self._proposal is not None:
            neutral = self.project.labels.neutral_frame if self.project.labels else 0
            return Labels(neutral, self._proposal)
        return self.project.labels

    def _segments(self) -> list[Segment]:
        labels = self._labels()
        return labels.segments if labels is not None else []

    def _sync_scopes(self) -> None:
        names = [FACE] + [r.name for r in drawn_regions(self.project.template)]
        if [self.scope_combo.itemText(i) for i in range(self.scope_combo.count())] == names:
            return
        current = self.scope_combo.currentText()
        self.scope_combo.blockSignals(True)
        self.scope_combo.clear()
        self.scope_combo.addItems(names)
        self.scope_combo.setCurrentText(current if current in names else FACE)
        self.scope_combo.blockSignals(False)

    def _sync_gestures(self) -> None:
        """The gesture choice and the timeline rows: the nine and the template's combinations
        (a combination no CR lists any more keeps its row while segments name it)."""
        gestures = list(session_gestures(self.project.template))
        if [self.gesture_combo.itemText(i) for i in range(self.gesture_combo.count())] != gestures:
            current = self.gesture_combo.currentText()
            self.gesture_combo.blockSignals(True)
            self.gesture_combo.clear()
            self.gesture_combo.addItems(gestures)
            self.gesture_combo.setCurrentText(current if current in gestures else gestures[0])
            self.gesture_combo.blockSignals(False)
        named = [s.gesture for s in self._segments() if s.gesture not in gestures]
        if self.timeline.rows() != gestures + list(dict.fromkeys(named)):
            self.timeline.set_rows(gestures)

    def _sync_problems(self) -> None:
        labels = self._labels()
        self._problems = ([] if labels is None else
                          find_problems(labels, self._n_frames, self.project.template,
                                        energies=self._current_energy()))
        self.problems_panel.show_problems(
            [f"frame {problem.frame}: {problem.message}" for problem in self._problems],
            "No labels yet: press P at the start of a take, or Propose segments"
            if labels is None else "No problems")
        self.timeline.set_problems([(p.frame, p.message) for p in self._problems])

    def _sync_selection(self) -> None:
        labels = self._labels()
        segment = labels.segments[self._selected] if labels and self._selected >= 0 else None
        if segment is None:
            self.take_panel.show_take(None)
            return
        self.gesture_combo.setCurrentText(segment.gesture)
        n = segment.end - segment.start + 1
        scope = labels.scope(segment, self.project.template)
        self.take_panel.show_take(
            f"#{self._selected} {segment.gesture} {segment.phase} {segment.start}–{segment.end} "
            f"({n} frames)", [(name, name in scope) for name in self.project.template.names()],
            every=segment.regions is None)

    def _sync_buttons(self) -> None:
        drafting = self._proposal is not None
        self.accept_button.setVisible(drafting)
        self.discard_button.setVisible(drafting)
        self.propose_button.setEnabled(self._current_energy() is not None)
        self._update_frame_label()

    def _update_frame_label(self) -> None:
        labels = self.project.labels if self.project is not None else None
        neutral = labels.neutral_frame if labels is not None else 0
        draft = "  — PROPOSAL (draft)" if self._proposal is not None else ""
        note = f"  — {self._source_error}" if self._source_error else ""
        self.frame_label.setText(f"frame {self.timeline.playhead()} of {self._n_frames}  "
                                 f"(neutral {neutral}){draft}{note}")

    # -- thumbnail ------------------------------------------------------------------------------
    @Slot(int)
    def _on_playhead_moved(self, _frame: int) -> None:
        self._update_frame_label()
        # Coalesce: a fast scrub asks for many frames; only the last one is decoded.
        self._thumbnail_timer.start(0)

    @Slot(int, int, int)
    def _on_edge_dragged(self, _index: int, _start: int, _end: int) -> None:
        """While an edge is dragged the thumbnail shows the frame under it (where the phase
        will begin or end), not the playhead."""
        self._thumbnail_timer.start(0)

    def thumbnail_frame(self) -> int:
        dragged = self.timeline.dragged_edge_frame()
        return self.timeline.playhead() if dragged is None else dragged

    @Slot()
    def _show_thumbnail(self) -> None:
        if self._source is None:
            return
        try:
            self.thumbnail.set_image(self._source.read(self.thumbnail_frame()))
        except CoartError as err:
            self.status_message.emit(str(err))

    # -- motion energy --------------------------------------------------------------------------
    def _energy_key(self) -> tuple | None:
        project = self.project
        if project is None or self._source is None or project.led_reference is None:
            return None
        labels = project.labels
        regions = tuple((r.name, r.polygon.tobytes()) for r in project.template.regions)
        seeds = tuple((f, p.tobytes()) for f, p in sorted(project.led_seeds().items()))
        return (str(project.video_path()), labels.neutral_frame if labels else 0,
                project.led_reference.tobytes(), int(project.settings.get("laplacian_ksize", 3)),
                regions, repr(project.led_params), seeds)

    def _current_energy(self) -> dict[str, np.ndarray] | None:
        return self._energy_cache.get(self._energy_key())

    def _start_energy_if_needed(self) -> None:
        key = self._energy_key()
        if (key is None or key in self._energy_cache or key in self._failed_keys
                or self._worker is not None or not self.isVisible()):
            self._show_energy_bar()
            return
        project = self.project
        self._worker_key = key
        self._worker = Worker(_energy_of_project, project.video_path(), project.template,
                              project.led_reference, registrar_for(project), key[1], key[3])
        self._worker.signals.progress.connect(
            lambda fraction, _text: self.energy_bar.setValue(int(fraction * 1000)))
        self._worker.signals.returned.connect(self._on_energy_done)
        self._worker.signals.errored.connect(self._on_energy_failed)
        self._worker.signals.finished.connect(self._on_energy_finished)
        self.energy_bar.setValue(0)
        self._worker.start()
        self._show_energy_bar()

    def _show_energy_bar(self) -> None:
        running = self._worker is not None
        self.energy_bar.setVisible(running)
        self.energy_cancel.setVisible(running)

    @Slot(object)
    def _on_energy_done(self, energies: dict) -> None:
        # Shown at once: has_energy() and the curve on screen never disagree.
        self._energy_cache[self._worker_key] = energies
        if self.project is not None:
            self._show_energy()
            self._sync_problems()           # the motion check of each take needs the energy
            self._sync_buttons()            # Propose needs it too

    @Slot(object)
    def _on_energy_failed(self, err: BaseException) -> None:
        self._failed_keys.add(self._worker_key)
        self.report_error("Motion energy", err)

    @Slot()
    def _on_energy_finished(self) -> None:
        self._worker = None
        self._show_energy_bar()
        if self.project is not None:
            self._sync_buttons()
            self._start_energy_if_needed()  # the template changed meanwhile

    def _cancel_energy(self) -> None:
        if self._worker is not None:
            self._worker.cancel()
            self._failed_keys.add(self._worker_key)   # cancelled: wait for an explicit retry

    def has_energy(self) -> bool:
        """True when the motion energy of the current project is computed (tests, screenshots)."""
        return self._current_energy() is not None

    def _show_energy(self) -> None:
        energies = self._current_energy()
        scope = self.scope_combo.currentText()
        curve = None if energies is None else energies.get(scope, energies[FACE])
        self.timeline.set_energy(None if curve is None else np.nan_to_num(curve))

    # -- proposal -------------------------------------------------------------------------------
    def propose(self) -> None:
        """Segment the video from its motion energy; a draft until accepted or discarded."""
        energies = self._current_energy()
        if energies is None:
            return
        scope = self.scope_combo.currentText()
        self._proposal = propose_segments(energies, scope if scope in energies else FACE,
                                          template=self.project.template)
        self._selected = -1
        self.status_message.emit(f"Proposed {len(self._proposal)} segments: edit them, then "
                                 f"Accept or Discard")
        self.refresh()
        self.needs_changed.emit()

    def accept_proposal(self) -> None:
        if self._proposal is None:
            return
        labels = Labels(self._labels().neutral_frame, self._proposal)
        self._proposal = None
        self.undo_stack.push(LabelsEditCommand(self.project, labels,
                                               f"Accept {len(labels.segments)} proposed segments"))

    def discard_proposal(self) -> None:
        self._proposal = None
        self.refresh()
        self.needs_changed.emit()

    # -- edits ----------------------------------------------------------------------------------
    def _edit(self, text: str, mutate: Callable[[Labels], int | None]) -> None:
        """Apply `mutate` (which returns the segment to select, or None) to the draft proposal,
        or to a copy of the project's labels pushed as one command."""
        if self._proposal is not None:
            draft = self._labels()
            selected = mutate(draft)
            self._proposal = draft.segments
            self._selected = self._selected if selected is None else selected
            self.refresh()
            self.needs_changed.emit()
            return
        labels = copy_labels(self.project.labels) or Labels(0, [])
        selected = mutate(labels)
        if selected is not None:
            self._selected = selected
        self.undo_stack.push(LabelsEditCommand(self.project, labels, text))
        self.refresh()   # an obsolete command changes nothing, but the widget moved: put it back

    @Slot(int, object, object)
    def _on_segment_edited(self, index: int, _old, new) -> None:
        if self._syncing:
            return

        def set_span(labels: Labels) -> int:
            labels.segments[index].start, labels.segments[index].end = int(new[0]), int(new[1])
            return index
        segment = self._segments()[index]
        self._edit(f"{segment.gesture} {segment.phase} → {new[0]}–{new[1]}", set_span)

    @Slot(str, int)
    def _on_phase_start(self, phase: str, frame: int) -> None:
        gesture = self.gesture_combo.currentText()
        self._edit(f"Start {gesture} {phase} at frame {frame}",
                   lambda labels: start_phase(labels.segments, gesture, phase, frame,
                                              self._n_frames))

    @Slot(int)
    def _on_delete_requested(self, index: int) -> None:
        segments = self._segments()
        if not 0 <= index < len(segments):
            return
        removed = segments[index]

        def delete(labels: Labels) -> int:
            labels.segments.pop(index)
            return -1
        self._edit(f"Delete {removed.gesture} {removed.phase} {removed.start}–{removed.end}",
                   delete)

    @Slot()
    def _on_set_neutral(self) -> None:
        frame = self.timeline.playhead()
        labels = copy_labels(self.project.labels) or Labels(frame, [])
        labels.neutral_frame = frame
        self.undo_stack.push(LabelsEditCommand(self.project, labels, f"Neutral frame {frame}"))

    @Slot(bool)
    def _on_all_regions_toggled(self, every: bool) -> None:
        if self._syncing or self._selected < 0:
            return
        labels = self._labels()
        scope = tuple(n for n in self.project.template.names()
                      if n in labels.scope(labels.segments[self._selected], self.project.template))
        self._set_take_regions(None if every else scope)

    def _on_override_toggled(self, checked: tuple) -> None:
        if self._syncing or self._selected < 0:
            return
        self._set_take_regions(tuple(checked))

    def _set_take_regions(self, regions: tuple[str, ...] | None) -> None:
        """The per-CR override of the selected segment's whole take (P, A and N together, so
        they stay one take)."""
        index = self._selected

        def set_regions(labels: Labels) -> int:
            for i in take_of(labels, index):
                labels.segments[i].regions = regions
            return index
        what = "every CR of the gesture" if regions is None else ", ".join(regions) or "no CR"
        self._edit(f"Take holds for {what}", set_regions)

    # -- navigation -----------------------------------------------------------------------------
    @Slot(int)
    def _on_segment_selected(self, index: int) -> None:
        if self._syncing:
            return
        self._selected = index
        self._syncing = True
        try:
            self._sync_selection()
        finally:
            self._syncing = False

    def jump_to_problem(self, row: int) -> None:
        if not 0 <= row < len(self._problems):
            return
        problem = self._problems[row]
        self.timeline.set_playhead(problem.frame)
        self._on_playhead_moved(problem.frame)
        if problem.segment is not None:
            self.timeline.set_selected_index(problem.segment)
        self.timeline.setFocus()


def _energy_of_project(video, template, led_reference, registrar, neutral_frame, ksize, *,
                       progress=None, cancel=None) -> dict[str, np.ndarray]:
    """motion_energy on a frame source of its own (the worker must not share the page's)."""
    from model.frames import open_source
    source = open_source(video, working_size=tuple(template.frame_size))
    try:
        return motion_energy(source, template, led_reference, registrar, neutral_frame, ksize,
                             progress=progress, cancel=cancel)
    finally:
        source.close()
