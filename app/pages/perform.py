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
from PySide6.QtWidgets import (QApplication, QCheckBox, QComboBox, QFileDialog, QGroupBox,
                               QHBoxLayout, QLabel, QLineEdit, QListWidget, QListWidgetItem, QMenu,
                               QPushButton, QSpinBox, QSplitter, QVBoxLayout,
                               QWidget)

from app.pages.base import Page
from app.pages.perform_live import AnalysisFeed, LiveResult, LiveThread, ReplayFeed
from app.pages.character_commands import library_for
from app.pages.perform_commands import AddTakeCommand, DeleteTakeCommand, SetPuppetCommand
from app.pages.perform_puppet import PuppetPanel
from app.workers import Worker, run_with_progress
from model.character import BUNDLED_DIR, Character, bundled_characters, load_character
from model.compositor import feather_of
from model.errors import CoartError, SourceError
from model.take_export import export_take, finish_take
from model.takes import Take, list_takes, load_take
from widgets.common import CHECKED_BUTTON_STYLE
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.preview import OutputWindow, PreviewPane
from widgets.state_bars import StateBars

SPEEDS = (("1×", 1.0), ("½×", 0.5), ("2×", 2.0), ("As fast as possible", None))
SOURCES = (("demo", "Demo performance"), ("file", "Video file"), ("camera", "Camera"))
EXPORTS = (("mp4", "Video (mp4)…"), ("png", "PNG sequence with alpha…"), ("gif", "GIF…"),
           ("csv", "States CSV…"), ("json", "States JSON…"),
           ("openface", "OpenFace action units (CSV)…"),
           ("openface_json", "OpenFace action units (JSON lines)…"))
EXPORT_SUFFIX = {"openface": "csv", "openface_json": "jsonl"}
DEFAULT_OSC_PORT = 39539           # the usual VMC receiver port
EXPORT_BACKGROUNDS = (("White surround", "#ffffff"), ("Green key", "#00ff00"), ("Blue key", "#0000ff"),
                      ("Magenta key", "#ff00ff"), ("Transparent (PNG)", "transparent"))
# The output window's surround: a chroma key for OBS window capture, or transparency.
OUTPUT_SURROUNDS = (("Checkerboard", "checker"), ("Green key", "#00ff00"), ("Blue key", "#0000ff"),
                    ("Magenta key", "#ff00ff"), ("White", "#ffffff"), ("Transparent", None))
READOUT_INTERVAL_S = 0.25          # relaying out the readout text every frame costs time
VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"


class PerformDialogs:
    """The questions the page asks (tests substitute answers)."""

    def open_video(self, parent: QWidget) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(parent, "Performance video", "", VIDEO_FILTER)
        return Path(path) if path else None

    def export_path(self, parent: QWidget, kind: str, suggested: str) -> Path | None:
        if kind == "png":
            folder = QFileDialog.getExistingDirectory(parent, "Folder for the PNG sequence")
            return Path(folder) / suggested if folder else None
        suffix = EXPORT_SUFFIX.get(kind, kind)
        path, _ = QFileDialog.getSaveFileName(parent, f"Export take as {kind}",
                                              f"{suggested}.{suffix}", f"{kind} (*.{suffix})")
        return Path(path) if path else None


# ---- the page -------------------------------------------------------------------------------

