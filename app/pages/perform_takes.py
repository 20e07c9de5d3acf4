"""Perform page, the takes: the Takes tab (list, Replay / Delete / Export), recording a take
with its sound, replaying and exporting one. A mixin of PerformPage: it works on the page's
own attributes (live thread, project, undo stack, dialogs), so the page keeps every name."""
from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt, Slot
from PySide6.QtWidgets import (QHBoxLayout, QListWidget, QListWidgetItem, QMenu, QPushButton,
                               QVBoxLayout, QWidget)

from app.pages.perform_commands import AddTakeCommand, DeleteTakeCommand
from app.pages.perform_live import AnalysisFeed, ReplayFeed
from app.workers import Worker
from model.errors import CoartError
from model.take_export import ExportOptions, TakeSound, export_take, finish_take
from model.takes import Take, list_takes, load_take

EXPORTS = (("mp4", "Video (mp4, H.264)…"), ("mov", "Video with alpha (mov, ProRes 4444)…"),
           ("webm", "Video with alpha (webm, VP9)…"), ("png", "PNG sequence with alpha…"),
           ("gif", "GIF…"),
           ("csv", "States CSV…"), ("json", "States JSON…"),
           ("openface", "OpenFace action units (CSV)…"),
           ("openface_json", "OpenFace action units (JSON lines)…"))
EXPORT_SUFFIX = {"openface": "csv", "openface_json": "jsonl"}
VIDEO_EXPORTS = ("mp4", "mov", "webm", "png", "gif")     # rendered: the options dialog first


class PerformTakes:
    """The takes box and its handlers (mixed into PerformPage)."""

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
