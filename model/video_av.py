"""Video that plays everywhere, with alpha and sound, written with PyAV (FFmpeg).

The container is chosen by the file's suffix:

- ``.mp4``  H.264 (libx264), yuv420p in limited ("tv") range, AAC audio: browsers, QuickTime,
  editors and OBS play it. No alpha: RGBA frames are flattened over a background colour.
- ``.mov``  ProRes 4444 (prores_ks, yuva444p10le) with alpha, PCM audio: for compositing in
  editors. Without alpha, ProRes 422 HQ.
- ``.webm`` VP9 (libvpx-vp9) with alpha (yuva420p), Opus audio: for browsers and OBS.
- ``.mkv``  FFV1, lossless (gray or RGB): calibration recordings, which must not be re-encoded
  lossy before training.

When `audio_source` names a video with an audio track, its sound is re-encoded into the output
in sync with the frames: output frame i shows source frame i + `audio_offset_frames`, and the
audio written is the source's from that instant, cut to the video's length (a source that starts
its sound late, or ends early, is padded with silence). Video and audio are interleaved as they are written, so
nothing is buffered for the whole take.

GIF timing: GIF delays are in centiseconds, so 33.3 ms cannot be written; `gif_frame_plan`
gives delays alternating 30/40 ms (for 30 fps) whose running sum stays within 5 ms of the true
time, and drops frames above 50 fps, where browsers slow any delay under 20 ms to 100 ms.

Writing to the given path only; atomic rename and frame-count verification belong to the caller
(model.outputs). Every failure is a RenderError with one message naming the file.
"""
from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

from model.errors import CancelledError, RenderError
from model.imaging import over_colour

WHITE = (255, 255, 255)
Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


@dataclass(frozen=True)
class VideoFormat:
    """How one suffix is encoded."""
    suffix: str
    container: str           # FFmpeg muxer name
    codec: str
    pix_fmt: str
    alpha: bool              # the pixel format carries alpha
    audio_codec: str
    options: dict = field(default_factory=dict)
    container_options: dict = field(default_factory=dict)


MP4_H264 = VideoFormat(".mp4", "mp4", "libx264", "yuv420p", False, "aac",
                       {"crf": "18", "preset": "veryfast"}, {"movflags": "+faststart"})
MOV_PRORES_4444 = VideoFormat(".mov", "mov", "prores_ks", "yuva444p10le", True, "pcm_s16le",
                              {"profile": "4", "alpha_bits": "16"})
MOV_PRORES_422 = VideoFormat(".mov", "mov", "prores_ks", "yuv422p10le", False, "pcm_s16le",
                             {"profile": "3"})
# VP9 at "realtime" speed 8: about 7x faster than "good" speed 4 on flat cel-shaded drawings,
# at 1.5x the size; crf 24 keeps the ink lines clean.
_VP9_OPTIONS = {"crf": "24", "b": "0", "deadline": "realtime", "cpu-used": "8", "row-mt": "1",
                "auto-alt-ref": "0"}
WEBM_VP9_ALPHA = VideoFormat(".webm", "webm", "libvpx-vp9", "yuva420p", True, "libopus", _VP9_OPTIONS)
WEBM_VP9 = VideoFormat(".webm", "webm", "libvpx-vp9", "yuv420p", False, "libopus", _VP9_OPTIONS)
MKV_FFV1_GREY = VideoFormat(".mkv", "matroska", "ffv1", "gray", False, "flac", {"level": "3"})
MKV_FFV1_RGB = VideoFormat(".mkv", "matroska", "ffv1", "bgr0", False, "flac", {"level": "3"})

VIDEO_SUFFIXES = (".mp4", ".mov", ".webm", ".mkv")
ALPHA_SUFFIXES = (".mov", ".webm")


