"""A recorded take's sound (issue 15 §3): the part of the source's audio that belongs to the
take's frames, cut out when the take is stored, and a WAV of it for the export's muxer.

Each recorded frame has a time in the source (TakeRecorder.times: a video frame's index / fps,
a camera frame's read time against the microphone's start). Runs of consecutive frames (each
within half a frame period of where the run's clock puts it) take the source's sound from the run's first time for
the run's length, so a take that skipped frames, or looped the video, stays in sync frame by
frame: the take's sample k · rate / fps is what played when its frame k was shown.
"""
from __future__ import annotations

import wave
from pathlib import Path

import numpy as np

from model.errors import SourceError

MAX_TAKE_AUDIO_SAMPLES = 48000 * 60 * 60 * 4      # four hours at 48 kHz


def _av():
    try:
        import av
    except ImportError as err:
        raise SourceError(f"sound needs PyAV (pip install av): {err}") from None
    return av


def _start_seconds(stream) -> float:
    if stream is None or stream.start_time is None or stream.time_base is None:
        return 0.0
    return float(stream.start_time * stream.time_base)


def read_audio(path: str | Path) -> tuple[np.ndarray, int, float] | None:
    """The first audio track of `path` as int16 (samples, channels), its rate, and the time of
    its first sample on the file's video clock (0 for an audio-only file); None without sound."""
    av = _av()
    try:
        container = av.open(str(path))
    except (av.error.FFmpegError, OSError) as err:
        raise SourceError(f"{path}: cannot read its sound ({err})") from None
    with container:
        if not container.streams.audio:
            return None
        audio = container.streams.audio[0]
        video = container.streams.video[0] if container.streams.video else None
        rate = audio.rate or 48000
        layout = "mono" if (audio.codec_context.channels or 1) == 1 else "stereo"
        resampler = av.AudioResampler(format="s16", layout=layout, rate=rate)
        chunks, total = [], 0
        try:
            for frame in container.decode(audio):
                for out in resampler.resample(frame):
                    chunks.append(out.to_ndarray().reshape(-1, 1 if layout == "mono" else 2))
                    total += len(chunks[-1])
                if total > MAX_TAKE_AUDIO_SAMPLES:
                    raise SourceError(f"{path}: its sound is longer than a take may hold")
            for out in resampler.resample(None):
                chunks.append(out.to_ndarray().reshape(-1, 1 if layout == "mono" else 2))
        except av.error.FFmpegError as err:
            raise SourceError(f"{path}: its sound is damaged ({err})") from None
        start = _start_seconds(audio) - _start_seconds(video)
    channels = 1 if layout == "mono" else 2
    samples = np.concatenate(chunks) if chunks else np.zeros((0, channels), np.int16)
    return samples.astype(np.int16, copy=False), int(rate), start


def frame_runs(times: list[float], fps: float) -> list[tuple[int, int, float]]:
    """(first frame, frame count, source time of the first) of each run of consecutive frames."""
    runs: list[tuple[int, int, float]] = []
    period = 1.0 / fps
    for i, t in enumerate(times):
        if runs:
            first, count, start = runs[-1]
            if abs(t - (start + count * period)) <= 0.5 * period and t >= times[i - 1]:
                runs[-1] = (first, count + 1, start)
                continue
        runs.append((i, 1, float(t)))
    return runs


def take_audio(samples: np.ndarray, rate: int, start: float, times: list[float],
               fps: float) -> np.ndarray:
    """The take's sound from a source track (`samples` at `rate`, its first sample at source
    time `start`): per run of frames, the source's sound over the run (silence where the
    source has none), so take sample k·rate/fps lines up with take frame k."""
    channels = samples.shape[1]
    per_frame = rate / fps
    total = round(len(times) * per_frame)
    out = np.zeros((total, channels), np.int16)
    for first, count, t in frame_runs(times, fps):
        begin, end = round(first * per_frame), min(round((first + count) * per_frame), total)
        src = round((t - start) * rate)
        lo, hi = max(src, 0), min(src + end - begin, len(samples))
        if hi > lo:
            out[begin + lo - src:begin + hi - src] = samples[lo:hi]
    return out


def take_audio_from(path: str | Path, times: list[float], fps: float,
                    starts_at: float = 0.0) -> tuple[np.ndarray, int] | None:
    """The take's sound from the media file `path` (a video; or a microphone's WAV whose sample
    0 was at source time `starts_at`); None when it has no sound."""
    found = read_audio(path)
    if found is None:
        return None
    samples, rate, start = found
    return take_audio(samples, rate, start + starts_at, times, fps), rate


def write_wav(path: str | Path, samples: np.ndarray, rate: int) -> Path:
    """PCM 16-bit WAV (for the export's muxer, model.video_av's audio_source)."""
    path = Path(path)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(samples.shape[1])
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(np.ascontiguousarray(samples, "<i2").tobytes())
    return path
