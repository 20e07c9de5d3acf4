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

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PySide6.QtCore import QThread, Qt, Signal, Slot
from PySide6.QtWidgets import (QApplication, QCheckBox, QComboBox, QFileDialog, QGroupBox,
                               QHBoxLayout, QLabel, QListWidget, QListWidgetItem, QMenu,
                               QPushButton, QSpinBox, QSplitter, QVBoxLayout,
                               QWidget)

from app.pages.base import Page
from app.pages.character_commands import library_for
from app.pages.perform_commands import AddTakeCommand, DeleteTakeCommand
from app.workers import Worker, run_with_progress
from model.character import BUNDLED_DIR, Character, bundled_characters, level_of, load_character
from model.compositor import Compositor
from model.errors import CancelledError, CoartError, SourceError
from model.takes import (LED_STATUSES, Take, TakeRecorder, encode_take, info_for, list_takes, load_take,
                         write_take_csv, write_take_json)
from widgets.common import CHECKED_BUTTON_STYLE
from widgets.image_view import ImageView
from widgets.led_overlay import LedOverlay
from widgets.preview import OutputWindow, PreviewPane
from widgets.state_bars import StateBars

SPEEDS = (("1×", 1.0), ("½×", 0.5), ("2×", 2.0), ("As fast as possible", None))
SOURCES = (("demo", "Demo performance"), ("file", "Video file"), ("camera", "Camera"))
EXPORTS = (("mp4", "Video (mp4)…"), ("png", "PNG sequence with alpha…"), ("gif", "GIF…"),
           ("csv", "States CSV…"), ("json", "States JSON…"))
READOUT_INTERVAL_S = 0.25          # relaying out the readout text every frame costs time
VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"


# ---- what the analysis thread hands over (no Qt) -------------------------------------------

@dataclass
class LiveResult:
    index: int                       # frame index in the source / take
    frame: np.ndarray | None         # grayscale input (None: a take recorded without frames)
    normalised: np.ndarray | None    # float32 normalised frame, None when LEDs were lost
    state: np.ndarray                # float32 (16,)
    region_levels: list[tuple[int, int]]   # (muscle, level) per CR in template order
    leds: np.ndarray | None
    led_status: str | None
    composite: np.ndarray            # RGBA character
    read_time: float                 # perf_counter() when the frame was read


class AnalysisFeed:
    """Frames of a video or camera, analysed with the project's Analyzer."""

    paced = True                     # False for a live camera: take frames as they come

    def __init__(self, project, spec, loop: bool = True):
        self.project, self.spec, self.loop = project, spec, loop
        self.source = self.analyzer = None
        self.fps = 30.0

    def open(self) -> None:
        """In the analysis thread: open the source, build the analyzer (TrainingError when a
        CR is untrained)."""
        from model.frames import CameraSource, open_source
        self.analyzer = self.project.analyzer()
        self.source = open_source(self.spec, working_size=tuple(self.project.template.frame_size))
        self.fps = self.source.fps or 30.0
        self.paced = not isinstance(self.source, CameraSource)
        self.regions = self.project.template.names()

    def frames(self) -> Iterator[tuple[int, np.ndarray]]:
        while True:
            count = 0
            frames = iter(self.source) if self.paced else _newest_frames(self.source)
            for count, img in enumerate(frames, start=1):
                yield count - 1, img
            if not (self.loop and self.paced and count):
                return
            self.analyzer.reset()

    def process(self, index: int, img: np.ndarray, levels: int):
        result = self.analyzer.analyze_frame(img, index)
        pairs = [(s.muscle, level_of(s.intensity, levels) if s.muscle >= 0 else 0)
                 for s in (result.regions[n] for n in self.regions)]
        normalised = None if result.led_status == "lost" else self.analyzer.last_normalised
        return (result.state, pairs, self.analyzer.tracker.last_points, result.led_status,
                normalised)

    def close(self) -> None:
        if self.source is not None:
            self.source.close()


class ReplayFeed:
    """A recorded take, frame by frame at its fps (once)."""

    paced = True

    def __init__(self, take: Take):
        self.take = take
        self.fps = take.fps

    def open(self) -> None:
        pass

    def frames(self) -> Iterator[tuple[int, np.ndarray | None]]:
        frames = self.take.frames
        for i in range(len(self.take)):
            yield i, None if frames is None else frames[i]

    def process(self, index: int, img, levels: int):
        take = self.take
        state = take.states[index]
        pairs = [(m, level_of(float(state[m]), levels) if m >= 0 else 0)
                 for m in take.region_muscles[index].tolist()]
        return state, pairs, None, LED_STATUSES[int(take.led_status[index])], None

    def close(self) -> None:
        pass