def video_format(path: str | Path, alpha: bool = False, grey: bool = False) -> VideoFormat:
    """The encoding for `path`'s suffix; RenderError for an unknown suffix or alpha in mp4/mkv."""
    suffix = Path(path).suffix.lower()
    if suffix == ".mp4":
        if alpha:
            raise RenderError(f"{path}: H.264 mp4 has no alpha channel; use .mov (ProRes 4444) "
                              f"or .webm (VP9) for a transparent background")
        return MP4_H264
    if suffix == ".mov":
        return MOV_PRORES_4444 if alpha else MOV_PRORES_422
    if suffix == ".webm":
        return WEBM_VP9_ALPHA if alpha else WEBM_VP9
    if suffix == ".mkv":
        if alpha:
            raise RenderError(f"{path}: the lossless .mkv recorder keeps no alpha")
        return MKV_FFV1_GREY if grey else MKV_FFV1_RGB
    raise RenderError(f"{path}: unknown video type {suffix or '(none)'!r}; "
                      f"use .mp4, .mov, .webm or .mkv")


def frame_rate(fps: float) -> Fraction:
    """fps as the exact fraction FFmpeg needs (29.97 -> 2997/100, 30000/1001 kept)."""
    if not (isinstance(fps, (int, float, Fraction)) and math.isfinite(fps) and fps > 0):
        raise RenderError(f"frame rate must be a positive number, got {fps!r}")
    return Fraction(fps).limit_denominator(1001)


def even_size(size: tuple[int, int]) -> tuple[int, int]:
    """(w, h) rounded up to even numbers: 4:2:0 chroma needs whole 2x2 blocks."""
    w, h = int(size[0]), int(size[1])
    return w + (w & 1), h + (h & 1)


def _as_channels(frame: np.ndarray, channels: int, background, where: str) -> np.ndarray:
    """uint8 frame with 1 (gray), 3 (RGB) or 4 (RGBA) channels from gray / RGB / RGBA."""
    frame = np.asarray(frame)
    if frame.dtype != np.uint8:
        frame = np.clip(frame, 0, 255).astype(np.uint8)
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    if frame.ndim == 2:
        if channels == 1:
            return frame
        rgb = np.repeat(frame[:, :, None], 3, axis=2)
        return rgb if channels == 3 else np.concatenate([rgb, np.full_like(frame[:, :, None], 255)], 2)
    if frame.ndim != 3 or frame.shape[2] not in (3, 4):
        raise RenderError(f"{where}: cannot write a frame of shape {frame.shape}")
    if channels == 4:
        if frame.shape[2] == 4:
            return frame
        return np.concatenate([frame, np.full(frame.shape[:2] + (1,), 255, np.uint8)], 2)
    rgb = over_colour(frame, background)
    if channels == 1:
        weights = np.array([0.299, 0.587, 0.114], np.float32)
        return np.clip(rgb.astype(np.float32) @ weights + 0.5, 0, 255).astype(np.uint8)
    return rgb


