"""Capture page: look at the session video (or any video, image folder or camera) through the
project's registration, choose the registration method, fix the LED detection, and record a
guided calibration session. The panels are widgets (widgets/source_bar, registration_panel,
led_params_panel, calibration_panel); this module wires them to the project.

- Source: the project's session video by default; "Open video…", "Open folder…" or a camera
  index show another source through the same model.frames interface.
- Transport: play/pause (Space), step (←/→; a focused slider or spin box keeps its arrows),
  scrub; the overlay marks the four reference points (the LEDs, or the face's points when
  markerless) with the frame's status, and the readout gives the status and, markerless, the
  confidence.
- Tracking strip under the scrubber: the status of every frame, violet below where the
  confidence is low, from registering the whole source in a background worker (cancellable;
  redone when the method, the LED parameters or the seeds change).
- Registration method (LEDs / markerless): one undoable SetRegistrationCommand
  (``Project.set_registration``: the trained models go). Markerless has no LED panel.
- Seeding: "Seed LEDs" then click the four LEDs (TL, TR, BL, BR); on the session video this is
  one undoable SeedLedsCommand (the seed; on the neutral frame also the LED reference).
- LED parameters: automatic or fixed threshold, blob area range; each change is one command
  (one slider drag = one command) and the current frame is re-detected at once, optionally
  with the pixels above the threshold painted over it.
- Calibration session (camera sources): large prompts with a countdown, one frame recorded per
  tick of a QTimer; at the end the recording becomes the session video with segments proposed
  from the prompt timing (one undoable RecordCalibrationCommand).
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import Qt, QTimer, Slot
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (QAbstractSlider, QAbstractSpinBox, QApplication, QHBoxLayout,
                               QLabel, QVBoxLayout, QWidget)

from app.commands import new_interaction_key
from app.pages.base import Page
from app.pages.capture_commands import (RecordCalibrationCommand, SeedLedsCommand,
                                        SetRegistrationCommand, led_params_command,
                                        neutral_frame, project_seeds)
from app.pages.capture_session import CalibrationRun, track_source, write_recording
from app.workers import Worker, while_alive
from model.calibration import (COUNTDOWN_SECONDS, Prompt, bright_blobs, calibration_script,
                               display_threshold, proposed_labels, session_gestures)
from model.errors import CoartError
from model.frames import FrameSource, open_source
from model.leds import LedParams, reference_from_clicks
from model.registration import (DEFAULT_METHOD, LOST, STATUSES, FrameRegistration, LedRegistrar,
                                Registrar, Track, method_reference, registrar_for)
from widgets.calibration_panel import CalibrationPanel
from widgets.calibration_prompt import CalibrationPrompt
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.led_params_panel import LedParamsPanel
from widgets.registration_panel import RegistrationPanel
from widgets.source_bar import SourceBar
from widgets.video_transport import VideoTransport

RETRACK_DELAY_MS = 400    # after the last parameter change, before tracking the video again
MASK_COLORMAP = "viridis"
METHOD_NAMES = {"leds": "LEDs", "markerless": "markerless"}   # in the readout and undo text


class CapturePage(Page):
    title = "Capture"
    aspects = frozenset({"video", "leds", "labels", "settings"})

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.source: FrameSource | None = None
        self.source_spec: Any = None        # what open_source was given (re-opened by workers)
        self.showing_project_video = False
        self._project_video: Path | None = None
        self.frame_index = 0
        self.frame: np.ndarray | None = None
        self.track: Track | None = None
        self._live: Registrar = LedRegistrar()
        self._live_index: int | None = None
        self._view_seeds: dict[int, np.ndarray] = {}   # seeds on a source that is not the project's
        self._track_worker: Worker | None = None
        self._track_generation = 0
        self._shown_params: tuple | None = None   # method, LED parameters and seeds the strip is for
        self.session: CalibrationRun | None = None
        self._session_fps = 30.0
        self._build()

    # ---- construction ------------------------------------------------------------------------
    def _build(self) -> None:
        self.view = ImageView()
        self.view.setMinimumSize(400, 300)
        self.overlay = LedOverlay(self.view)
        self.overlay.seedPoints.connect(self._on_seed_points)
        self.overlay.seedingChanged.connect(self._on_seeding_changed)

        self.prompt = CalibrationPrompt()
        # New Project when the neutral frame's LEDs were not found: what to click.
        self.leds_prompt = QLabel()
        self.leds_prompt.setObjectName("ledsPrompt")
        self.leds_prompt.setWordWrap(True)
        self.leds_prompt.setStyleSheet("font-size: 13pt; font-weight: bold; padding: 6px; "
                                       "background: #fff3c4; color: #5a4500;")
        self.leds_prompt.hide()

        self.source_bar = SourceBar()
        self.source_bar.project_video_requested.connect(self.show_project_video)
        self.source_bar.path_chosen.connect(self.open_frames)
        self.source_bar.camera_requested.connect(self.open_frames)
        self.source_label = self.source_bar.source_label

        self.transport = VideoTransport()
        self.transport.frame_requested.connect(self.show_frame)
        self.transport.play_toggled.connect(self._on_play_toggled)
        self.play_timer = QTimer(self)
        self.play_timer.timeout.connect(self._on_play_tick)

        centre = QVBoxLayout()
        centre.addWidget(self.source_bar)
        centre.addWidget(self.leds_prompt)
        centre.addWidget(self.prompt)
        centre.addWidget(self.view, 1)
        centre.addWidget(self.transport)

        self.registration_panel = RegistrationPanel()
        self.registration_panel.method_chosen.connect(self.choose_registration)
        self.registration_panel.track_requested.connect(self.start_tracking)
        self.registration_panel.cancel_requested.connect(self.cancel_tracking)
        self.led_panel = LedParamsPanel()
        self.led_panel.params_edited.connect(self._push_params)
        self.led_panel.mask_toggled.connect(lambda _on: self._draw_frame())
        self.led_panel.seed_requested.connect(self.overlay.start_seeding)
        self.session_panel = CalibrationPanel()
        self.session_panel.start_requested.connect(self.start_session)
        self.session_panel.stop_requested.connect(self.stop_session)
        self._alias_panel_controls()

        side = QVBoxLayout()
        side.addWidget(self.registration_panel)
        side.addWidget(self.led_panel)
        side.addWidget(self.session_panel)
        side.addStretch(1)
        side_widget = QWidget()
        side_widget.setLayout(side)
        side_widget.setFixedWidth(310)

        layout = QHBoxLayout(self)
        layout.addLayout(centre, 1)
        layout.addWidget(side_widget)
        self.view.setToolTip("The frame with its registration: drag to pan, wheel to zoom")

        for key, action in ((Qt.Key.Key_Space, self.play_button.toggle),
                            (Qt.Key.Key_Left, lambda: self._arrow(-1)),
                            (Qt.Key.Key_Right, lambda: self._arrow(1))):
            shortcut = QShortcut(QKeySequence(key), self)
            shortcut.setContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            shortcut.activated.connect(action)
        self.retrack_timer = QTimer(self)
        self.retrack_timer.setSingleShot(True)
        self.retrack_timer.setInterval(RETRACK_DELAY_MS)
        self.retrack_timer.timeout.connect(self._retrack_if_visible)

    def _alias_panel_controls(self) -> None:
        """The panels' controls under the page's names (tests and scripts drive them)."""
        for panel, names in (
                (self.prompt, ("prompt_label", "countdown_label")),
                (self.transport, ("play_button", "back_button", "forward_button", "scrubber",
                                  "frame_label", "strip")),
                (self.registration_panel, ("method_combo", "readout", "track_button",
                                           "track_cancel", "track_progress", "track_summary")),
                (self.led_panel, ("auto_threshold", "threshold_slider", "area_min_slider",
                                  "area_max_slider", "threshold_value", "area_value",
                                  "show_mask", "seed_button", "feedback_label")),
                (self.session_panel, ("reps_spin", "session_button", "session_stop",
                                      "session_note"))):
            for name in names:
                setattr(self, name, getattr(panel, name))

    def _arrow(self, direction: int) -> None:
        """←/→ step the video, except that a focused slider or spin box (the threshold, the
        LED sizes, the takes) moves its own value, as arrows do everywhere else."""
        focus = QApplication.focusWidget()
        if isinstance(focus, QAbstractSlider) and focus is not self.scrubber:
            focus.triggerAction(QAbstractSlider.SliderAction.SliderSingleStepAdd if direction > 0
                                else QAbstractSlider.SliderAction.SliderSingleStepSub)
        elif isinstance(focus, QAbstractSpinBox):
            focus.stepBy(direction)
        else:
            self.step(direction)

    def method(self) -> str:
        """The project's registration method (model.registration.METHODS)."""
        if self.project is None:
            return DEFAULT_METHOD
        return self.project.settings.get("registration", DEFAULT_METHOD)

    # ---- sources -----------------------------------------------------------------------------
    def _working_size(self) -> tuple[int, int]:
        return tuple(self.project.template.frame_size) if self.project is not None else (320, 240)

    def open_frames(self, spec: Any, *, project_video: bool = False) -> bool:
        """Show a video / image folder path, a camera index or a FrameSource; False on error."""
        try:
            source = open_source(spec, working_size=self._working_size())
        except CoartError as err:
            self.report_error("Cannot open the source", err)
            return False
        self._close_source()
        self.source, self.source_spec = source, spec
        self.showing_project_video = project_video
        self.source_bar.set_source_text(("session video: " if project_video else "") + source.name)
        live = source.count is None
        self.transport.set_frame_count(0 if live else len(source), live)
        self.registration_panel.set_tracking(False, not live)
        self.track = None
        self.registration_panel.set_summary("live source: tracked frame by frame" if live
                                            else "not tracked yet")
        self.session_panel.set_live(live, self.project is not None)
        self._live_index = None
        self._view_seeds = {}
        self.frame_index = 0
        self.show_frame(0)
        self.needs_changed.emit()
        self._auto_track()
        return True

    def _close_source(self) -> None:
        self.play_button.setChecked(False)
        self.cancel_tracking()
        if self.session is not None:
            self.session.timer.stop()
            self.session = None
        if self.source is not None:
            self.source.close()
        self.source = None

    def show_project_video(self) -> bool:
        if self.project is None:
            return False
        try:
            path = self.project.video_path()
        except CoartError as err:
            self.report_error("No session video", err)
            return False
        self._project_video = Path(path)
        return self.open_frames(str(path), project_video=True)

    def is_live(self) -> bool:
        return self.source is not None and self.source.count is None

    # ---- frames and LEDs ---------------------------------------------------------------------
    def frame_count(self) -> int:
        return 0 if self.source is None or self.is_live() else len(self.source)

    @Slot(int)
    def show_frame(self, index: int) -> None:
        if self.source is None:
            return
        try:
            self.frame = self.source.read(index)
        except CoartError as err:
            self.play_button.setChecked(False)
            self.report_error("Cannot read the frame", err)
            return
        self.frame_index = index
        self._draw_frame()

    def step(self, delta: int) -> None:
        if not self.is_live():
            self.transport.step(delta)

    def _seed_at(self, index: int) -> np.ndarray | None:
        if not self.showing_project_video or self.project is None:
            return self._view_seeds.get(index)
        return self.project.led_seeds().get(index)

    def _registration_now(self) -> FrameRegistration:
        """The current frame's registration: from the whole-video tracking when done, else
        from the live registrar (sequential when playing, a fresh start after a jump)."""
        if self.track is not None and not self.is_live():
            return self.track[self.frame_index]
        restart = self._live_index is None or (not self.is_live()
                                               and self.frame_index != self._live_index + 1)
        seeded = self._seed_at(self.frame_index) is not None
        try:
            if restart or seeded:
                self._live = self._registrar()   # the project's seeds on its video
            result = self._live.update(self.frame, self.frame_index)
            if result.points is None and seeded and self.method() == "leds":
                # a stored seed no blob fits (parameters changed): detect afresh
                self._live = LedRegistrar(self._params())
                result = self._live.update(self.frame, self.frame_index)
        except CoartError as err:   # e.g. the markerless reference cannot be built
            self.status_message.emit(f"Registration: {err}")
            self._live_index = None
            return LOST
        self._live_index = self.frame_index
        return result

    def _draw_frame(self) -> None:
        if self.frame is None:
            return
        registration = self._registration_now()
        self.view.set_image(self.frame)
        self.overlay.set_leds(registration.points, registration.status)
        self._show_readout(registration)
        if self.method() == "leds":
            self._show_led_feedback(registration.points is not None)
        else:
            self.view.clear_overlay()
        total = "live" if self.is_live() else f"{self.frame_count()}"
        self.transport.show_frame_text(f"frame {self.frame_index + 1} / {total} · "
                                       f"{registration.status}",
                                       None if self.is_live() else self.frame_index)

    def _show_readout(self, registration: FrameRegistration) -> None:
        """Status and, markerless, the confidence (share of inliers, less with the residual);
        the LED tracker gives a status only."""
        method = self.method()
        confidence = registration.confidence if method == "markerless" else None
        self.readout.show_registration(registration.status, confidence, METHOD_NAMES[method])

    def _show_led_feedback(self, found: bool) -> None:
        params = self._params()
        threshold = display_threshold(self.frame, params)
        if threshold is None:
            self.led_panel.show_feedback("This frame has no bright spots at all.")
            self.view.clear_overlay()
            return
        mask, blobs, in_range = bright_blobs(self.frame, threshold, params)
        kind = "automatic, first try" if params.threshold is None else "fixed"
        self.led_panel.show_feedback(
            f"Threshold {threshold} ({kind}): {blobs} bright blob{'s' * (blobs != 1)}, "
            f"{in_range} within the LED size range. "
            + ("LEDs found." if found else "LEDs NOT found: adjust or seed."))
        if self.show_mask.isChecked():
            self.view.set_overlay(mask.astype(np.float32), colormap=MASK_COLORMAP,
                                 levels=(0.0, 1.0), opacity=0.6)
        else:
            self.view.clear_overlay()

    def _params(self) -> LedParams:
        return self.project.led_params if self.project is not None else LedParams()

    # ---- playback ------------------------------------------------------------------------------
    @Slot(bool)
    def _on_play_toggled(self, playing: bool) -> None:
        if playing and self.source is not None:
            self.play_timer.start(max(1, round(1000 / (self.source.fps or 30.0))))
        else:
            self.play_timer.stop()

    @Slot()
    def _on_play_tick(self) -> None:
        if self.is_live():
            self.show_frame(0)
        elif self.transport.at_end():
            self.play_button.setChecked(False)
        else:
            self.step(1)

    # ---- seeding -------------------------------------------------------------------------------
    @Slot(bool)
    def _on_seeding_changed(self, seeding: bool) -> None:
        self.led_panel.set_seeding(seeding)
        if seeding:
            self.play_button.setChecked(False)

    @Slot(object)
    def _on_seed_points(self, clicks: np.ndarray) -> None:
        if self.frame is None:
            return
        try:
            # Each click snaps to its LED; one with no blob near it (hidden) stays as clicked.
            points, found = reference_from_clicks(self.frame, clicks, self._params())
        except CoartError as err:
            self.report_error("Seeding failed", err)
            self._draw_frame()
            return
        if not found.any():
            self.report_error("Seeding failed", CoartError(
                "no bright blob near any of the four clicks: click on the LEDs themselves"))
            self._draw_frame()
            return
        if self.showing_project_video and self.undo_stack is not None:
            try:
                self.project.checked_seed(self.frame_index, points)  # the model's rule
            except CoartError as err:
                self.report_error("Seeding failed", err)
                self._draw_frame()
                return
            if self.frame_index == neutral_frame(self.project):
                self.leds_prompt.hide()
            self.undo_stack.push(SeedLedsCommand(self.project, self.frame_index, points))
        else:  # another video or a camera: only this view's tracker starts from the seed
            self._view_seeds[self.frame_index] = points
            self._live_index = None
            self._draw_frame()

    # ---- LED parameters ------------------------------------------------------------------------
    def _push_params(self, new: LedParams, text: str, merge_key=None) -> None:
        """The LED panel asks for `new` (one slider drag shares `merge_key`: one undo step)."""
        if self.project is None or self.undo_stack is None or new == self.project.led_params:
            return
        try:
            new.validate()
        except CoartError as err:
            self.status_message.emit(str(err))
            self.refresh()
            return
        key = merge_key or new_interaction_key("led_params")
        self.undo_stack.push(led_params_command(self.project, new, text, key))

    def _show_params(self) -> None:
        params = self._params()
        frame_threshold = None if self.frame is None else display_threshold(self.frame, params)
        self.led_panel.show_params(params, frame_threshold)

    # ---- registration method -------------------------------------------------------------------
    def choose_registration(self, method: str) -> None:
        """The technician picked `method`: one undoable step (Project.set_registration drops
        the trained models), or one message when the neutral frame cannot give its reference."""
        if self.project is None or self.undo_stack is None or method == self.method():
            self._show_method()
            return
        try:
            reference = method_reference(self.project, method)
        except CoartError as err:
            self._show_method()
            self.report_error(f"Cannot register with {METHOD_NAMES[method]}", err)
            return
        models = len(self.project.models)
        self.undo_stack.push(SetRegistrationCommand(self.project, method, reference,
                                                    METHOD_NAMES[method]))
        if models:
            self.status_message.emit(f"Registration: {METHOD_NAMES[method]}; the {models} trained "
                                     f"model{'s' * (models != 1)} were dropped (Ctrl+Z brings "
                                     "them back)")

    def _show_method(self) -> None:
        method = self.method()
        self.registration_panel.show_method(method)
        self.overlay.set_method(method)   # LEDs numbered 1..4, or the face box's corners
        self.led_panel.setVisible(method == "leds")   # markerless: no LEDs, nothing to seed
        if method != "leds":
            self.overlay.cancel_seeding()
            self.leds_prompt.hide()

    # ---- whole-video tracking ------------------------------------------------------------------
    def _registrar(self) -> Registrar:
        """The project's registration (its seeds) on its video; this view's seeds elsewhere."""
        if self.showing_project_video:
            return registrar_for(self.project)
        if self.method() == "markerless":   # another video of the actor, to the neutral face
            return registrar_for(self.project, seeds=False)
        return LedRegistrar(self._params(), dict(self._view_seeds))

    def start_tracking(self) -> None:
        if self.source is None or self.is_live():
            return
        self.cancel_tracking()
        self.retrack_timer.stop()
        self._track_generation += 1
        generation = self._track_generation
        spec = self.source_spec if isinstance(self.source_spec, (str, Path)) else self.source
        try:
            registrar = self._registrar()
        except CoartError as err:
            self.registration_panel.set_summary("cannot track")
            self.report_error("Registration", err)
            return
        worker = Worker(track_source, spec, self._working_size(), registrar)
        worker.signals.progress.connect(while_alive(
                self, lambda f, _t: self.registration_panel.set_progress(f)))
        worker.signals.returned.connect(while_alive(
                self, lambda result: self._on_tracked(result, generation)))
        worker.signals.errored.connect(while_alive(
                self, lambda err: self._on_track_failed(err, generation)))
        worker.signals.finished.connect(while_alive(self, lambda: self._on_track_finished(worker)))
        self._track_worker = worker
        self.registration_panel.set_tracking(True, True)
        self.registration_panel.set_summary("tracking…")
        self.registration_panel.set_progress(0.0)
        worker.start()

    def cancel_tracking(self) -> None:
        """Stop the running tracking (its result, if it still comes, is ignored)."""
        if self._track_worker is not None:
            self._track_worker.cancel()
            self._track_generation += 1
            self._track_worker = None
            self.registration_panel.set_summary("tracking cancelled")
        self.registration_panel.set_tracking(False, self.source is not None and not self.is_live())

    def _on_tracked(self, result: Track, generation: int) -> None:
        if generation != self._track_generation:
            return
        self.track = result
        markerless = self.method() == "markerless"
        self.strip.set_track(result.statuses, result.confidence if markerless else None)
        counts = {s: result.statuses.count(s) for s in STATUSES}
        summary = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
        low = len(self.strip.low_confidence_frames())
        if low:
            summary += f"; {low} with a low confidence (< {self.strip.low_confidence:.2f})"
        self.registration_panel.set_summary(summary)
        self.registration_panel.set_progress(1.0)
        self._draw_frame()
        self.needs_changed.emit()

    def _on_track_failed(self, err: BaseException, generation: int) -> None:
        if generation == self._track_generation:
            self.registration_panel.set_summary("tracking failed")
            self.report_error("Tracking failed", err)

    def _on_track_finished(self, worker: Worker) -> None:
        if self._track_worker is worker:
            self._track_worker = None
            self.registration_panel.set_tracking(False, self.source is not None
                                                 and not self.is_live())

    def _invalidate_tracking(self) -> None:
        """Parameters or seeds changed: the strip no longer says what tracking would find."""
        self.cancel_tracking()
        if self.track is not None:
            self.track = None
            self.strip.set_frame_count(self.frame_count())
            self.registration_panel.set_summary("registration changed: tracking again…")
            self.retrack_timer.start()
        self._live_index = None

    def _retrack_if_visible(self) -> None:
        self.registration_panel.set_summary("not tracked yet")
        self._auto_track()

    # ---- guided calibration session ------------------------------------------------------------
    def start_session(self, *, interval_ms: int | None = None,
                      gestures: tuple[str, ...] | None = None,
                      step_seconds: dict[str, float] | None = None,
                      countdown_seconds: float = COUNTDOWN_SECONDS) -> None:
        """Record from the open camera. `interval_ms` (default one frame period), `gestures`,
        `step_seconds` and `countdown_seconds` shorten the session for rehearsals and tests."""
        if not self.is_live() or self.project is None:
            self.report_error("Calibration session", CoartError(
                "open a camera first: the session records the actor live"))
            return
        self.play_button.setChecked(False)
        fps = self.source.fps or 30.0
        extra = {"gestures": session_gestures(self.project.template) if gestures is None else gestures}
        script = calibration_script(fps, self.session_panel.takes_per_gesture(),
                                    step_seconds=step_seconds,
                                    countdown_seconds=countdown_seconds, **extra)
        self._session_fps = fps
        self.session = CalibrationRun(self.source, script, interval_ms or round(1000 / fps), self)
        self.session.prompt_changed.connect(self._on_prompt)
        self.session.finished.connect(self._on_session_finished)
        self.session_panel.set_running(True)
        self._on_prompt(script[0], script[0].length)
        self.session.start()

    def stop_session(self) -> None:
        if self.session is not None:
            self.session.stop()

    @Slot(object, int)
    def _on_prompt(self, prompt: Prompt, frames_left: int) -> None:
        self.prompt.show_prompt(prompt, frames_left / self._session_fps)
        if self.session is not None and self.session.frames:
            self.frame = self.session.frames[-1]
            self._draw_frame()

    @Slot(object)
    def _on_session_finished(self, frames: np.ndarray) -> None:
        script = self.session.script
        self.session = None
        self.session_panel.set_running(False, self.is_live())
        self.prompt.hide()
        labels = proposed_labels(script, len(frames))
        if not labels.segments:
            self.session_panel.set_note("Session stopped before the first take: nothing recorded.")
            return
        self.session_panel.set_note(f"Saving {len(frames)} recorded frames…")
        folder = Path(tempfile.mkdtemp(prefix="coart-calibration-"))
        worker = Worker(write_recording, frames, self._session_fps, folder, self._params(),
                        labels.neutral_frame, callbacks=False)
        worker.signals.returned.connect(while_alive(
                self, lambda result: self._on_recording_saved(result, labels)))
        worker.signals.errored.connect(while_alive(
                self, lambda err: self.report_error("Cannot save the recording", err)))
        worker.start()

    def _on_recording_saved(self, result: tuple[Path, np.ndarray | None], labels) -> None:
        path, leds = result
        if self.project is None or self.undo_stack is None:
            return
        self.undo_stack.push(RecordCalibrationCommand(self.project, path, labels, leds))
        self.session_panel.set_note(f"Recorded {len(labels.segments)} proposed segments; check "
                                    "them on the Labels page." + (
                                        "" if leds is not None else
                                        " Seed the LEDs of the neutral frame."))
        self.show_project_video()

    def ask_for_leds(self) -> None:
        """The neutral frame's LEDs were not found: show that frame and wait for four clicks."""
        if self.project is None:
            return
        neutral = neutral_frame(self.project)
        if self.source is not None and self.showing_project_video:
            self.scrubber.setValue(neutral)
        self.leds_prompt.setText(
            f"The LEDs were not found on the neutral frame ({neutral}). Click the four LEDs: "
            "top-left, top-right, bottom-left, bottom-right (a hidden one where it should be).")
        self.leds_prompt.show()
        self.overlay.start_seeding()

    # ---- Page interface ------------------------------------------------------------------------
    def set_project(self, project: Any, undo_stack) -> None:
        self.leds_prompt.hide()
        self._close_source()
        self._project_video = None
        self.track = None
        super().set_project(project, undo_stack)
        try:
            project.check_led_seeds()
        except CoartError as err:   # a damaged seed is skipped by tracking; say so once
            self.report_error("Stored LED seeds", err)

    def refresh_for(self, aspects: frozenset) -> None:
        # A setting that is not the registration's (e.g. the puppet's) changes nothing shown
        # here: skip redrawing the frame (a trivial edit must stay cheap on this page).
        if self.project is not None and aspects <= {"settings"}:
            self._show_method()
            self._show_params()
            if not self._registration_changed():
                return
        self.refresh()

    def _registration_changed(self) -> bool:
        """Whether the method, LED parameters, seeds or reference differ from those the frame
        and the tracking strip were made with (then the tracking is invalidated)."""
        params_key = (self.method(), self._params(), repr(project_seeds(self.project)),
                      None if self.project.led_reference is None
                      else self.project.led_reference.tobytes())
        if self._shown_params == params_key:
            return False
        self._shown_params = params_key
        self._invalidate_tracking()
        return True

    def refresh(self) -> None:
        if self.project is None:
            return
        self._show_method()
        self._show_params()
        self._registration_changed()
        follow = self.source is None or self.showing_project_video
        try:
            video = Path(self.project.video_path())
        except CoartError:
            video = None
        if follow and video is not None and video != self._project_video:
            self.show_project_video()   # a new project, or a recording (or its undo)
        elif follow and video is None:
            self._close_source()
            self.source_bar.set_source_text("the project has no session video")
        else:
            self._draw_frame()

    def needs(self) -> str | None:
        if self.project is None:
            return None
        try:
            self.project.video_path()
        except CoartError:
            return "no video"
        if self.project.led_reference is None:
            return "LED reference missing" if self.method() == "leds" else "face reference missing"
        if self.track is not None and self.showing_project_video and self.track.lost():
            n = self.track.lost()
            return f"{n} frame{'s' * (n != 1)} lost"
        return None

    def showEvent(self, event) -> None:
        super().showEvent(event)
        self._auto_track()

    def _auto_track(self) -> None:
        """Track the whole source as soon as it is on screen, so the strip and needs() tell."""
        if (self.isVisible() and self.source is not None and self.track is None
                and self._track_worker is None and not self.is_live()):
            self.start_tracking()
