"""Perform page: the live preview — camera or video in, normalised frame, the character, the bars.

Source: the demo performance, a video file or a camera (device index); play and pause, at the
video's speed (or half, double, or as fast as the analysis goes). Panes: the input with the LED
overlay, the pose- and lighting-normalised frame (Analyzer.last_normalised), the composited
character (large) and every CR's state as a bar (muscle, level, intensity); FPS and latency.
The character can be switched while it plays. Record a take (states and source frames) into the
project (one undo step), list, replay with any character, delete (one undo step), export as
mp4, PNG sequence with alpha, GIF, states CSV or JSON (a worker with progress and Cancel). A
separate output window shows only the character, full screen on a chosen display.

Threads: `LiveThread` (a QThread) reads frames, runs Analyzer.analyze_frame and
Compositor.composite, and leaves the newest result in a one-slot mailbox; it signals the GUI
only when the GUI has taken the previous result, so nothing queues: a result the GUI had no
time to show is replaced by the next (latency stays one frame). A video file is paced at its
fps and frames that are already late are skipped unread-by-the-analysis; a camera is read by
a grabber thread that keeps only the newest frame, so frames arriving during an analysis are
dropped.
"""
from __future__ import annotations

import time
from pathlib import Path

from PySide6.QtCore import Qt, Slot
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (QApplication, QCheckBox, QComboBox, QLabel, QPushButton, QSplitter,
                               QVBoxLayout, QWidget)

from app.pages.base import Page
from app.pages.perform_live import AnalysisFeed, LiveResult, LiveThread, ReplayFeed
from app.pages.character_commands import library_for
from app.pages.perform_commands import SetPuppetCommand
from app.pages.perform_dialogs import PerformDialogs
from app.pages.perform_outputs import PerformOutputs
from app.pages.perform_puppet import PuppetPanel
from app.pages.perform_takes import PerformTakes
from app.pages.perform_takes import EXPORTS, export_take  # noqa: F401 (re-exported for tests)
from app.pages.perform_triggers import PerformTriggers, _MidiBridge
from app.workers import Worker, run_with_progress, while_alive
from model.character import BUNDLED_DIR, Character, bundled_characters, load_character
from model.compositor import feather_of
from model.errors import CoartError, SourceError
from model.cameras import NO_CAMERA, list_cameras
from model.take_export import ExportOptions, TakeSound
from widgets.common import CHECKED_BUTTON_STYLE
from widgets.flow_layout import FlowLayout, row_widget as _row, scrolled
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.preview import OutputWindow, PreviewPane
from widgets.state_bars import StateBars

SPEEDS = (("1×", 1.0), ("½×", 0.5), ("2×", 2.0), ("As fast as possible", None))
SOURCES = (("demo", "Demo performance"), ("file", "Video file"), ("camera", "Camera"))
STALE_BANNER_STYLE = ("QLabel#staleBanner { background: #5a4410; color: #ffe6a8; "
                      "border: 1px solid #c9962b; padding: 4px; }")
READOUT_INTERVAL_S = 0.25          # relaying out the readout text every frame costs time


# ---- the page -------------------------------------------------------------------------------

