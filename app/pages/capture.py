"""Capture page: look at the session video (or any video, image folder or camera) through the LED
tracker, fix the LED detection, and record a guided calibration session.

- Source: the project's session video by default; "Open video…", "Open folder…" or a camera
  index show another source through the same model.frames interface.
- Transport: play/pause (Space), step (←/→), scrub; the LED overlay marks the four LEDs with
  their order and the frame's tracking status.
- Status strip under the scrubber: the status of every frame, from tracking the whole source in
  a background worker (cancellable; redone when the LED parameters or seeds change).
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

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import Qt, QTimer, Slot
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (QCheckBox, QFileDialog, QFormLayout, QGroupBox, QHBoxLayout,
                               QLabel, QProgressBar, QPushButton, QSizePolicy, QSlider, QSpinBox,
                               QVBoxLayout, QWidget)

from app.commands import new_interaction_key
from app.pages.base import Page
from app.pages.capture_commands import (RecordCalibrationCommand, SeedLedsCommand,
                                        led_params_command, neutral_frame, project_seeds)
from app.pages.capture_session import CalibrationRun, track_source, write_recording
from app.workers import Worker
from model.calibration import (COUNTDOWN_SECONDS, Prompt, bright_blobs, calibration_script,
                               display_threshold, proposed_labels, session_gestures)
from model.errors import CoartError
from model.frames import FrameSource, open_source
from model.leds import LedParams, reference_from_clicks
from model.registration import (STATUSES, LedRegistrar, Registrar, Track, registrar_for)
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.status_strip import StatusStrip

VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"
AREA_STEP = 1e-4          # area sliders move in steps of 0.01 % of the image
AREA_MIN_RANGE = (1, 100)     # 0.01 % .. 1 %
AREA_MAX_RANGE = (10, 400)    # 0.1 % .. 4 %
RETRACK_DELAY_MS = 400    # after the last parameter change, before tracking the video again
MASK_COLORMAP = "viridis"


def slider(lo: int, hi: int) -> QSlider:
    s = QSlider(Qt.Orientation.Horizontal)
    s.setRange(lo, hi)
    return s


class CapturePage(Page):
    title = "Capture"
    aspects = frozenset({"video", "leds", "labels"})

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
        self._drag_key: tuple | None = None
        self._updating = False
        self._shown_params: tuple | None = None   # LED parameters and seeds the strip is for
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

        self.prompt_label = QLabel()
        self.prompt_label.setObjectName("capturePrompt")
        self.prompt_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.prompt_label.setWordWrap(True)
        self.prompt_label.setStyleSheet("font-size: 26pt; font-weight: bold; padding: 6px;")
        self.countdown_label = QLabel()
        self.countdown_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.countdown_label.setStyleSheet("font-size: 20pt;")
        # New Project when the neutral frame's LEDs were not found: what to click.
        self.leds_prompt = QLabel()
        self.leds_prompt.setObjectName("ledsPrompt")
        self.leds_prompt.setWordWrap(True)
        self.leds_prompt.setStyleSheet("font-size: 13pt; font-weight: bold; padding: 6px; "
                                       "background: #fff3c4; color: #5a4500;")
        for w in (self.prompt_label, self.countdown_label, self.leds_prompt):
            w.hide()

        self.play_button = QPushButton("Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play_toggled)
        self.back_button = QPushButton("◀")
        self.back_button.clicked.connect(lambda: self.step(-1))
        self.forward_button = QPushButton("▶")
        self.forward_button.clicked.connect(lambda: self.step(1))
        self.scrubber = slider(0, 0)
        self.scrubber.valueChanged.connect(self.show_frame)
        self.frame_label = QLabel()
        self.frame_label.setMinimumWidth(150)
        self.strip = StatusStrip()
        self.strip.frameClicked.connect(self.scrubber.setValue)
        self.play_timer = QTimer(self)
        self.play_timer.timeout.connect(self._on_play_tick)

        transport = QHBoxLayout()
        for w in (self.back_button, self.play_button, self.forward_button):
            transport.addWidget(w)
        transport.addWidget(self.scrubber, 1)
        transport.addWidget(self.frame_label)

        centre = QVBoxLayout()
        centre.addWidget(self._source_bar())
        centre.addWidget(self.leds_prompt)
        centre.addWidget(self.prompt_label)
        centre.addWidget(self.countdown_label)
        centre.addWidget(self.view, 1)
        centre.addLayout(transport)
        centre.addWidget(self.strip)

        side = QVBoxLayout()
        side.addWidget(self._led_box())
        side.addWidget(self._tracking_box())
        side.addWidget(self._session_box())
        side.addStretch(1)
        side_widget = QWidget()
        side_widget.setLayout(side)
        side_widget.setFixedWidth(310)

        layout = QHBoxLayout(self)
        layout.addLayout(centre, 1)
        layout.addWidget(side_widget)
        self._set_tooltips()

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

    TOOLTIPS = {
        "play_button": "Play / pause the video (Space)",
        "back_button": "Previous frame (←)",
        "forward_button": "Next frame (→)",
        "scrubber": "Scrub the video; the strip below shows each frame's tracking (←/→ step)",
        "open_video_button": "Look at another video file (the project's video is unchanged)",
        "open_folder_button": "Look at a folder of numbered frames",
        "camera_button": "Show a live camera (to record a guided session)",
        "auto_threshold": "Find the LEDs with a ladder of automatic thresholds; untick to "
                          "fix one with the slider",
        "threshold_slider": "Fixed binarisation level 0–254 (←/→ with the slider focused)",
        "area_min_slider": "Smallest blob that counts as an LED (share of the image)",
        "area_max_slider": "Largest blob that counts as an LED (share of the image)",
        "show_mask": "Paint the pixels above the threshold over the frame",
        "seed_button": "Click the four LEDs TL, TR, BL, BR on this frame (a hidden one where "
                       "it should be)",
        "track_button": "Track the LEDs through the whole video in the background",
        "track_cancel": "Stop tracking (what is tracked so far is kept)",
        "reps_spin": "How many times the guided session asks for each gesture",
        "session_button": "Record the guided calibration session from the camera",
        "session_stop": "Stop the guided session",
    }

    def _set_tooltips(self) -> None:
        for name, tip in self.TOOLTIPS.items():
            widget = getattr(self, name, None)
            if widget is not None and not widget.toolTip():
                widget.setToolTip(tip)

    def _arrow(self, direction: int) -> None:
        """←/→ step the video, except that a focused slider or spin box (the threshold, the
        LED sizes, the takes) moves its own value, as arrows do everywhere else."""
        from PySide6.QtWidgets import QAbstractSlider, QAbstractSpinBox, QApplication
        focus = QApplication.focusWidget()
        if isinstance(focus, QAbstractSlider) and focus is not self.scrubber:
            focus.triggerAction(QAbstractSlider.SliderAction.SliderSingleStepAdd if direction > 0
                                else QAbstractSlider.SliderAction.SliderSingleStepSub)
        elif isinstance(focus, QAbstractSpinBox):
            focus.stepBy(direction)
        else:
            self.step(direction)

    def _source_bar(self) -> QWidget:
        self.project_video_button = QPushButton("Session video")
        self.project_video_button.setToolTip("Show the project's calibration video")
        self.project_video_button.clicked.connect(self.show_project_video)
        self.open_video_button = QPushButton("Open video…")
        self.open_video_button.clicked.connect(self._ask_video)
        self.open_folder_button = QPushButton("Open folder…")
        self.open_folder_button.clicked.connect(self._ask_folder)
        self.camera_index = QSpinBox()
        self.camera_index.setRange(0, 9)
        self.camera_index.setPrefix("camera ")
        self.camera_button = QPushButton("Open camera")
        self.camera_button.clicked.connect(lambda: self.open_frames(self.camera_index.value()))
        self.source_label = QLabel("no source")
        self.source_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        bar = QWidget()
        row = QHBoxLayout(bar)
        row.setContentsMargins(0, 0, 0, 0)
        for w in (self.project_video_button, self.open_video_button, self.open_folder_button,
                  self.camera_index, self.camera_button):
            row.addWidget(w)
        row.addWidget(self.source_label, 1)
        return bar

    def _led_box(self) -> QGroupBox:
        box = QGroupBox("LED detection")
        column = QVBoxLayout(box)
        form = QFormLayout()
        self.auto_threshold = QCheckBox("automatic")
        self.auto_threshold.toggled.connect(self._on_auto_toggled)
        self.threshold_slider = slider(0, 254)
        self.area_min_slider = slider(*AREA_MIN_RANGE)
        self.area_max_slider = slider(*AREA_MAX_RANGE)
        self.threshold_value = QLabel()
        self.area_value = QLabel()
        for name, s in (("threshold", self.threshold_slider), ("area_min", self.area_min_slider),
                        ("area_max", self.area_max_slider)):
            s.sliderPressed.connect(lambda name=name: self._start_drag(name))
            s.sliderReleased.connect(self._end_drag)
            s.valueChanged.connect(lambda _value, name=name: self._on_param_slider(name))
        self.show_mask = QCheckBox("show pixels above the threshold")
        self.show_mask.toggled.connect(lambda _on: self._draw_frame())
        self.seed_button = QPushButton("Seed LEDs (click the four)")
        self.seed_button.setToolTip("Click the LEDs in order: top-left, top-right, bottom-left, "
                                    "bottom-right. Esc cancels, Backspace takes one back.")
        self.seed_button.clicked.connect(self.overlay.startSeeding)
        self.feedback_label = QLabel()
        self.feedback_label.setWordWrap(True)
        self.area_value.setWordWrap(True)
        form.addRow("Threshold", self.auto_threshold)
        form.addRow("", self.threshold_slider)
        form.addRow("", self.threshold_value)
        form.addRow("Smallest LED", self.area_min_slider)
        form.addRow("Largest LED", self.area_max_slider)
        column.addLayout(form)
        for w in (self.area_value, self.show_mask, self.seed_button, self.feedback_label):
            column.addWidget(w)
        return box

    def _tracking_box(self) -> QGroupBox:
        box = QGroupBox("Tracking the whole video")
        column = QVBoxLayout(box)
        row = QHBoxLayout()
        self.track_button = QPushButton("Track all frames")
        self.track_button.clicked.connect(self.start_tracking)
        self.track_cancel = QPushButton("Cancel")
        self.track_cancel.setEnabled(False)
        self.track_cancel.clicked.connect(self.cancel_tracking)
        row.addWidget(self.track_button)
        row.addWidget(self.track_cancel)
        self.track_progress = QProgressBar()
        self.track_progress.setRange(0, 1000)
        self.track_progress.setTextVisible(False)
        self.track_summary = QLabel("not tracked yet")
        self.track_summary.setWordWrap(True)
        column.addLayout(row)
        column.addWidget(self.track_progress)
        column.addWidget(self.track_summary)
        return box

    def _session_box(self) -> QGroupBox:
        box = QGroupBox("Guided calibration session")
        form = QFormLayout(box)
        self.reps_spin = QSpinBox()
        self.reps_spin.setRange(2, 12)
        self.reps_spin.setValue(6)
        self.session_button = QPushButton("Start session")
        self.session_button.clicked.connect(self.start_session)
        self.session_stop = QPushButton("Stop")
        self.session_stop.setEnabled(False)
        self.session_stop.clicked.connect(self.stop_session)
        self.session_note = QLabel("Open a camera to record the actor's nine gestures.")
        self.session_note.setWordWrap(True)
        buttons = QHBoxLayout()
        buttons.addWidget(self.session_button)
        buttons.addWidget(self.session_stop)
        form.addRow("Takes per gesture", self.reps_spin)
        form.addRow(buttons)
        form.addRow(self.session_note)
        return box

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
        self.source_label.setText(("session video: " if project_video else "") + source.name)
        live = source.count is None
        self.scrubber.blockSignals(True)
        self.scrubber.setRange(0, 0 if live else len(source) - 1)
        self.scrubber.setValue(0)
        self.scrubber.blockSignals(False)
        self.scrubber.setEnabled(not live)
        self.strip.setFrameCount(0 if live else len(source))
        self.track_button.setEnabled(not live)
        self.track = None
        self.track_summary.setText("live source: tracked frame by frame" if live else "not tracked yet")
        self.session_button.setEnabled(live and self.project is not None)
        self.session_note.setText("Record the actor's gestures with on-screen prompts." if live
                                  else "Open a camera to record the actor's nine gestures.")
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

    def _ask_video(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Open video", "", VIDEO_FILTER)
        if path:
            self.open_frames(path)

    def _ask_folder(self) -> None:
        folder = QFileDialog.getExistingDirectory(self, "Open image folder")
        if folder:
            self.open_frames(folder)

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
            self.scrubber.setValue(self.scrubber.value() + delta)

    def _seed_at(self, index: int) -> np.ndarray | None:
        if not self.showing_project_video or self.project is None:
            return self._view_seeds.get(index)
        return self.project.led_seeds().get(index)

    def _leds_now(self) -> tuple[np.ndarray | None, str]:
        """LEDs of the current frame: from the whole-video tracking when done, else from the
        live tracker (sequential when playing, a fresh detection after a jump)."""
        if self.track is not None and not self.is_live():
            pts = self.track.points[self.frame_index]
            status = self.track.statuses[self.frame_index]
            return (None if np.isnan(pts).any() else pts), status
        restart = self._live_index is None or (not self.is_live()
                                               and self.frame_index != self._live_index + 1)
        seeded = self._seed_at(self.frame_index) is not None
        if restart or seeded:
            self._live = self._registrar()   # the project's seeds on its video
        result = self._live.update(self.frame, self.frame_index)
        if result.points is None and seeded:  # a stored seed no blob fits (parameters changed)
            self._live = LedRegistrar(self._params())
            result = self._live.update(self.frame, self.frame_index)
        self._live_index = self.frame_index
        return result.points, result.status

    def _draw_frame(self) -> None:
        if self.frame is None:
            return
        points, status = self._leds_now()
        self.view.setImage(self.frame)
        self.overlay.setLeds(points, status)
        params = self._params()
        threshold = display_threshold(self.frame, params)
        if threshold is None:
            self.feedback_label.setText("This frame has no bright spots at all.")
            self.view.clearOverlay()
        else:
            mask, blobs, in_range = bright_blobs(self.frame, threshold, params)
            kind = "automatic, first try" if params.threshold is None else "fixed"
            self.feedback_label.setText(
                f"Threshold {threshold} ({kind}): {blobs} bright blob{'s' * (blobs != 1)}, "
                f"{in_range} within the LED size range. "
                + ("LEDs found." if points is not None else "LEDs NOT found: adjust or seed."))
            if self.show_mask.isChecked():
                self.view.setOverlay(mask.astype(np.float32), colormap=MASK_COLORMAP,
                                     levels=(0.0, 1.0), opacity=0.6)
            else:
                self.view.clearOverlay()
        total = "live" if self.is_live() else f"{self.frame_count()}"
        self.frame_label.setText(f"frame {self.frame_index + 1} / {total} · {status}")
        self.strip.setCurrentFrame(None if self.is_live() else self.frame_index)

    def _params(self) -> LedParams:
        return self.project.led_params if self.project is not None else LedParams()

    # ---- playback ------------------------------------------------------------------------------
    @Slot(bool)
    def _on_play_toggled(self, playing: bool) -> None:
        self.play_button.setText("Pause" if playing else "Play")
        if playing and self.source is not None:
            self.play_timer.start(max(1, round(1000 / (self.source.fps or 30.0))))
        else:
            self.play_timer.stop()

    @Slot()
    def _on_play_tick(self) -> None:
        if self.is_live():
            self.show_frame(0)
        elif self.scrubber.value() >= self.scrubber.maximum():
            self.play_button.setChecked(False)
        else:
            self.step(1)

    # ---- seeding -------------------------------------------------------------------------------
    @Slot(bool)
    def _on_seeding_changed(self, seeding: bool) -> None:
        self.seed_button.setEnabled(not seeding)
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
    def _start_drag(self, name: str) -> None:
        self._drag_key = new_interaction_key("led_params", name)

    def _end_drag(self) -> None:
        self._drag_key = None

    def _push_params(self, new: LedParams, text: str) -> None:
        if self.project is None or self.undo_stack is None or new == self.project.led_params:
            return
        try:
            new.validate()
        except CoartError as err:
            self.status_message.emit(str(err))
            self.refresh()
            return
        key = self._drag_key or new_interaction_key("led_params")
        self.undo_stack.push(led_params_command(self.project, new, text, key))

    @Slot(bool)
    def _on_auto_toggled(self, automatic: bool) -> None:
        if self._updating or self.project is None:
            return
        threshold = None if automatic else (display_threshold(self.frame, self._params())
                                            if self.frame is not None else 200)
        self._push_params(dataclasses.replace(self.project.led_params, threshold=threshold),
                          "Automatic LED threshold" if automatic else f"LED threshold {threshold}")

    def _on_param_slider(self, name: str) -> None:
        if self._updating or self.project is None:
            return
        params = self.project.led_params
        if name == "threshold":
            new = dataclasses.replace(params, threshold=self.threshold_slider.value())
            text = f"LED threshold {new.threshold}"
        elif name == "area_min":
            new = dataclasses.replace(params, area_min=self.area_min_slider.value() * AREA_STEP)
            text = f"Smallest LED {new.area_min:.2%}"
        else:
            new = dataclasses.replace(params, area_max=self.area_max_slider.value() * AREA_STEP)
            text = f"Largest LED {new.area_max:.2%}"
        self._push_params(new, text)

    def _show_params(self) -> None:
        params = self._params()
        self._updating = True
        try:
            self.auto_threshold.setChecked(params.threshold is None)
            self.threshold_slider.setEnabled(params.threshold is not None)
            # automatic: the slider shows the level the detector tries first on this frame
            shown = params.threshold if params.threshold is not None or self.frame is None \
                else display_threshold(self.frame, params)
            if shown is not None:
                self.threshold_slider.setValue(shown)
            self.area_min_slider.setValue(round(params.area_min / AREA_STEP))
            self.area_max_slider.setValue(round(params.area_max / AREA_STEP))
        finally:
            self._updating = False
        self.threshold_value.setText("automatic" if params.threshold is None
                                     else f"{params.threshold} of 255")
        self.area_value.setText(f"LED size {params.area_min:.2%} – {params.area_max:.2%} of the image")

    # ---- whole-video tracking ------------------------------------------------------------------
    def _registrar(self) -> Registrar:
        """The project's registration (its seeds) on its video; this view's seeds elsewhere."""
        if self.showing_project_video:
            return registrar_for(self.project)
        return LedRegistrar(self._params(), dict(self._view_seeds))

    def start_tracking(self) -> None:
        if self.source is None or self.is_live():
            return
        self.cancel_tracking()
        self.retrack_timer.stop()
        self._track_generation += 1
        generation = self._track_generation
        spec = self.source_spec if isinstance(self.source_spec, (str, Path)) else self.source
        worker = Worker(track_source, spec, self._working_size(), self._registrar())
        worker.signals.progress.connect(
            lambda f, _t: self.track_progress.setValue(round(f * self.track_progress.maximum())))
        worker.signals.returned.connect(lambda result: self._on_tracked(result, generation))
        worker.signals.errored.connect(lambda err: self._on_track_failed(err, generation))
        worker.signals.finished.connect(lambda: self._on_track_finished(worker))
        self._track_worker = worker
        self.track_button.setEnabled(False)
        self.track_cancel.setEnabled(True)
        self.track_summary.setText("tracking…")
        self.track_progress.setValue(0)
        worker.start()

    def cancel_tracking(self) -> None:
        """Stop the running tracking (its result, if it still comes, is ignored)."""
        if self._track_worker is not None:
            self._track_worker.cancel()
            self._track_generation += 1
            self._track_worker = None
            self.track_summary.setText("tracking cancelled")
        self.track_cancel.setEnabled(False)
        self.track_button.setEnabled(self.source is not None and not self.is_live())

    def _on_tracked(self, result: Track, generation: int) -> None:
        if generation != self._track_generation:
            return
        self.track = result
        self.strip.setStatuses(result.statuses)
        counts = {s: result.statuses.count(s) for s in STATUSES}
        self.track_summary.setText(", ".join(f"{n} {s}" for s, n in counts.items() if n))
        self.track_progress.setValue(self.track_progress.maximum())
        self._draw_frame()
        self.needs_changed.emit()

    def _on_track_failed(self, err: BaseException, generation: int) -> None:
        if generation == self._track_generation:
            self.track_summary.setText("tracking failed")
            self.report_error("LED tracking failed", err)

    def _on_track_finished(self, worker: Worker) -> None:
        if self._track_worker is worker:
            self._track_worker = None
            self.track_cancel.setEnabled(False)
            self.track_button.setEnabled(self.source is not None and not self.is_live())

    def _invalidate_tracking(self) -> None:
        """Parameters or seeds changed: the strip no longer says what tracking would find."""
        self.cancel_tracking()
        if self.track is not None:
            self.track = None
            self.strip.setFrameCount(self.frame_count())
            self.track_summary.setText("LED settings changed: tracking again…")
            self.retrack_timer.start()
        self._live_index = None

    def _retrack_if_visible(self) -> None:
        self.track_summary.setText("not tracked yet")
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
        script = calibration_script(fps, self.reps_spin.value(), step_seconds=step_seconds,
                                    countdown_seconds=countdown_seconds, **extra)
        self._session_fps = fps
        self.session = CalibrationRun(self.source, script, interval_ms or round(1000 / fps), self)
        self.session.prompt_changed.connect(self._on_prompt)
        self.session.finished.connect(self._on_session_finished)
        self.session_button.setEnabled(False)
        self.session_stop.setEnabled(True)
        self.prompt_label.show()
        self.countdown_label.show()
        self._on_prompt(script[0], script[0].length)
        self.session.start()

    def stop_session(self) -> None:
        if self.session is not None:
            self.session.stop()

    @Slot(object, int)
    def _on_prompt(self, prompt: Prompt, frames_left: int) -> None:
        steps = " … ".join(f"<u>{word}</u>" if current else word
                           for word, current in prompt.step_words())
        self.prompt_label.setText(f"{prompt.headline()}<br><span style='font-size:16pt; "
                                  f"font-weight:normal'>{steps}</span>")
        self.countdown_label.setText(f"{frames_left / self._session_fps:.1f} s")
        if self.session is not None and self.session.frames:
            self.frame = self.session.frames[-1]
            self._draw_frame()

    @Slot(object)
    def _on_session_finished(self, frames: np.ndarray) -> None:
        script = self.session.script
        self.session = None
        self.session_stop.setEnabled(False)
        self.session_button.setEnabled(self.is_live())
        self.prompt_label.hide()
        self.countdown_label.hide()
        labels = proposed_labels(script, len(frames))
        if not labels.segments:
            self.session_note.setText("Session stopped before the first take: nothing recorded.")
            return
        self.session_note.setText(f"Saving {len(frames)} recorded frames…")
        folder = Path(tempfile.mkdtemp(prefix="coart-calibration-"))
        worker = Worker(write_recording, frames, self._session_fps, folder, self._params(),
                        labels.neutral_frame, callbacks=False)
        worker.signals.returned.connect(lambda result: self._on_recording_saved(result, labels))
        worker.signals.errored.connect(lambda err: self.report_error("Cannot save the recording", err))
        worker.start()

    def _on_recording_saved(self, result: tuple[Path, np.ndarray | None], labels) -> None:
        path, leds = result
        if self.project is None or self.undo_stack is None:
            return
        self.undo_stack.push(RecordCalibrationCommand(self.project, path, labels, leds))
        self.session_note.setText(f"Recorded {len(labels.segments)} proposed segments; check them "
                                  "on the Labels page." + ("" if leds is not None else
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
        self.overlay.startSeeding()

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

    def refresh(self) -> None:
        if self.project is None:
            return
        self._show_params()
        params_key = (self._params(), repr(project_seeds(self.project)))
        if self._shown_params != params_key:
            self._shown_params = params_key
            self._invalidate_tracking()
        follow = self.source is None or self.showing_project_video
        try:
            video = Path(self.project.video_path())
        except CoartError:
            video = None
        if follow and video is not None and video != self._project_video:
            self.show_project_video()   # a new project, or a recording (or its undo)
        elif follow and video is None:
            self._close_source()
            self.source_label.setText("the project has no session video")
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
            return "LED reference missing"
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
