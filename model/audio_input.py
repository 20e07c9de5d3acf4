"""Recording sound from a microphone while a take is recorded from a camera (PyAV / FFmpeg).

`MicrophoneRecorder(device).start(path)` opens the sound device (ALSA's "default", or a named
device such as "hw:1,0"), records on a thread of its own into a WAV file (PCM, lossless, any
editor reads it) and `stop()` finishes the file. The recording starts when `start` returns; its
`started_at` (time.monotonic) lets the caller align it with the first recorded frame, and
model.video_av then muxes it into an exported take (`audio_source=`, `audio_offset_frames=`).

A machine without a sound device gets one clear line (SourceError naming the device), never a
traceback. Any FFmpeg input works the same way: tests record from lavfi's tone generator
(`MicrophoneRecorder("sine=frequency=1000", input_format="lavfi")`), as the camera path is tested
with a video file.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

from model.errors import SourceError

DEFAULT_DEVICE = "default"
DEFAULT_INPUT_FORMAT = "alsa"


def _av():
    try:
        import av
    except ImportError as err:
        raise SourceError(f"sound recording needs PyAV (pip install av): {err}") from None
    return av


def sound_input_available(device: str = DEFAULT_DEVICE, input_format: str = DEFAULT_INPUT_FORMAT) -> bool:
    """True when the device opens (briefly): for enabling a microphone choice in the GUI."""
    av = _av()
    try:
        container = av.open(device, format=input_format, timeout=2.0)
    except (av.error.FFmpegError, OSError, ValueError):
        return False
    container.close()
    return True


class MicrophoneRecorder:
    """Records one sound device to a WAV file on a background thread."""

    def __init__(self, device: str = DEFAULT_DEVICE, input_format: str = DEFAULT_INPUT_FORMAT,
                 options: dict | None = None):
        self.device, self.input_format = device, input_format
        self.options = dict(options or {})
        self.path: Path | None = None
        self.started_at: float | None = None
        self.samples = 0
        self.sample_rate = 0
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, path: str | Path) -> None:
        """Open the device and begin recording into `path` (.wav). SourceError when the device
        cannot be opened."""
        av = _av()
        self.path = Path(path)
        try:
            source = av.open(self.device, format=self.input_format, options=self.options, timeout=5.0)
        except (av.error.FFmpegError, OSError, ValueError) as err:
            raise SourceError(f"no sound input {self.device!r} ({self.input_format}): "
                              f"{getattr(err, 'strerror', None) or err}") from None
        if not source.streams.audio:
            source.close()
            raise SourceError(f"sound input {self.device!r} ({self.input_format}) has no audio")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sink = av.open(str(self.path), "w", format="wav")
        except (av.error.FFmpegError, OSError) as err:
            source.close()
            raise SourceError(f"{self.path}: cannot write the sound recording ({err})") from None
        audio = source.streams.audio[0]
        self.sample_rate = audio.rate or 48000
        self.started_at = time.monotonic()
        self._thread = threading.Thread(target=self._run, args=(source, sink, audio), daemon=True,
                                        name="coart-microphone")
        self._thread.start()

    def _run(self, source, sink, audio) -> None:
        av = _av()
        try:
            out = sink.add_stream("pcm_s16le", rate=self.sample_rate)
            out.layout = "mono" if (audio.codec_context.channels or 1) == 1 else "stereo"
            resampler = av.AudioResampler(format="s16", layout=out.layout, rate=self.sample_rate)
            for frame in source.decode(audio):
                for converted in resampler.resample(frame):
                    converted.pts = self.samples
                    sink.mux(out.encode(converted))
                    self.samples += converted.samples
                if self._stop.is_set():
                    break
            sink.mux(out.encode(None))
        except (av.error.FFmpegError, OSError) as err:
            self.error = SourceError(f"sound input {self.device!r} failed while recording ({err})")
        finally:
            source.close()
            sink.close()

    @property
    def seconds(self) -> float:
        return self.samples / self.sample_rate if self.sample_rate else 0.0

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for a finite source to end by itself; True when the recording is complete."""
        if self._thread is None:
            return False
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def stop(self) -> Path:
        """Finish the WAV file and return its path; SourceError if recording failed."""
        if self._thread is None or self.path is None:
            raise SourceError("the sound recording was never started")
        self._stop.set()
        self._thread.join(timeout=10.0)
        if self.error is not None:
            raise self.error
        return self.path
