"""The Capture page's machinery that is not the page itself: the guided session's clock
(CalibrationRun, a QTimer recording one frame per tick), saving a recording, and the worker
body that registers a whole source for the status strip (through model.registration).
The script and its proposed labels are the model's (model/calibration.py)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, QTimer, Signal, Slot

from model.calibration import Prompt, prompt_at, script_length
from model.errors import SourceError
from model.frames import FrameSource, open_source
from model.leds import LedParams
from model.registration import LedRegistrar, Registrar, Track, track_frames


class CalibrationRun(QObject):
    """The guided session's clock: every tick records one frame from the camera and advances
    the script by one frame. `interval_ms` is one frame period for a real camera; tests run it
    faster with a video standing in for the camera."""

    prompt_changed = Signal(object, int)   # (Prompt, frames left in this step)
    finished = Signal(object)              # the recorded frames, uint8 (n, h, w)

    def __init__(self, source: FrameSource, script: list[Prompt], interval_ms: int,
                 parent: QObject | None = None):
        super().__init__(parent)
        self.source = source
        self.script = script
        self.total = script_length(script)
        self.frames: list[np.ndarray] = []
        self.timer = QTimer(self)
        self.timer.setInterval(max(1, int(interval_ms)))
        self.timer.timeout.connect(self._tick)

    def start(self) -> None:
        self.timer.start()

    def stop(self) -> None:
        """End early: the complete steps recorded so far are kept."""
        self.timer.stop()
        self.finished.emit(self._recording())

    def _recording(self) -> np.ndarray:
        return np.stack(self.frames) if self.frames else np.zeros((0, 1, 1), np.uint8)

    @Slot()
    def _tick(self) -> None:
        try:
            frame = self.source.read(len(self.frames))
        except SourceError:
            self.stop()  # the camera went away: keep what was recorded
            return
        self.frames.append(frame)
        n = len(self.frames)
        if n >= self.total:
            self.timer.stop()
            self.finished.emit(self._recording())
            return
        prompt = prompt_at(self.script, n)
        self.prompt_changed.emit(prompt, prompt.end - n + 1)


def write_recording(frames: np.ndarray, fps: float, folder: Path, params: LedParams,
                    neutral: int) -> tuple[Path, np.ndarray | None]:
    """Save a recorded session lossless (FFV1 .mkv: training must see the camera's pixels, not
    a lossy re-encoding); (path, LEDs of its neutral frame or None)."""
    from model.video_av import write_lossless_video
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "calibration.mkv"
    write_lossless_video(path, frames, fps)
    return path, LedRegistrar(params).update(frames[neutral], neutral).points


def track_source(spec: Any, working_size: tuple[int, int], registrar: Registrar, *,
                  progress=None, cancel=None) -> Track:
    """Worker body: register every frame of `spec`, opened here so the GUI's own reader is
    untouched."""
    source = open_source(spec, working_size=working_size)
    try:
        return track_frames(registrar, iter(source), count=len(source), progress=progress,
                            cancel=cancel)
    finally:
        if source is not spec:
            source.close()