def _newest_frames(source) -> Iterator[np.ndarray]:
    """A live camera through a grabber thread that keeps only the newest frame: frames that
    arrive while the analysis is busy are dropped instead of queueing in the driver."""
    newest: list[np.ndarray] = []
    arrived = threading.Condition()
    done = threading.Event()

    def grab() -> None:
        try:
            for frame in source:
                with arrived:
                    newest[:] = [frame]
                    arrived.notify()
                if done.is_set():
                    return
        finally:
            done.set()
            with arrived:
                arrived.notify()

    grabber = threading.Thread(target=grab, name="camera grabber", daemon=True)
    grabber.start()
    try:
        while True:
            with arrived:
                while not newest and not done.is_set():
                    arrived.wait()
                if not newest:
                    return
                frame = newest.pop()
            yield frame
    finally:
        done.set()


class LiveThread(QThread):
    """Analysis and compositing off the GUI thread; see the module docstring."""

    resultReady = Signal()
    failed = Signal(object)          # the exception
    ended = Signal()                 # the source ran out (a take, a non-looping video)

    def __init__(self, feed, character: Character, speed: float | None):
        super().__init__()
        self.feed = feed
        self.speed = speed
        self._lock = threading.Lock()
        self._compositor = None
        self._pending_character: Character | None = character
        self._result: LiveResult | None = None
        self._gui_waiting = False        # a resultReady is on its way to the GUI
        self._stop = threading.Event()
        self._paused = threading.Event()
        self._taken = threading.Event()      # the GUI took the newest result
        self._taken.set()
        self._recorder: TakeRecorder | None = None
        self.processed = 0
        self.skipped = 0

    # -- GUI side ---------------------------------------------------------------------------
    def set_character(self, character: Character) -> None:
        """Composite with `character` from the next frame (a snapshot: later edits of the
        original need another call)."""
        with self._lock:
            self._pending_character = character.duplicate(character.name)

    def take_result(self) -> LiveResult | None:
        with self._lock:
            result, self._result = self._result, None
            self._gui_waiting = False
            self._taken.set()
        return result

    @property
    def paused(self) -> bool:
        return self._paused.is_set()

    def set_paused(self, paused: bool) -> None:
        if paused:
            self._paused.set()
        else:
            self._paused.clear()

    def start_recording(self, regions, keep_frames: bool) -> None:
        with self._lock:
            self._recorder = TakeRecorder(regions, self.feed.fps, keep_frames)

    def stop_recording(self) -> TakeRecorder | None:
        with self._lock:
            recorder, self._recorder = self._recorder, None
        return recorder

    def stop(self) -> None:
        self._stop.set()
        self.wait()

    # -- thread side ------------------------------------------------------------------------
    def run(self) -> None:
        try:
            self.feed.open()
            self._loop()
        except CancelledError:
            pass
        except Exception as err:      # shown by the page: a CoartError as a message
            self.failed.emit(err)
        finally:
            self.feed.close()

    def _loop(self) -> None:
        start, position = time.perf_counter(), 0
        for index, img in self.feed.frames():
            if self._stop.is_set():
                return
            if self._paused.is_set():
                self._wait_while_paused()
                start, position = time.perf_counter(), 0   # resume from here, unhurried
            position += 1
            if self.speed is None:
                # As fast as possible, but no faster than the GUI shows: analysing frames
                # nobody sees would only take the GIL and a core from the GUI thread.
                if not self._wait_for_gui():
                    return
            elif self.feed.paced:
                lateness = (time.perf_counter() - start) * self.feed.fps * self.speed - position
                if lateness > 1.0:          # more than a frame behind: skip, do not queue
                    self.skipped += 1
                    continue
                if lateness < 0 and self._stop.wait(-lateness / (self.feed.fps * self.speed)):
                    return
            self._process(index, img)
        self.ended.emit()

    def _wait_for_gui(self) -> bool:
        """Until the GUI has taken the last result; False when asked to stop meanwhile."""
        while not self._taken.wait(0.05):
            if self._stop.is_set():
                return False
        return not self._stop.is_set()

    def _wait_while_paused(self) -> None:
        while self._paused.is_set() and not self._stop.wait(0.02):
            pass

    def _process(self, index: int, img) -> None:
        read_time = time.perf_counter()
        with self._lock:
            character, self._pending_character = self._pending_character, None
        if character is not None:
            self._compositor = Compositor(character)
        state, pairs, leds, status, normalised = self.feed.process(
            index, img, self._compositor.character.levels)
        composite = self._compositor.composite(state)
        result = LiveResult(index, img, normalised, state, pairs, leds, status, composite,
                            read_time)
        with self._lock:
            if self._recorder is not None:
                self._recorder.append(state, [m for m, _ in pairs], status or "lost",
                                      img if self._recorder.keep_frames else None)
            self._result = result
            self._taken.clear()
            notify, self._gui_waiting = not self._gui_waiting, True
        self.processed += 1
        if notify:
            self.resultReady.emit()