class PerformPage(PerformTakes, PerformOutputs, PerformTriggers, Page):
    title = "Perform"
    aspects = frozenset({"characters", "takes", "models", "template", "settings", "leds"})

    def __init__(self, parent: QWidget | None = None, dialogs: PerformDialogs | None = None,
                 cameras=list_cameras, midi_opener=None, microphones=None):
        """`cameras()` lists (label, device) of the cameras that open; `midi_opener` is
        mido.open_input's stand-in (model.midi_input); `microphones()` lists (label, device,
        input format) of the sound inputs: the seams the tests use."""
        super().__init__(parent)
        self.dialogs = dialogs or PerformDialogs()
        self._list_cameras = cameras
        self._cameras_scanned = False
        self._midi_opener = midi_opener
        self._list_microphones = microphones or _default_microphones
        self.midi = None                           # model.midi_input.MidiTriggerInput
        self._midi_bridge = _MidiBridge(self)
        self._midi_bridge.event.connect(self.apply_trigger)
        self._shown_at_rest: tuple | None = None       # the character shown while stopped
        self._stale_confirmed: dict | None = None   # the stale set the user chose to play with
        self.microphone = None                     # model.audio_input.MicrophoneRecorder
        self._sound: TakeSound | None = None
        self.export_options = ExportOptions()
        self.live: LiveThread | None = None
        self.replaying: str | None = None          # take id being replayed
        self.video_path: Path | None = None
        self.character_key: str | None = None      # "project:NAME" / "bundled:NAME"
        self._played_character: tuple | None = None   # (id, revision) sent to the thread
        self._bundled: dict[str, Character] = {}
        self._loading: set[str] = set()          # bundled characters being loaded
        self.frames_shown = 0
        self.last_latency_ms = 0.0
        self.last_result: LiveResult | None = None
        self.pressed_triggers: set[str] = set()
        self._sent_puppet: dict | None = None     # the puppet settings the live thread has
        self._readout_time = 0.0
        self._bar_levels: int | None = None     # levels the bars are divided into
        self.output_window = OutputWindow(self, "CoArt output")
        self._build()
        # A QThread still running when Python tears the page down would abort the process.
        QApplication.instance().aboutToQuit.connect(self.stop)

    # -- construction -----------------------------------------------------------------------
    def _build(self) -> None:
        self.source_combo = QComboBox()
        for key, text in SOURCES:
            self.source_combo.addItem(text, key)
        self.source_combo.currentIndexChanged.connect(self._on_source_kind)
        self.file_button = QPushButton("Choose video…")
        self.file_button.clicked.connect(self.choose_video)
        self.camera_combo = QComboBox()
        self.camera_combo.setMinimumContentsLength(12)
        self.camera_combo.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.rescan_button = QPushButton("↻")
        self.rescan_button.setMaximumWidth(32)
        self.rescan_button.clicked.connect(self.scan_cameras)
        self.speed_combo = QComboBox()
        for text, speed in SPEEDS:
            self.speed_combo.addItem(text, speed)
        self.play_button = QPushButton("▶ Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play_toggled)
        self.character_combo = QComboBox()
        self.character_combo.setMinimumContentsLength(12)
        self.character_combo.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self.character_combo.activated.connect(self._on_character_chosen)
        self.record_button = QPushButton("● Record")
        self.record_button.setCheckable(True)
        self.record_button.toggled.connect(self._on_record_toggled)
        self.keep_frames_check = QCheckBox("with frames")
        self.keep_frames_check.setChecked(True)
        self.microphone_combo = QComboBox()
        self.microphone_combo.addItem("No microphone", None)
        self.microphone_combo.setMinimumContentsLength(10)
        self.microphone_combo.setSizeAdjustPolicy(
            QComboBox.SizeAdjustPolicy.AdjustToMinimumContentsLengthWithIcon)
        self._build_output_controls()
        # Groups that stay together; the bar wraps between them on a narrow window.
        controls = QWidget()
        controls.setObjectName("performControls")
        bar = FlowLayout(controls, spacing=10)
        for group in ((QLabel("Source"), self.source_combo, self.file_button, self.camera_combo,
                       self.rescan_button),
                      (self.speed_combo, self.play_button),
                      (QLabel("Character"), self.character_combo),
                      (self.record_button, self.keep_frames_check, self.microphone_combo),
                      (self.osc_check, self.osc_host, self.osc_port),
                      (self.screen_combo, self.surround_combo, self.output_button)):
            bar.addWidget(_row(group))
        self.source_line = QLabel("")          # one clear line: no camera, no sound device
        self.source_line.setObjectName("performSourceLine")
        self.source_line.setWordWrap(True)
        self.source_line.hide()
        self.stale_banner = QLabel("")
        self.stale_banner.setObjectName("staleBanner")
        self.stale_banner.setWordWrap(True)
        self.stale_banner.setStyleSheet(STALE_BANNER_STYLE)
        self.stale_banner.hide()
        self.empty_banner = QLabel("")          # a mostly empty character plays as a blank face
        self.empty_banner.setObjectName("emptyBanner")
        self.empty_banner.setWordWrap(True)
        self.empty_banner.setStyleSheet(STALE_BANNER_STYLE.replace("staleBanner", "emptyBanner"))
        self.empty_banner.hide()

        self.input_view = ImageView()
        self.input_view.setMinimumSize(160, 120)
        self.led_overlay = LedOverlay(self.input_view)
        self.normalised_pane = PreviewPane(caption="normalised")
        self.normalised_pane.setMinimumSize(160, 120)
        self.character_pane = PreviewPane(caption="character")
        self.character_pane.set_show_fps(True)
        self.character_pane.setMinimumSize(280, 240)
        self.bars = StateBars()
        self.bars.setMinimumWidth(240)
        self.readout = QLabel("stopped")
        self.readout.setObjectName("performReadout")
        self.readout.setWordWrap(True)

        left = QSplitter(Qt.Orientation.Vertical)
        left.addWidget(self.input_view)
        left.addWidget(self.normalised_pane)
        # The side column: the bars over the tabs (takes, smoothing, triggers, curves,
        # behaviours), a splitter whose parts collapse, each tab scrolling vertically.
        state = QWidget()
        state_layout = QVBoxLayout(state)
        state_layout.setContentsMargins(0, 0, 0, 0)
        state_layout.addWidget(self.bars, 1)
        state_layout.addWidget(self.readout)
        self.puppet_panel = PuppetPanel()
        self.puppet_panel.insertTab(0, scrolled(self._build_takes_box()), "Takes")
        self.puppet_panel.setCurrentIndex(0)
        self.puppet_panel.changed.connect(self._on_puppet_changed)
        self.side = QSplitter(Qt.Orientation.Vertical)
        self.side.setObjectName("performSide")
        self.side.addWidget(state)
        self.side.addWidget(self.puppet_panel)
        self.side.setStretchFactor(1, 1)
        self.side.setMinimumWidth(300)
        self.panes = QSplitter(Qt.Orientation.Horizontal)
        self.panes.addWidget(left)
        self.panes.addWidget(self.character_pane)
        self.panes.addWidget(self.side)
        self.panes.setStretchFactor(1, 1)
        self.panes.setCollapsible(1, False)
        self.panes.setSizes([240, 480, 380])
        layout = QVBoxLayout(self)
        layout.addWidget(controls)
        layout.addWidget(self.source_line)
        layout.addWidget(self.stale_banner)
        layout.addWidget(self.empty_banner)
        layout.addWidget(self.panes, 1)
        self.setStyleSheet(CHECKED_BUTTON_STYLE)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)    # trigger keys (keyPressEvent)
        for key, action in ((Qt.Key.Key_Space, self.play_button.toggle),
                            (QKeySequence("Ctrl+R"), self._toggle_record)):
            shortcut = QShortcut(QKeySequence(key), self)
            shortcut.setContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
            shortcut.activated.connect(action)
        self._set_tooltips()
        self._on_source_kind()
        self._fill_screens()

    TOOLTIPS = {
        "source_combo": "What to perform from: the demo performance, a video file or a camera",
        "file_button": "Choose the performance video to play",
        "camera_combo": "The camera to perform live from (cameras that open on this machine)",
        "rescan_button": "Look for cameras again",
        "speed_combo": "Playback speed of a video (a camera plays live)",
        "play_button": "Play / pause the live analysis (Space)",
        "character_combo": "The character the performance drives (switch it while playing)",
        "record_button": "Record a take into the project, with its sound (Ctrl+R)",
        "keep_frames_check": "Store the input frames with the take's states",
        "microphone_combo": "The microphone a take from a camera records its sound from",
        "osc_check": "Send the face as VMC blendshapes (OSC over UDP) to host:port",
        "osc_host": "OSC receiver host (VSeeFace, VNyan, Warudo, a VMC rig)",
        "osc_port": "OSC receiver UDP port (VMC's usual port is 39539)",
        "screen_combo": "The display the output window goes full screen on (Escape leaves it)",
        "surround_combo": "Output window background: a chroma key or transparency",
        "output_button": "Show only the character, full screen on the chosen display "
                         "(Escape leaves it)",
        "takes_list": "The project's recorded takes",
        "replay_button": "Replay the selected take with the current character",
        "delete_button": "Delete the selected take (undo brings it back: Ctrl+Z)",
        "export_button": "Export the selected take: video (size, fps, background), GIF, PNG "
                         "frames, states or OpenFace action units",
    }

    def _set_tooltips(self) -> None:
        for name, text in self.TOOLTIPS.items():
            getattr(self, name).setToolTip(text)

    # -- the document -----------------------------------------------------------------------
    def set_project(self, project, undo_stack) -> None:
        self.stop()
        self.character_key = None
        self._bundled.clear()
        if project is not None:
            self._bar_levels = None
            self.bars.set_regions([(r.name, r.muscles) for r in project.template.regions], 1)
        super().set_project(project, undo_stack)

    def needs(self) -> str | None:
        if self.project is None:
            return "no project"
        untrained = self.project.untrained_regions()
        if untrained:
            return f"{len(untrained)} CR{'s' if len(untrained) > 1 else ''} untrained"
        return None

    def refresh(self) -> None:
        if self.project is None:
            return
        self._show_stale()
        self._fill_character_combo()
        self._fill_takes()
        self._show_puppet()
        character = self._current_character()
        self.puppet_panel.set_swap_sets(character)     # for swap triggers
        warning = None if character is None else character.emptiness_warning()
        self.empty_banner.setVisible(warning is not None)
        self.empty_banner.setText(f"⚠ {warning}" if warning else "")
        if character is None:
            return
        levels = character.levels
        if levels != self._bar_levels:
            self.bars.set_regions([(r.name, r.muscles) for r in self.project.template.regions],
                                  levels)
        self._bar_levels = levels
        if self.live is not None:
            self._send_character(character)
            self.character_pane.set_caption(character.name)
        else:   # stopped: the character at rest, so the page shows what will perform
            at_rest = (id(character), character.revision)
            if at_rest != self._shown_at_rest:      # an unrelated edit repaints nothing
                self._shown_at_rest = at_rest
                self.character_pane.set_image(character.neutral)
            self.character_pane.set_caption(f"{character.name} — press Play")

    def stale_models(self) -> dict[str, str]:
        try:
            return self.project.stale_regions() if self.project is not None else {}
        except CoartError:
            return {}

    def _show_stale(self) -> None:
        stale = self.stale_models()
        self.stale_banner.setVisible(bool(stale))
        if stale:
            self.stale_banner.setText(
                "⚠ Models out of date — " + "; ".join(f"{n}: {why} changed since training"
                                                      for n, why in stale.items())
                + ". Retrain on Train; playing now may show wrong states.")

    def _show_puppet(self) -> None:
        puppet = self.project.settings.get("puppet", {})
        self.puppet_panel.load(puppet, [(r.name, r.muscles) for r in self.project.template.regions],
                               self.project.models)
        if self.live is not None and puppet != self._sent_puppet:
            self.live.set_puppet(puppet)     # rebuilt only on a change: it resets the filters
        self._sent_puppet = puppet

    @Slot(dict, str)
    def _on_puppet_changed(self, settings: dict, text: str) -> None:
        try:
            self.undo_stack.push(SetPuppetCommand(self.project, settings, text))
        except CoartError as err:
            self.report_error(text, err)

    def _fill_character_combo(self) -> None:
        names = library_for(self.project).names()
        keys = [f"project:{n}" for n in names] + [f"bundled:{n}" for n in bundled_characters()
                                                  if n not in names]
        if self.character_key not in keys:
            self.character_key = keys[0] if keys else None
        self.character_combo.blockSignals(True)
        self.character_combo.clear()
        for key in keys:
            kind, name = key.split(":", 1)
            self.character_combo.addItem(name + (" (bundled)" if kind == "bundled" else ""), key)
        self.character_combo.setCurrentIndex(self.character_combo.findData(self.character_key))
        self.character_combo.blockSignals(False)

    def _current_character(self) -> Character | None:
        if self.character_key is None:
            return None
        kind, name = self.character_key.split(":", 1)
        try:
            if kind == "project":
                return library_for(self.project).get(name)
            if name not in self._bundled:
                self._load_bundled(name)
            return self._bundled.get(name)
        except CoartError as err:
            self.report_error(f"Cannot load character {name}", err)
            return None

    def _load_bundled(self, name: str) -> None:
        """Decode a bundled character's PNGs in a worker (~0.1 s: a visible hitch if done in
        the GUI thread while playing); the page refreshes when it is there."""
        if name in self._loading:
            return
        self._loading.add(name)

        def loaded(character: Character) -> None:
            self._bundled[name] = character
            self.refresh()
        worker = Worker(load_character, BUNDLED_DIR / name, callbacks=False)
        worker.signals.returned.connect(loaded)
        worker.signals.errored.connect(
            lambda err: self.report_error(f"Cannot load character {name}", err))
        worker.signals.finished.connect(while_alive(self, lambda: self._loading.discard(name)))
        worker.start()

    def select_character(self, key: str) -> None:
        """Switch the character ("project:NAME" or "bundled:NAME"), also while playing."""
        self.character_key = key
        self.refresh()

    @Slot(int)
    def _on_character_chosen(self, index: int) -> None:
        self.select_character(self.character_combo.itemData(index))

    def _send_character(self, character: Character) -> None:
        problems = character.fits(self.project.template)
        if problems:
            self.status_message.emit("; ".join(problems))
            return
        shown = (id(character), character.revision)
        if shown != self._played_character:
            self.live.set_character(character)
            self._played_character = shown

    # -- sources and playback ---------------------------------------------------------------
    def _on_source_kind(self, *_args) -> None:
        kind = self.source_combo.currentData()
        self.file_button.setVisible(kind == "file")
        self.camera_combo.setVisible(kind == "camera")
        self.rescan_button.setVisible(kind == "camera")
        self.microphone_combo.setVisible(kind == "camera")
        if kind == "camera" and not self._cameras_scanned:
            self.scan_cameras()
        self._show_source_line()

    def scan_cameras(self) -> None:
        """Fill the camera choice with the cameras that open (and the microphones)."""
        self._cameras_scanned = True
        current = self.camera_combo.currentData()
        self.camera_combo.clear()
        for label, device in self._list_cameras():
            self.camera_combo.addItem(label, device)
        if (index := self.camera_combo.findData(current)) >= 0:
            self.camera_combo.setCurrentIndex(index)
        self.microphone_combo.clear()
        self.microphone_combo.addItem("No microphone", None)
        for label, device, input_format in self._list_microphones():
            self.microphone_combo.addItem(label, (device, input_format))
        if self.microphone_combo.count() > 1:
            self.microphone_combo.setCurrentIndex(1)
        self._show_source_line()

    def _show_source_line(self) -> None:
        lines = []
        if self.source_combo.currentData() == "camera" and self._cameras_scanned:
            if not self.camera_combo.count():
                lines.append(NO_CAMERA)
            if self.microphone_combo.count() <= 1:
                lines.append("No sound input device found: takes from the camera are "
                             "recorded without sound")
        self.source_line.setText("  ·  ".join(lines))
        self.source_line.setVisible(bool(lines))

    def choose_video(self) -> None:
        path = self.dialogs.open_video(self)
        if path is not None:
            self.video_path = path
            self.file_button.setText(path.name)

    def _file_or_camera(self):
        if self.source_combo.currentData() == "file":
            if self.video_path is None:
                raise SourceError("choose a video file first")
            return self.video_path
        if self.camera_combo.currentIndex() < 0:
            raise SourceError(NO_CAMERA)
        return self.camera_combo.currentData()

    def set_speed(self, speed: float | None) -> None:
        self.speed_combo.setCurrentIndex(self.speed_combo.findData(speed))

    @Slot(bool)
    def _on_play_toggled(self, playing: bool) -> None:
        if playing:
            if self.live is not None:          # paused: go on
                self.live.set_paused(False)
            else:
                self.play()
        elif self.live is not None:
            self.live.set_paused(True)
        self._update_play_button()

    def play(self) -> None:
        """Start the live analysis of the chosen source. The demo performance is rendered
        first, in a worker, when the cache does not hold it yet. Out-of-date models are
        confirmed first (once for the same set)."""
        self.stop()
        stale = self.stale_models()
        if stale and stale != self._stale_confirmed:
            if not self.dialogs.confirm_stale(self, stale):
                self._update_play_button()
                return
            self._stale_confirmed = stale
        if self.source_combo.currentData() == "demo":
            from model.demo import DemoPaths, demo_folder, ensure_demo, is_complete
            paths = DemoPaths.in_folder(demo_folder())
            if is_complete(paths):
                self._start(AnalysisFeed(self.project, paths.performance_video))
            else:
                self._run(Worker(ensure_demo), "Preparing the demo performance",
                          lambda ready: self._start(AnalysisFeed(self.project,
                                                                 ready.performance_video)))
                self._update_play_button()
            return
        try:
            spec = self._file_or_camera()
        except CoartError as err:
            self.report_error("Play", err)
            self._update_play_button()
            return
        self._start(AnalysisFeed(self.project, spec,
                                 camera=self.source_combo.currentData() == "camera"))

    def _start(self, feed) -> None:
        character = self._current_character()
        if character is None:
            self.report_error("Play", CoartError("the character is still loading or could "
                                                 "not be loaded: choose one and play again"))
            self._update_play_button()
            return
        self.frames_shown = 0
        self.character_pane.set_caption(character.name)
        self.live = LiveThread(feed, character.duplicate(character.name),
                               self.speed_combo.currentData(), feather_of(self.project))
        self._played_character = (id(character), character.revision)
        self.live.resultReady.connect(self._on_result_ready)
        self.live.failed.connect(self._on_live_failed)
        self.live.ended.connect(self._on_live_ended)
        self.live.set_vmc_sender(self.vmc_sender)
        self.live.start()
        if not isinstance(feed, ReplayFeed):
            self._open_midi()
        self._update_play_button()

    def stop(self) -> None:
        """Stop playing (a recording in progress is kept as a take)."""
        if self.live is None:
            return
        if self.record_button.isChecked():
            self.record_button.setChecked(False)    # finishes the take
        live, self.live = self.live, None
        live.resultReady.disconnect(self._on_result_ready)
        live.stop()
        self._close_midi()
        self.replaying = None
        self._update_play_button()
        self.readout.setText("stopped")

    def _update_play_button(self) -> None:
        playing = self.live is not None and not self.live.paused
        self.play_button.blockSignals(True)
        self.play_button.setChecked(playing)
        self.play_button.setText("❚❚ Pause" if playing else "▶ Play")
        self.play_button.blockSignals(False)
        self.record_button.setEnabled(self.live is not None and self.replaying is None)

    @Slot(object)
    def _on_live_failed(self, err: BaseException) -> None:
        self.stop()
        self.report_error("Live analysis", err)

    @Slot()
    def _on_live_ended(self) -> None:
        if self.sender() is self.live:
            self.stop()

    @Slot()
    def _on_result_ready(self) -> None:
        if self.live is None:
            return
        result = self.live.take_result()
        if result is None:
            return
        self.show_result(result)

    def show_result(self, result: LiveResult) -> None:
        if result.frame is not None:
            self.input_view.set_image(result.frame)
        self.led_overlay.set_leds(result.leds, result.led_status if result.leds is not None else None)
        self.normalised_pane.set_image(result.normalised)
        self.character_pane.set_image(result.composite)
        self._shown_at_rest = None
        if self.output_window.isVisible():
            self.output_window.set_image(result.composite)
        self.bars.set_state(result.state, result.region_levels, result.confidence,
                            result.led_status)
        self.puppet_panel.show_live(result.raw_state)
        self.last_result = result
        self.frames_shown += 1
        now = time.perf_counter()
        self.last_latency_ms = (now - result.read_time) * 1000.0
        if now - self._readout_time > READOUT_INTERVAL_S:
            self._readout_time = now
            what = "replaying" if self.replaying else "live"
            self.readout.setText(f"{what}: frame {result.index}, {self.character_pane.fps():.0f} fps "
                                 f"shown, latency {self.last_latency_ms:.0f} ms, "
                                 f"{self.live.skipped} skipped"
                                 + (f", triggers {' '.join(result.triggers)}"
                                    if result.triggers else ""))

    def _run(self, worker: Worker, title: str, on_done) -> Worker:
        worker.signals.returned.connect(on_done)
        worker.signals.errored.connect(while_alive(self, lambda err: self.report_error(title, err)))
        worker.signals.cancelled.connect(while_alive(
            self, lambda: self.status_message.emit(f"{title}: cancelled")))
        run_with_progress(worker, title, self)
        return worker

    def hideEvent(self, event) -> None:  # noqa: N802
        # Playing for nobody costs both cores; the output window keeps it going.
        if self.live is not None and not self.output_window.isVisible():
            self.live.set_paused(True)
            self._update_play_button()
        super().hideEvent(event)


def _default_microphones() -> list[tuple[str, str, str]]:
    """The system's default sound input when it opens (ALSA), else none."""
    from model.audio_input import DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT, sound_input_available
    try:
        if sound_input_available(DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT):
            return [("Default microphone", DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT)]
    except CoartError:
        pass
    return []