def _pad_to(frame: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Pad on the right/bottom to (w, h): edge pixels repeated; alpha padding is transparent."""
    h, w = frame.shape[:2]
    pad_w, pad_h = size[0] - w, size[1] - h
    if pad_w == 0 and pad_h == 0:
        return frame
    widths = ((0, pad_h), (0, pad_w)) + (((0, 0),) if frame.ndim == 3 else ())
    out = np.pad(frame, widths, mode="edge")
    if frame.ndim == 3 and frame.shape[2] == 4:
        out[h:, :, 3] = 0
        out[:, w:, 3] = 0
    return out


def _av():
    try:
        import av
    except ImportError as err:  # a broken install, not bad input; still one line
        raise RenderError(f"video writing needs PyAV (pip install av): {err}") from None
    return av


# ---- audio ---------------------------------------------------------------------------------

class _AudioTrack:
    """The source's first audio track re-encoded into the output, advanced with the video."""

    CHUNK = 1024

    def __init__(self, av, output, fmt: VideoFormat, source: Path, rate: Fraction, offset_frames: int):
        self.av = av
        self.input = av.open(str(source))
        try:
            self._setup(output, fmt, rate, offset_frames)
        except BaseException:
            self.input.close()
            raise

    def _setup(self, output, fmt: VideoFormat, rate: Fraction, offset_frames: int) -> None:
        av = self.av
        audio_in = self.input.streams.audio[0]
        video_in = self.input.streams.video[0] if self.input.streams.video else None
        sample_rate = 48000 if fmt.audio_codec == "libopus" else (audio_in.rate or 48000)
        channels = audio_in.codec_context.channels or 1
        layout = "mono" if channels == 1 else "stereo"
        self.stream = output.add_stream(fmt.audio_codec, rate=sample_rate)
        self.stream.layout = layout
        encoder_format = self.stream.codec_context.codec.audio_formats[0].name
        self.stream.format = encoder_format
        self.sample_rate = sample_rate
        self.time_base = Fraction(1, sample_rate)
        self.resampler = av.AudioResampler(format=encoder_format, layout=layout, rate=sample_rate)
        self.fifo = av.AudioFifo()
        self.format, self.layout = encoder_format, layout
        self.written = 0
        self.frame_size = 0
        # Where output time 0 lies in the source's audio: the source frame shown first.
        video_start = _start_seconds(video_in)
        audio_start = _start_seconds(audio_in)
        offset = video_start + offset_frames / float(rate) - audio_start
        self.skip = round(offset * sample_rate)
        if self.skip < 0:
            self._push(self._silence(-self.skip))
            self.skip = 0
        self.decoded = self.input.decode(audio_in)
        self.exhausted = False

    def _silence(self, samples: int):
        planar = self.format.endswith("p")
        channels = 1 if self.layout == "mono" else 2
        dtype = {"s16": np.int16, "s16p": np.int16, "flt": np.float32, "fltp": np.float32,
                 "s32": np.int32, "s32p": np.int32, "dbl": np.float64, "dblp": np.float64}[self.format]
        shape = (channels, samples) if planar else (1, samples * channels)
        frame = self.av.AudioFrame.from_ndarray(np.zeros(shape, dtype), format=self.format, layout=self.layout)
        frame.sample_rate = self.sample_rate
        return frame

    def _push(self, frame) -> None:
        frame.pts = None          # the fifo checks timestamps for continuity; ours are implicit
        self.fifo.write(frame)

    def _fill(self, wanted: int) -> None:
        """Decode until the fifo holds `wanted` samples (after the skip) or the source ends."""
        while not self.exhausted and self.fifo.samples < wanted + self.skip:
            try:
                frame = next(self.decoded)
            except StopIteration:
                self.exhausted = True
                for out in self.resampler.resample(None):
                    self._push(out)
                break
            for out in self.resampler.resample(frame):
                self._push(out)
            if self.skip and self.fifo.samples:
                dropped = min(self.skip, self.fifo.samples)
                self.fifo.read(dropped)
                self.skip -= dropped
        if self.exhausted:
            # The source's sound is shorter than the video: silence to the end, so the track
            # lasts as long as the picture (editors and players expect that).
            self.skip = 0
            if wanted > self.fifo.samples:
                self._push(self._silence(wanted - self.fifo.samples))

    def _encode(self, samples: int, output) -> None:
        frame = self.fifo.read(samples)
        if frame is None:
            return
        frame.pts = self.written
        frame.time_base = self.time_base
        output.mux(self.stream.encode(frame))
        self.written += frame.samples

    def advance_to(self, seconds: float, output) -> None:
        """Encode whole encoder frames of sound up to `seconds` of output time."""
        chunk = self.stream.codec_context.frame_size or self.CHUNK
        target = round(seconds * self.sample_rate)
        self._fill(target - self.written)
        while self.fifo.samples >= chunk and self.written + chunk <= target:
            self._encode(chunk, output)

    def finish(self, seconds: float, output) -> None:
        """Encode the rest up to exactly `seconds` (the video's length) and flush the encoder."""
        chunk = self.stream.codec_context.frame_size or self.CHUNK
        target = round(seconds * self.sample_rate)
        self._fill(target - self.written)
        while self.written < target and self.fifo.samples:
            self._encode(min(chunk, target - self.written, self.fifo.samples), output)
        output.mux(self.stream.encode(None))

    def close(self) -> None:
        self.input.close()


def _start_seconds(stream) -> float:
    if stream is None or stream.start_time is None or stream.time_base is None:
        return 0.0
    return float(stream.start_time * stream.time_base)


def has_audio(path: str | Path) -> bool:
    """True when `path` is a media file FFmpeg opens with at least one audio track."""
    av = _av()
    try:
        with av.open(str(path)) as container:
            return bool(container.streams.audio)
    except (av.error.FFmpegError, OSError, UnicodeDecodeError):
        return False


# ---- the writer ----------------------------------------------------------------------------

class VideoWriterAV:
    """Frames in, one encoded video out. Use as a context manager, or call close() (and abort()
    on failure, which leaves whatever was written for the caller to delete)."""

    def __init__(self, path: str | Path, fps: float, size: tuple[int, int], *, alpha: bool = False,
                 grey: bool = False, audio_source: str | Path | None = None,
                 audio_offset_frames: int = 0, background=WHITE, fmt: VideoFormat | None = None):
        self.path = Path(path)
        self.format = fmt or video_format(self.path, alpha=alpha, grey=grey)
        self.rate = frame_rate(fps)
        self.frame_size = (int(size[0]), int(size[1]))
        if self.frame_size[0] <= 0 or self.frame_size[1] <= 0:
            raise RenderError(f"{self.path}: frame size must be positive, got {size}")
        # Padded to even sizes for 4:2:0 and 4:2:2; the gray/RGB FFV1 recorder keeps it exact.
        self.size = even_size(self.frame_size) if self.format.codec != "ffv1" else self.frame_size
        self.channels = 4 if self.format.alpha else (1 if self.format.pix_fmt == "gray" else 3)
        self.background = background
        self.count = 0
        self._av = _av()
        self._audio: _AudioTrack | None = None
        self._closed = False
        try:
            self._open(audio_source, audio_offset_frames)
        except self._av.error.FFmpegError as err:
            self._discard()
            raise RenderError(f"{self.path}: cannot open a {self.format.codec} writer ({err})") from None
        except OSError as err:
            self._discard()
            raise RenderError(f"{self.path}: cannot write ({err.strerror or err})") from None
        except BaseException:
            self._discard()
            raise

    def _open(self, audio_source, audio_offset_frames: int) -> None:
        av, fmt = self._av, self.format
        self.container = None
        # PyAV opens the file only when the header is written: find a bad target now.
        if self.path.is_dir():
            raise RenderError(f"{self.path}: is a folder, not a video file")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.container = av.open(str(self.path), "w", format=fmt.container,
                                 options=dict(fmt.container_options))
        stream = self.container.add_stream(fmt.codec, rate=self.rate)
        stream.width, stream.height = self.size
        stream.pix_fmt = fmt.pix_fmt
        stream.codec_context.time_base = 1 / self.rate
        stream.options = dict(fmt.options)
        if fmt.codec == "prores_ks":
            stream.codec_context.thread_type = "AUTO"     # its alpha coding is the slow part
        if fmt.codec in ("libx264", "libvpx-vp9", "prores_ks"):
            # Tag what swscale writes (BT.601, limited "tv" range, not yuvj420p's full range),
            # so players do not guess.
            context = stream.codec_context
            context.color_range = 1                # AVCOL_RANGE_MPEG
            context.colorspace = 6                 # AVCOL_SPC_SMPTE170M (BT.601)
            context.color_primaries = 6            # AVCOL_PRI_SMPTE170M
            context.color_trc = 6                  # AVCOL_TRC_SMPTE170M
        self.stream = stream
        if audio_source is not None and _source_has_audio(av, audio_source):
            self._audio = _AudioTrack(av, self.container, fmt, Path(audio_source), self.rate,
                                      int(audio_offset_frames))

    @property
    def has_audio(self) -> bool:
        return self._audio is not None

    def write(self, frame: np.ndarray) -> None:
        """Append one gray (H, W), RGB or RGBA uint8 frame of the writer's frame size."""
        if self._closed:
            raise RenderError(f"{self.path}: writer already closed")
        img = _as_channels(frame, self.channels, self.background, str(self.path))
        if (img.shape[1], img.shape[0]) != self.frame_size:
            raise RenderError(f"{self.path}: frame {self.count} is {img.shape[1]}x{img.shape[0]}, "
                              f"the video is {self.frame_size[0]}x{self.frame_size[1]}")
        img = np.ascontiguousarray(_pad_to(img, self.size))
        av = self._av
        pixel_format = {1: "gray", 3: "rgb24", 4: "rgba"}[self.channels]
        try:
            vf = av.VideoFrame.from_ndarray(img, format=pixel_format)
            if self.format.codec == "ffv1":
                vf = vf.reformat(format=self.format.pix_fmt)
            vf.pts = self.count
            vf.time_base = 1 / self.rate
            self.container.mux(self.stream.encode(vf))
            self.count += 1
            if self._audio is not None:
                self._audio.advance_to(self.count / float(self.rate), self.container)
        except av.error.FFmpegError as err:
            raise RenderError(f"{self.path}: encoding frame {self.count} failed ({err})") from None
        except OSError as err:
            raise RenderError(f"{self.path}: cannot write ({err.strerror or err})") from None

    def close(self) -> None:
        """Flush the encoders and finish the file. RenderError when no frame was written."""
        if self._closed:
            return
        av = self._av
        try:
            if self.count == 0:
                raise RenderError(f"{self.path}: no frames to write")
            self.container.mux(self.stream.encode(None))
            if self._audio is not None:
                self._audio.finish(self.count / float(self.rate), self.container)
            self.container.close()
        except av.error.FFmpegError as err:
            self._discard()
            raise RenderError(f"{self.path}: finishing the video failed ({err})") from None
        except OSError as err:
            self._discard()
            raise RenderError(f"{self.path}: cannot write ({err.strerror or err})") from None
        except BaseException:
            self._discard()
            raise
        self._release_audio()
        self._closed = True

    def abort(self) -> None:
        """Stop without finishing the file (the caller removes it)."""
        self._discard()

    def _discard(self) -> None:
        self._closed = True
        self._release_audio()
        container = getattr(self, "container", None)
        if container is not None:
            try:
                container.close()
            except Exception:   # already broken: the file is discarded anyway
                pass

    def _release_audio(self) -> None:
        if self._audio is not None:
            self._audio.close()
            self._audio = None

    def __enter__(self) -> "VideoWriterAV":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _source_has_audio(av, path) -> bool:
    try:
        with av.open(str(path)) as container:
            return bool(container.streams.audio)
    except (av.error.FFmpegError, OSError) as err:
        raise RenderError(f"{path}: cannot read the sound of the source video ({err})") from None


def open_video_writer(path: str | Path, fps: float, size: tuple[int, int], *, alpha: bool = False,
                      audio_source: str | Path | None = None, audio_offset_frames: int = 0,
                      background=WHITE) -> VideoWriterAV:
    """A writer for `path` (.mp4 H.264 / .mov ProRes / .webm VP9 / .mkv FFV1) of `size` (w, h)."""
    return VideoWriterAV(path, fps, size, alpha=alpha, audio_source=audio_source,
                         audio_offset_frames=audio_offset_frames, background=background)


def write_video_av(path: str | Path, frames: Iterable[np.ndarray], fps: float, *,
                   alpha: bool | None = None, audio_source: str | Path | None = None,
                   audio_offset_frames: int = 0, background=WHITE,
                   progress: Progress = None, cancel: Cancel = None, total: int | None = None) -> int:
    """Write `frames` (RGB / RGBA / gray uint8, all one size) to `path`; returns the frame count.
    `alpha` None means: keep alpha when the format can (.mov, .webm) and frames are RGBA."""
    writer = None
    try:
        for frame in frames:
            if cancel is not None and cancel():
                raise CancelledError(f"writing {path} cancelled")
            if writer is None:
                keep_alpha = alpha if alpha is not None else (
                    frame.ndim == 3 and frame.shape[2] == 4 and Path(path).suffix.lower() in ALPHA_SUFFIXES)
                writer = VideoWriterAV(path, fps, (frame.shape[1], frame.shape[0]), alpha=keep_alpha,
                                       grey=frame.ndim == 2, audio_source=audio_source,
                                       audio_offset_frames=audio_offset_frames, background=background)
            writer.write(frame)
            if progress is not None and writer.count % 10 == 0:
                progress(writer.count / total if total else 0.0, f"frame {writer.count}")
        if writer is None:
            raise RenderError(f"{path}: no frames to write")
        writer.close()
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return writer.count


# ---- lossless calibration recordings -------------------------------------------------------

def write_lossless_video(path: str | Path, frames: Iterable[np.ndarray], fps: float, *,
                         progress: Progress = None, cancel: Cancel = None) -> int:
    """A calibration recording kept lossless: FFV1 in Matroska (.mkv), gray frames as gray8,
    colour as RGB. Returns the frame count."""
    path = Path(path)
    if path.suffix.lower() != ".mkv":
        raise RenderError(f"{path}: a lossless recording is written as .mkv (FFV1)")
    # Atomic: under a temporary name (same suffix, for the muxer) renamed when complete, so a
    # session video is never half a file.
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mkv", dir=path.parent)
        os.close(fd)
    except OSError as err:
        raise RenderError(f"{path}: cannot write ({err.strerror or err})") from None
    tmp = Path(tmp_name)
    try:
        count = write_video_av(tmp, frames, fps, progress=progress, cancel=cancel)
        os.replace(tmp, path)
    except OSError as err:
        raise RenderError(f"{path}: cannot write ({err.strerror or err})") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return count


def lossless_recorder(path: str | Path, fps: float, size: tuple[int, int], *, grey: bool = True) -> VideoWriterAV:
    """A streaming FFV1 writer for a live recording (camera frames one by one)."""
    path = Path(path)
    if path.suffix.lower() != ".mkv":
        raise RenderError(f"{path}: a lossless recording is written as .mkv (FFV1)")
    return VideoWriterAV(path, fps, size, grey=grey)


# ---- GIF -----------------------------------------------------------------------------------

GIF_MIN_DELAY_CS = 2     # browsers replace shorter delays with 100 ms


def gif_frame_plan(n_frames: int, fps: float) -> list[tuple[int, int]]:
    """(source frame index, duration in ms) for each GIF frame: frame i starts at the centisecond
    nearest i / fps, so the durations (multiples of 10 ms, alternating 30/40 for 30 fps) sum to
    the take's duration rounded to 10 ms; frames that would last under 20 ms are dropped."""
    rate = float(frame_rate(fps))
    if n_frames <= 0:
        return []
    starts = [round(i * 100.0 / rate) for i in range(n_frames)]
    end = max(round(n_frames * 100.0 / rate), GIF_MIN_DELAY_CS)
    kept: list[tuple[int, int]] = []      # (frame index, start cs)
    for i, start in enumerate(starts):
        if not kept or start - kept[-1][1] >= GIF_MIN_DELAY_CS:
            kept.append((i, start))
    while len(kept) > 1 and end - kept[-1][1] < GIF_MIN_DELAY_CS:
        kept.pop()          # the last frame would be too short: its predecessor lasts to the end
    bounds = [start for _, start in kept] + [end]
    return [(index, 10 * (bounds[k + 1] - bounds[k])) for k, (index, _) in enumerate(kept)]


def gif_durations(n_frames: int, fps: float) -> list[int]:
    """Per-frame GIF durations in ms for a take of `n_frames` at `fps` (fps <= 50: one per
    frame; above, see gif_frame_plan)."""
    return [duration for _, duration in gif_frame_plan(n_frames, fps)]


class LazyVideoWriter:
    """A VideoWriterAV opened on the first frame (whose size it takes), with the
    write(rgba) / close() protocol of the render writers: `LazyVideoWriter(path, fps)`.
    Alpha is kept where the format has it (.mov, .webm) unless `alpha` is False."""

    def __init__(self, path: str | Path, fps: float, *, alpha: bool | None = None,
                 audio_source: str | Path | None = None, audio_offset_frames: int = 0,
                 background=WHITE):
        self.path, self.fps = Path(path), fps
        self.alpha = alpha if alpha is not None else self.path.suffix.lower() in ALPHA_SUFFIXES
        self.audio_source, self.audio_offset_frames = audio_source, audio_offset_frames
        self.background = background
        self.writer: VideoWriterAV | None = None
        video_format(self.path, alpha=self.alpha)          # an unknown suffix fails now

    @property
    def count(self) -> int:
        return 0 if self.writer is None else self.writer.count

    def write(self, frame: np.ndarray) -> None:
        if self.writer is None:
            self.writer = VideoWriterAV(self.path, self.fps, (frame.shape[1], frame.shape[0]),
                                        alpha=self.alpha, audio_source=self.audio_source,
                                        audio_offset_frames=self.audio_offset_frames,
                                        background=self.background)
        self.writer.write(frame)

    def close(self) -> None:
        if self.writer is None:
            raise RenderError(f"{self.path}: no frames to write")
        self.writer.close()

    def abort(self) -> None:
        if self.writer is not None:
            self.writer.abort()
