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

from PySide6.QtCore import QObject, Qt, Signal, Slot
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (QApplication, QCheckBox, QComboBox, QDialog, QFileDialog,
                               QHBoxLayout, QLabel, QLineEdit, QListWidget, QListWidgetItem, QMenu,
                               QMessageBox, QPushButton, QSpinBox, QSplitter, QVBoxLayout,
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
from model.cameras import NO_CAMERA, list_cameras
from model.take_export import ExportOptions, TakeSound, export_take, finish_take
from model.takes import Take, list_takes, load_take
from widgets.common import CHECKED_BUTTON_STYLE
from widgets.flow_layout import FlowLayout, row_widget as _row, scrolled
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.preview import OutputWindow, PreviewPane
from widgets.state_bars import StateBars

SPEEDS = (("1×", 1.0), ("½×", 0.5), ("2×", 2.0), ("As fast as possible", None))
SOURCES = (("demo", "Demo performance"), ("file", "Video file"), ("camera", "Camera"))
EXPORTS = (("mp4", "Video (mp4, H.264)…"), ("mov", "Video with alpha (mov, ProRes 4444)…"),
           ("webm", "Video with alpha (webm, VP9)…"), ("png", "PNG sequence with alpha…"),
           ("gif", "GIF…"),
           ("csv", "States CSV…"), ("json", "States JSON…"),
           ("openface", "OpenFace action units (CSV)…"),
           ("openface_json", "OpenFace action units (JSON lines)…"))
EXPORT_SUFFIX = {"openface": "csv", "openface_json": "jsonl"}
DEFAULT_OSC_PORT = 39539           # the usual VMC receiver port
VIDEO_EXPORTS = ("mp4", "mov", "webm", "png", "gif")     # rendered: the options dialog first
STALE_BANNER_STYLE = ("QLabel#staleBanner { background: #5a4410; color: #ffe6a8; "
                      "border: 1px solid #c9962b; padding: 4px; }")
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

    def export_options(self, parent: QWidget, kind: str, options: ExportOptions,
                       character_size: tuple[int, int]) -> ExportOptions | None:
        """Size, frame rate and background of a rendered export (None: cancelled)."""
        from app.pages.perform_export import ExportOptionsDialog
        dialog = ExportOptionsDialog(parent, kind, options, character_size)
        return dialog.options() if dialog.exec() == QDialog.DialogCode.Accepted else None

    def confirm_stale(self, parent: QWidget, stale: dict[str, str]) -> bool:
        """Play although some CRs' models are out of date?"""
        lines = "\n".join(f"• {name}: {why}" for name, why in stale.items())
        answer = QMessageBox.question(
            parent, "Models out of date",
            f"These CRs were trained on something that has changed since:\n{lines}\n\n"
            "They may show the wrong states. Retrain them on Train, or play anyway?",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.No)
        return answer == QMessageBox.StandardButton.Yes


class _MidiBridge(QObject):
    """Carries MIDI note events from mido's thread to the page (a queued signal)."""
    event = Signal(str, bool)


# ---- the page -------------------------------------------------------------------------------

class PerformPage(Page):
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
        self.osc_check = QCheckBox("OSC out")
        self.osc_check.toggled.connect(self._on_osc_toggled)
        self.osc_host = QLineEdit("127.0.0.1")
        self.osc_host.setMaximumWidth(120)
        self.osc_port = QSpinBox()
        self.osc_port.setRange(1, 65535)
        self.osc_port.setValue(DEFAULT_OSC_PORT)
        self.vmc_sender = None
        self.surround_combo = QComboBox()
        for text, value in OUTPUT_SURROUNDS:
            self.surround_combo.addItem(text, value)
        self.surround_combo.currentIndexChanged.connect(self._on_surround_changed)
        self.screen_combo = QComboBox()
        self.output_button = QPushButton("Output window")
        self.output_button.setCheckable(True)
        self.output_button.toggled.connect(self._on_output_toggled)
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

    def _build_takes_box(self) -> QWidget:
        box = QWidget()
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
        buttons = QHBoxLayout()
        for b in (self.replay_button, self.delete_button, self.export_button):
            buttons.addWidget(b)
        buttons.addStretch(1)
        layout = QVBoxLayout(box)
        layout.setContentsMargins(4, 4, 4, 4)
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
            self.apply_trigger(key, pressed)
        return True

    @Slot(str, bool)
    def apply_trigger(self, key: str, pressed: bool) -> None:
        """A trigger key (keyboard or "MIDI:<note>") went down / up."""
        self.pressed_triggers = (self.pressed_triggers | {key}) if pressed else (
            self.pressed_triggers - {key})
        if self.live is not None:
            self.live.trigger(key, pressed)

    def _bound_midi(self) -> bool:
        from model.midi_input import is_midi_key
        triggers = self.project.settings.get("puppet", {}).get("triggers", [])
        return any(is_midi_key(str(t.get("key", ""))) for t in triggers if isinstance(t, dict))

    def _open_midi(self) -> None:
        """While playing with a MIDI trigger bound: notes from the first MIDI input fire it
        (no backend or device: the Triggers tab's line says so)."""
        from model.midi_input import MidiTriggerInput, MidiUnavailable
        if self.midi is not None or not self._bound_midi():
            return
        midi = MidiTriggerInput(self._midi_bridge.event.emit, open_input=self._midi_opener)
        try:
            name = midi.open()
        except MidiUnavailable as err:
            self.puppet_panel.midi_label.setText(str(err))
            return
        self.midi = midi
        self.puppet_panel.midi_label.setText(f"MIDI: listening on {name}")

    def _close_midi(self) -> None:
        midi, self.midi = self.midi, None
        if midi is not None:
            midi.close()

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

    # -- recording --------------------------------------------------------------------------
    @Slot(bool)
    def _on_record_toggled(self, recording: bool) -> None:
        if self.live is None:
            return
        if recording:
            self._sound = self._start_sound()
            self.live.start_recording(self.project.template.names(),
                                      self.keep_frames_check.isChecked())
            self.record_button.setText("■ Stop recording")
            return
        self.record_button.setText("● Record")
        recorder = self.live.stop_recording()
        sound = self._stop_sound()
        if recorder is None or not len(recorder):
            return
        name = f"take_{len(list_takes(self.project)) + 1}"
        self._run(Worker(finish_take, recorder, name, sound, callbacks=False), f"Storing {name}",
                  lambda outcome: self.undo_stack.push(AddTakeCommand(self.project, *outcome)))

    def _toggle_record(self) -> None:
        if self.record_button.isEnabled():
            self.record_button.toggle()

    def _start_sound(self) -> TakeSound | None:
        """Where the take's sound comes from: the video file played, or the chosen microphone
        for a camera (recorded into a WAV while the take records)."""
        feed = getattr(self.live, "feed", None)
        if isinstance(feed, AnalysisFeed) and not feed.camera:
            return TakeSound(Path(feed.spec)) if isinstance(feed.spec, (str, Path)) else None
        choice = self.microphone_combo.currentData()
        if not isinstance(feed, AnalysisFeed) or choice is None:
            return None
        import tempfile
        from model.audio_input import MicrophoneRecorder
        device, input_format = choice
        folder = Path(tempfile.mkdtemp(prefix="coart-take-sound-"))
        self.microphone = MicrophoneRecorder(device, input_format)
        try:
            self.microphone.start(folder / "sound.wav")
        except CoartError as err:
            self.microphone = None
            self.source_line.setText(f"{err}: the take is recorded without sound")
            self.source_line.show()
            return None
        return None     # the start time is known now; the file when it is stopped

    def _stop_sound(self) -> TakeSound | None:
        sound, self._sound = self._sound, None
        microphone, self.microphone = self.microphone, None
        if microphone is None:
            return sound
        try:
            return TakeSound(microphone.stop(), starts_at=microphone.started_at)
        except CoartError as err:
            self.status_message.emit(f"{err}: the take is kept without sound")
            return None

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
        size = fps = background = None
        if kind in VIDEO_EXPORTS:
            options = self.dialogs.export_options(
                self, kind, ExportOptions(self.export_options.size, info.fps,
                                          self.export_options.background), character.size)
            if options is None:
                return None
            try:
                size, fps, background = options.parsed()
            except CoartError as err:
                self.report_error("Export", err)
                return None
            self.export_options = options
        out = self.dialogs.export_path(self, kind, f"{info.name.replace(' ', '_')}_{character.name}")
        if out is None:
            return None
        snapshot = character.duplicate(character.name)

        def job(*, progress, cancel):
            take = load_take(self.project, take_id)
            # The user chose the target in a dialog: an earlier PNG sequence of ours there is
            # replaced (a folder holding anything else is still refused).
            return export_take(self.project, take, snapshot, kind, out, background=background,
                               size=size, fps=fps, force=True, progress=progress, cancel=cancel)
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
            # Full screen only on another display than the studio's: on a single display it
            # would cover the studio (Esc or double-click still toggles full screen).
            screen = self.screen_combo.currentData()
            target = self.output_window.resolve_screen(screen)
            self.output_window.show_on_screen(screen, full_screen=target is not self.screen())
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


def _default_microphones() -> list[tuple[str, str, str]]:
    """The system's default sound input when it opens (ALSA), else none."""
    from model.audio_input import DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT, sound_input_available
    try:
        if sound_input_available(DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT):
            return [("Default microphone", DEFAULT_DEVICE, DEFAULT_INPUT_FORMAT)]
    except CoartError:
        pass
    return []