# ---- jobs for workers (no Qt) ---------------------------------------------------------------

def finish_take(recorder: TakeRecorder, name: str):
    """(TakeInfo, npz bytes) of a finished recording: slow with frames, run in a worker."""
    take = recorder.take(name)
    return info_for(take), encode_take(take)


def export_take(project, take: Take, character: Character, kind: str, out: Path, *,
                progress=None, cancel=None) -> Path:
    """Write a take as mp4 / PNG folder / GIF (rendered with `character`) or states CSV/JSON."""
    if kind == "csv":
        write_take_csv(take, out, project.template)
    elif kind == "json":
        write_take_json(take, out)
    else:
        from model.render import render_take
        render_take(project, character, out, states=take.states, fps=take.fps,
                    progress=progress, cancel=cancel)
    if progress is not None:
        progress(1.0, f"wrote {out}")
    return out


class PerformDialogs:
    """The questions the page asks (tests substitute answers)."""

    def open_video(self, parent: QWidget) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(parent, "Performance video", "", VIDEO_FILTER)
        return Path(path) if path else None

    def export_path(self, parent: QWidget, kind: str, suggested: str) -> Path | None:
        if kind == "png":
            folder = QFileDialog.getExistingDirectory(parent, "Folder for the PNG sequence")
            return Path(folder) / suggested if folder else None
        path, _ = QFileDialog.getSaveFileName(parent, f"Export take as {kind}",
                                              f"{suggested}.{kind}", f"{kind} (*.{kind})")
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
        self.screen_combo = QComboBox()
        self.output_button = QPushButton("Output window")
        self.output_button.setCheckable(True)
        self.output_button.toggled.connect(self._on_output_toggled)
        top = QHBoxLayout()
        for w in (QLabel("Source"), self.source_combo, self.file_button, self.camera_spin,
                  self.speed_combo, self.play_button, QLabel("Character"), self.character_combo,
                  self.record_button, self.keep_frames_check):
            top.addWidget(w)
        top.addStretch(1)
        top.addWidget(self.screen_combo)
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
        right_layout.addWidget(self._build_takes_box(), 1)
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
        buttons = QHBoxLayout()
        for b in (self.replay_button, self.delete_button, self.export_button):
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
        character = self._current_character()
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
                               self.speed_combo.currentData())
        self._played_character = (id(character), character.revision)
        self.live.resultReady.connect(self._on_result_ready)
        self.live.failed.connect(self._on_live_failed)
        self.live.ended.connect(self._on_live_ended)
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
            self.input_view.setImage(result.frame)
        self.led_overlay.setLeds(result.leds, result.led_status if result.leds is not None else None)
        self.normalised_pane.set_image(result.normalised)
        self.character_pane.set_image(result.composite)
        if self.output_window.isVisible():
            self.output_window.set_image(result.composite)
        self.bars.set_state(result.state, result.region_levels)
        self.last_result = result
        self.frames_shown += 1
        now = time.perf_counter()
        self.last_latency_ms = (now - result.read_time) * 1000.0
        if now - self._readout_time > READOUT_INTERVAL_S:
            self._readout_time = now
            what = "replaying" if self.replaying else "live"
            self.readout.setText(f"{what}: frame {result.index}, {self.character_pane.fps():.0f} fps "
                                 f"shown, latency {self.last_latency_ms:.0f} ms, "
                                 f"{self.live.skipped} skipped")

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
        name = f"take {len(list_takes(self.project)) + 1}"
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
            self._start(ReplayFeed(take))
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

        def job(*, progress, cancel):
            take = load_take(self.project, take_id)
            return export_take(self.project, take, snapshot, kind, out, progress=progress,
                               cancel=cancel)
        return self._run(Worker(job), f"Exporting {info.name}",
                         lambda path: self.status_message.emit(f"Wrote {path}"))

    # -- output window ----------------------------------------------------------------------
    @Slot(bool)
    def _on_output_toggled(self, shown: bool) -> None:
        if shown:
            self.output_window.show_on_screen(self.screen_combo.currentData())
            if self.last_result is not None:
                self.output_window.set_image(self.last_result.composite)
        else:
            self.output_window.hide()

    def hideEvent(self, event) -> None:  # noqa: N802
        # Playing for nobody costs both cores; the output window keeps it going.
        if self.live is not None and not self.output_window.isVisible():
            self.live.set_paused(True)
            self._update_play_button()
        super().hideEvent(event)