class PerformPage(Page):
    title = "Perform"
    aspects = frozenset({"characters", "takes", "models", "template", "settings", "leds"})

    def __init__(self, parent: QWidget | None = None, dialogs: PerformDialogs | None = None):
        super().__init__(parent)
        self.dialogs = dialogs or PerformDialogs()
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
        self.camera_spin = QSpinBox()
        self.camera_spin.setRange(0, 16)
        self.camera_spin.setPrefix("device ")
        self.speed_combo = QComboBox()
        for text, speed in SPEEDS:
            self.speed_combo.addItem(text, speed)
        self.play_button = QPushButton("▶ Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play_toggled)
        self.character_combo = QComboBox()
        self.character_combo.setMinimumWidth(160)
        self.character_combo.activated.connect(self._on_character_chosen)
        self.record_button = QPushButton("● Record")
        self.record_button.setCheckable(True)
        self.record_button.toggled.connect(self._on_record_toggled)
        self.keep_frames_check = QCheckBox("with frames")
        self.keep_frames_check.setChecked(True)
        self.keep_frames_check.setToolTip("Store the input frames with the take's states")
        self.osc_check = QCheckBox("OSC out")
        self.osc_check.setToolTip("Send the face as VMC blendshapes (OSC over UDP) to host:port")
        self.osc_check.toggled.connect(self._on_osc_toggled)
        self.osc_host = QLineEdit("127.0.0.1")
        self.osc_host.setMinimumWidth(110)
        self.osc_host.setToolTip("OSC receiver host (VSeeFace, VNyan, Warudo, a VMC rig)")
        self.osc_port = QSpinBox()
        self.osc_port.setRange(1, 65535)
        self.osc_port.setValue(DEFAULT_OSC_PORT)
        self.vmc_sender = None
        self.surround_combo = QComboBox()
        for text, value in OUTPUT_SURROUNDS:
            self.surround_combo.addItem(text, value)
        self.surround_combo.setToolTip("Output window background: a chroma key or transparency")
        self.surround_combo.currentIndexChanged.connect(self._on_surround_changed)
        self.screen_combo = QComboBox()
        self.output_button = QPushButton("Output window")
        self.output_button.setCheckable(True)
        self.output_button.toggled.connect(self._on_output_toggled)
        top = QHBoxLayout()
        for w in (QLabel("Source"), self.source_combo, self.file_button, self.camera_spin,
                  self.speed_combo, self.play_button, QLabel("Character"), self.character_combo,
                  self.record_button, self.keep_frames_check, self.osc_check, self.osc_host,
                  self.osc_port):
            top.addWidget(w)
        top.addStretch(1)
        top.addWidget(self.screen_combo)
        top.addWidget(self.surround_combo)
        top.addWidget(self.output_button)

        self.input_view = ImageView()
        self.input_view.setMinimumSize(200, 150)
        self.led_overlay = LedOverlay(self.input_view)
        self.normalised_pane = PreviewPane(caption="normalised")
        self.normalised_pane.setMinimumSize(200, 150)
        self.character_pane = PreviewPane(caption="character")
        self.character_pane.set_show_fps(True)
        self.character_pane.setMinimumSize(320, 240)
        self.bars = StateBars()
        self.readout = QLabel("stopped")
        self.readout.setObjectName("performReadout")

        left = QSplitter(Qt.Orientation.Vertical)
        left.addWidget(self.input_view)
        left.addWidget(self.normalised_pane)
        right = QWidget()
        right_layout = QVBoxLayout(right)
        right_layout.setContentsMargins(0, 0, 0, 0)
        right_layout.addWidget(self.bars)
        right_layout.addWidget(self.readout)
        self.puppet_panel = PuppetPanel()
        self.puppet_panel.insertTab(0, self._build_takes_box(), "Takes")
        self.puppet_panel.setCurrentIndex(0)
        self.puppet_panel.changed.connect(self._on_puppet_changed)
        right_layout.addWidget(self.puppet_panel, 1)
        panes = QSplitter(Qt.Orientation.Horizontal)
        panes.addWidget(left)
        panes.addWidget(self.character_pane)
        panes.addWidget(right)
        panes.setStretchFactor(1, 1)
        panes.setSizes([300, 560, 400])
        layout = QVBoxLayout(self)
        layout.addLayout(top)
        layout.addWidget(panes, 1)
        self.setStyleSheet(CHECKED_BUTTON_STYLE)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)    # trigger keys (keyPressEvent)
        self._on_source_kind()
        self._fill_screens()

    def _build_takes_box(self) -> QGroupBox:
        box = QGroupBox("Takes")
        self.takes_list = QListWidget()
        self.takes_list.currentRowChanged.connect(lambda _row: self._update_take_buttons())
        self.replay_button = QPushButton("Replay")
        self.replay_button.clicked.connect(self.replay_selected)
        self.delete_button = QPushButton("Delete")
        self.delete_button.clicked.connect(self.delete_selected)
        self.export_button = QPushButton("Export")
        menu = QMenu(self.export_button)
        for kind, text in EXPORTS:
            menu.addAction(text, lambda k=kind: self.export_selected(k))
        self.export_button.setMenu(menu)
        self.export_background = QComboBox()
        self.export_background.setToolTip("What fills the character's transparent surround "
                                          "in exported videos, GIFs and PNGs")
        for text, value in EXPORT_BACKGROUNDS:
            self.export_background.addItem(text, value)
        buttons = QHBoxLayout()
        for b in (self.replay_button, self.delete_button, self.export_button, self.export_background):
            buttons.addWidget(b)
        layout = QVBoxLayout(box)
        layout.addWidget(self.takes_list, 1)
        layout.addLayout(buttons)
        return box

    def _fill_screens(self) -> None:
        self.screen_combo.clear()
        for i, screen in enumerate(OutputWindow.available_screens()):
            size = screen.geometry().size()
            self.screen_combo.addItem(f"Display {i + 1} ({size.width()}×{size.height()})", i)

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
        self._fill_character_combo()
        self._fill_takes()
        self._show_puppet()
        character = self._current_character()
        self.puppet_panel.set_swap_sets(character)     # for swap triggers
        if character is None:
            return
        levels = character.levels
        if levels != self._bar_levels:
            self.bars.set_regions([(r.name, r.muscles) for r in self.project.template.regions],
                                  levels)
        self._bar_levels = levels
        if self.live is not None:
            self._send_character(character)
        else:   # stopped: the character at rest, so the page shows what will perform
            self.character_pane.set_image(character.neutral)
            self.character_pane.set_caption(f"{character.name} — press Play")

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

    def keyPressEvent(self, event) -> None:  # noqa: N802
        if not self._trigger_key(event, True):
            super().keyPressEvent(event)

    def keyReleaseEvent(self, event) -> None:  # noqa: N802
        if not self._trigger_key(event, False):
            super().keyReleaseEvent(event)

    def _trigger_key(self, event, pressed: bool) -> bool:
        """A bound trigger key: sent to the live thread (auto-repeats ignored); True if bound."""
        if self.project is None:
            return False
        from PySide6.QtGui import QKeySequence
        key = QKeySequence(event.key()).toString().upper()
        from model.behaviours import Trigger
        bound = any(Trigger.from_dict(t).key == key
                    for t in self.project.settings.get("puppet", {}).get("triggers", []))
        if not bound:
            return False
        if not event.isAutoRepeat():
            self.pressed_triggers = (self.pressed_triggers | {key}) if pressed else (
                self.pressed_triggers - {key})
            if self.live is not None:
                self.live.trigger(key, pressed)
        return True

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
        worker.signals.finished.connect(lambda: self._loading.discard(name))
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

    def _fill_takes(self) -> None:
        try:
            takes = list_takes(self.project)
        except CoartError as err:
            self.report_error("Takes", err)
            takes = []
        current = self.selected_take_id()
        self.takes_list.blockSignals(True)
        self.takes_list.clear()
        for info in takes:
            frames = "with frames" if info.has_frames else "states only"
            item = QListWidgetItem(f"{info.name} — {info.frames} frames, "
                                   f"{info.duration:.1f} s, {frames}")
            item.setData(Qt.ItemDataRole.UserRole, info.id)
            self.takes_list.addItem(item)
            if info.id == current:
                self.takes_list.setCurrentItem(item)
        if self.takes_list.currentRow() < 0 and takes:
            self.takes_list.setCurrentRow(len(takes) - 1)
        self.takes_list.blockSignals(False)
        self._update_take_buttons()

    def selected_take_id(self) -> str | None:
        item = self.takes_list.currentItem()
        return item.data(Qt.ItemDataRole.UserRole) if item is not None else None

    def _update_take_buttons(self) -> None:
        has = self.selected_take_id() is not None
        for b in (self.replay_button, self.delete_button, self.export_button):
            b.setEnabled(has)

    # -- sources and playback ---------------------------------------------------------------
    def _on_source_kind(self, *_args) -> None:
        kind = self.source_combo.currentData()
        self.file_button.setVisible(kind == "file")
        self.camera_spin.setVisible(kind == "camera")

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
        return int(self.camera_spin.value())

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
        first, in a worker, when the cache does not hold it yet."""
        self.stop()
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
        self._start(AnalysisFeed(self.project, spec))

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

    # -- recording --------------------------------------------------------------------------
    @Slot(bool)
    def _on_record_toggled(self, recording: bool) -> None:
        if self.live is None:
            return
        if recording:
            self.live.start_recording(self.project.template.names(),
                                      self.keep_frames_check.isChecked())
            self.record_button.setText("■ Stop recording")
            return
        self.record_button.setText("● Record")
        recorder = self.live.stop_recording()
        if recorder is None or not len(recorder):
            return
        name = f"take_{len(list_takes(self.project)) + 1}"
        self._run(Worker(finish_take, recorder, name, callbacks=False), f"Storing {name}",
                  lambda outcome: self.undo_stack.push(AddTakeCommand(self.project, *outcome)))

    def _run(self, worker: Worker, title: str, on_done) -> Worker:
        worker.signals.returned.connect(on_done)
        worker.signals.errored.connect(lambda err: self.report_error(title, err))
        worker.signals.cancelled.connect(lambda: self.status_message.emit(f"{title}: cancelled"))
        run_with_progress(worker, title, self)
        return worker

    # -- takes ------------------------------------------------------------------------------
    def replay_selected(self) -> Worker | None:
        take_id = self.selected_take_id()
        if take_id is None:
            return None

        def start(take: Take) -> None:
            self.stop()
            self.replaying = take_id
            self._start(ReplayFeed(take, self.project.settings.get("puppet", {})))
        return self._run(Worker(load_take, self.project, take_id, callbacks=False),
                         "Loading the take", start)

    def delete_selected(self) -> None:
        take_id = self.selected_take_id()
        if take_id is None:
            return
        info = next(t for t in list_takes(self.project) if t.id == take_id)
        if self.replaying == take_id:
            self.stop()
        self.undo_stack.push(DeleteTakeCommand(self.project, info))

    def export_selected(self, kind: str) -> Worker | None:
        take_id, character = self.selected_take_id(), self._current_character()
        if take_id is None or character is None:
            return None
        info = next(t for t in list_takes(self.project) if t.id == take_id)
        out = self.dialogs.export_path(self, kind, f"{info.name.replace(' ', '_')}_{character.name}")
        if out is None:
            return None
        snapshot = character.duplicate(character.name)
        from model.background import parse_background
        background = parse_background(self.export_background.currentData(), default=None)

        def job(*, progress, cancel):
            take = load_take(self.project, take_id)
            # The user chose the target in a dialog: an earlier PNG sequence of ours there is
            # replaced (a folder holding anything else is still refused).
            return export_take(self.project, take, snapshot, kind, out, background=background,
                               force=True, progress=progress, cancel=cancel)
        return self._run(Worker(job), f"Exporting {info.name}",
                         lambda path: self.status_message.emit(f"Wrote {path}"))

    # -- OSC out ----------------------------------------------------------------------------
    @Slot(bool)
    def _on_osc_toggled(self, on: bool) -> None:
        from model.vmc import VmcSender, load_mapping
        old, self.vmc_sender = self.vmc_sender, None
        if on:
            try:
                self.vmc_sender = VmcSender(self.osc_host.text().strip(), self.osc_port.value(),
                                            load_mapping(self.project))
            except CoartError as err:
                self.osc_check.blockSignals(True)
                self.osc_check.setChecked(False)
                self.osc_check.blockSignals(False)
                self.report_error("OSC out", err)
        if self.live is not None:
            self.live.set_vmc_sender(self.vmc_sender)
        del old      # not closed here: the analysis thread may be sending its last frame with it
        self.osc_host.setEnabled(self.vmc_sender is None)
        self.osc_port.setEnabled(self.vmc_sender is None)

    # -- output window ----------------------------------------------------------------------
    @Slot(bool)
    def _on_output_toggled(self, shown: bool) -> None:
        if shown:
            self.output_window.show_on_screen(self.screen_combo.currentData())
            if self.last_result is not None:
                self.output_window.set_image(self.last_result.composite)
        else:
            self.output_window.hide()

    @Slot(int)
    def _on_surround_changed(self, _index: int) -> None:
        self.output_window.set_surround(self.surround_combo.currentData())
        if self.output_window.isVisible():      # transparency is chosen when a window is shown
            self.output_window.hide()
            self.output_window.show_on_screen(self.screen_combo.currentData())

    def hideEvent(self, event) -> None:  # noqa: N802
        # Playing for nobody costs both cores; the output window keeps it going.
        if self.live is not None and not self.output_window.isVisible():
            self.live.set_paused(True)
            self._update_play_button()
        super().hideEvent(event)
