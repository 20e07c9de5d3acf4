"""Frame sources: one interface over a video file, an image folder, a camera and an in-memory array.

Every source yields grayscale ``uint8 (h, w)`` frames at the *working size*: colour becomes
grayscale, and a native size other than the working width is scaled to it with the aspect kept
(``scale = working_w / native_w``; native coordinates = working coordinates / ``scale``).
Anything that cannot be opened or read raises :class:`model.errors.SourceError` naming the path.

    src = open_source("take1.mp4")        # or a folder, 0 / "camera:0", an (N, H, W[, 3]) array
    for frame in src: ...                 # fast sequential decoding
    frame = src.read(120)                 # random access (not for a live camera)
    write_video("out.mp4", frames, fps=30)
"""
from __future__ import annotations

import math
import os
import queue
import re
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import cv2
import numpy as np

from model.errors import SourceError
from model.fileio import (MAX_IMAGE_PIXELS, TOO_MANY_PIXELS, check_regular_file, image_size,
                          read_regular_bytes, too_many_pixels)

WORKING_SIZE = (320, 240)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
DEFAULT_FPS = 30.0
# Reading forward by decoding is cheaper than a container seek for short hops.
MAX_FORWARD_SKIP = 48
MAX_FPS = 1000.0
MAX_FRAME_SIDE = 16384


def working_shape(native_size: tuple[int, int], working_size: tuple[int, int]) -> tuple[tuple[int, int], float]:
    """Working (w, h) and scale for a native (w, h): scaled to the working width, aspect kept."""
    native_w, native_h = native_size
    if native_size == tuple(working_size):
        return (native_w, native_h), 1.0
    scale = working_size[0] / native_w
    return (working_size[0], max(1, round(native_h * scale))), scale


def to_working_grey(frame: np.ndarray, size: tuple[int, int], colour_order: str = "RGB") -> np.ndarray:
    """Grayscale uint8 at `size` (w, h) from a gray / RGB(A) / BGR(A) frame of any size."""
    if frame.dtype != np.uint8:
        frame = np.clip(frame, 0, 255).astype(np.uint8)
    if frame.ndim == 3:
        channels = frame.shape[2]
        if channels == 1:
            frame = frame[:, :, 0]
        else:
            code = {("RGB", 3): cv2.COLOR_RGB2GRAY, ("RGB", 4): cv2.COLOR_RGBA2GRAY,
                    ("BGR", 3): cv2.COLOR_BGR2GRAY, ("BGR", 4): cv2.COLOR_BGRA2GRAY}[(colour_order, channels)]
            frame = cv2.cvtColor(frame, code)
    h, w = frame.shape
    if (w, h) != tuple(size):
        shrinking = w > size[0]
        frame = cv2.resize(frame, tuple(size), interpolation=cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR)
    return np.ascontiguousarray(frame)


class FrameSource:
    """Common interface. Subclasses set size, scale, fps, count and implement read/__iter__/close."""

    size: tuple[int, int]
    scale: float
    fps: float
    count: int | None
    name: str

    def __len__(self) -> int:
        if self.count is None:
            raise TypeError(f"{self.name} is a live source with no length; use .count (None)")
        return self.count

    def read(self, i: int) -> np.ndarray:
        raise NotImplementedError

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self)):
            yield self.read(i)

    def close(self) -> None:
        """Release the underlying device or file; the default holds nothing."""

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _check_index(self, i: int) -> int:
        if not isinstance(i, (int, np.integer)) or not 0 <= i < len(self):
            raise SourceError(f"frame {i} is outside {self.name} ({len(self)} frames)")
        return int(i)


class ArraySource(FrameSource):
    """Frames held in memory: (N, H, W) gray or (N, H, W, 3|4) RGB(A), any numeric dtype."""

    def __init__(self, frames: np.ndarray, working_size: tuple[int, int] = WORKING_SIZE,
                 fps: float = DEFAULT_FPS, name: str = "in-memory frames"):
        frames = np.asarray(frames)
        self.name = name
        if frames.ndim not in (3, 4) or (frames.ndim == 4 and frames.shape[3] not in (1, 3, 4)):
            raise SourceError(f"{name}: expected (N, H, W) or (N, H, W, 3) frames, got shape {frames.shape}")
        if frames.shape[0] == 0:
            raise SourceError(f"{name} holds zero frames")
        self._frames = frames
        self.size, self.scale = working_shape((frames.shape[2], frames.shape[1]), working_size)
        self.fps = float(fps)
        self.count = frames.shape[0]

    def read(self, i: int) -> np.ndarray:
        return to_working_grey(self._frames[self._check_index(i)], self.size)


def natural_key(path: Path) -> list:
    """Sort key so that frame2.png comes before frame10.png."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


class ImageFolderSource(FrameSource):
    """The images of a folder (png/jpg/bmp/tif) in natural order, or a single image file."""

    def __init__(self, path: str | os.PathLike, working_size: tuple[int, int] = WORKING_SIZE,
                 fps: float = DEFAULT_FPS):
        path = Path(path)
        self.name = str(path)
        if path.is_dir():
            files = [p for p in path.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
            if not files:
                raise SourceError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in folder {path}")
            self._files = sorted(files, key=natural_key)
        elif path.exists():
            self._files = [check_regular_file(path, SourceError, "an image")]
        else:
            raise SourceError(f"image folder {path} does not exist")
        first = self._load(self._files[0])
        self._native_shape = first.shape
        self.size, self.scale = working_shape((first.shape[1], first.shape[0]), working_size)
        self.fps = float(fps)
        self.count = len(self._files)

    @staticmethod
    def _load(file: Path) -> np.ndarray:
        # imdecode from bytes: cv2.imread cannot open non-ASCII paths on every platform.
        # Regular files only (a FIFO would block), and the pixel count is read from the header
        # before decoding (a small PNG can claim gigapixels).
        raw = read_regular_bytes(file, SourceError, "an image", 1 << 31)
        size = image_size(raw)
        if size is None and raw:
            raise SourceError(f"cannot decode image {file}")
        if too_many_pixels(size):
            shown = "" if size == TOO_MANY_PIXELS else f"{size[0]}x{size[1]} pixels, "
            raise SourceError(f"image {file} is {shown}more than the {MAX_IMAGE_PIXELS} pixels "
                              "allowed")
        data = np.frombuffer(raw, np.uint8)
        img = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data.size else None
        if img is None:
            raise SourceError(f"cannot decode image {file}")
        return img

    def read(self, i: int) -> np.ndarray:
        file = self._files[self._check_index(i)]
        img = self._load(file)
        if img.shape != self._native_shape:
            raise SourceError(f"image {file} is {img.shape[1]}x{img.shape[0]}, but the first image of "
                              f"{self.name} is {self._native_shape[1]}x{self._native_shape[0]}")
        return to_working_grey(img, self.size)

    @property
    def files(self) -> list[Path]:
        return list(self._files)


def _open_capture(target: str | int, name: str, *, decoder_threads: int = 0) -> cv2.VideoCapture:
    """`decoder_threads` 0: the backend's choice (FFmpeg: one per core)."""
    cap = (cv2.VideoCapture(target, cv2.CAP_ANY, [cv2.CAP_PROP_N_THREADS, decoder_threads])
           if decoder_threads else cv2.VideoCapture(target))
    if not cap.isOpened():
        cap.release()
        raise SourceError(f"cannot open {name}")
    return cap


# Grey from a decoder's luma plane Y, as OpenCV's decoder gives it through BGR for a pixel
# without colour: video ("limited") range, floor((Y - 16)·255/219) clipped (equal on every
# level, tests/test_frames_luma.py), or full range (JPEG's), unchanged.
LIMITED_RANGE_GREY = np.clip(np.floor((np.arange(256) - 16) * 255 / 219), 0, 255).astype(np.uint8)
FULL_RANGE_GREY = np.arange(256, dtype=np.uint8)


def luma_to_grey_lut(plane: np.ndarray | None, grey: np.ndarray) -> np.ndarray | None:
    """The LUT taking the luma `plane` of a frame to that frame's `grey` exactly, None if
    neither range does (a frame with colour, or no luma plane)."""
    if plane is None or plane.dtype != np.uint8 or plane.shape != grey.shape:
        return None
    for lut in (LIMITED_RANGE_GREY, FULL_RANGE_GREY):
        if np.array_equal(cv2.LUT(plane, lut), grey):
            return lut
    return None


class _OpenCvWarningsOff:
    """While any holder is inside, OpenCV logs errors only: it warns that a YUV frame comes
    as its luma plane on the first read that lets it log, so reading planes keeps it off (a
    count, so that readers on several threads restore the level once, when the last leaves)."""

    def __init__(self):
        self._lock, self._holders, self._level = threading.Lock(), 0, None

    def __enter__(self):
        with self._lock:
            if self._holders == 0:
                self._level = cv2.utils.logging.getLogLevel()
                cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
            self._holders += 1

    def __exit__(self, *exc):
        with self._lock:
            self._holders -= 1
            if self._holders == 0:
                cv2.utils.logging.setLogLevel(self._level)


_opencv_warnings_off = _OpenCvWarningsOff()


# Frames up to this size are decoded by one thread when read in order (see VideoFileSource).
SMALL_VIDEO_PIXELS = 640 * 480

# Frames a reader thread hands over at once, and chunks it may decode ahead: one queue
# hand-over per frame costs more than the GIL-free decode it overlaps at 320x240.
PREFETCH_CHUNK = 8
PREFETCH_CHUNKS = 4
# How often a reader blocked on a full queue looks whether its consumer stopped.
PREFETCH_PUT_TIMEOUT_S = 0.1


def prefetched(frames: Callable[[], Iterator[np.ndarray]]) -> Iterator[np.ndarray]:
    """The frames of `frames()` in order, produced on a reader thread a few chunks ahead. The
    thread stops when the consumer does (the generator closed or dropped); an error in it is
    raised in the consumer."""
    chunks: queue.Queue = queue.Queue(maxsize=PREFETCH_CHUNKS)
    stop = threading.Event()
    end = object()

    def hand_over(item) -> bool:
        while not stop.is_set():
            try:
                chunks.put(item, timeout=PREFETCH_PUT_TIMEOUT_S)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        try:
            chunk = []
            for frame in frames():
                chunk.append(frame)
                if len(chunk) == PREFETCH_CHUNK:
                    if not hand_over(chunk):
                        return
                    chunk = []
                if stop.is_set():
                    return
            if chunk and not hand_over(chunk):
                return
            hand_over(end)
        except BaseException as error:  # handed to the consumer, raised there
            hand_over(error)

    def consume() -> Iterator[np.ndarray]:
        reader = threading.Thread(target=read, name="frame-reader", daemon=True)
        reader.start()
        try:
            while True:
                item = chunks.get()
                if item is end:
                    return
                if isinstance(item, BaseException):
                    raise item
                yield from item
        finally:
            stop.set()
            # A reader blocked on a full queue would wait out its put's timeout (measured:
            # 100 ms added to every analysis stopped before the video's end); taking the
            # chunks frees it at once.
            while reader.is_alive():
                _drain(chunks)
                reader.join(timeout=0.01)

    return consume()


def _drain(chunks: queue.Queue) -> None:
    try:
        while True:
            chunks.get_nowait()
    except queue.Empty:
        pass


class VideoFileSource(FrameSource):
    """A video file through cv2.VideoCapture: random access by seeking, fast sequential iteration."""

    def __init__(self, path: str | os.PathLike, working_size: tuple[int, int] = WORKING_SIZE):
        path = Path(path)
        self.name = str(path)
        if not path.exists():
            raise SourceError(f"video {path} does not exist")
        check_regular_file(path, SourceError, "a video")   # a FIFO would hang the decoder
        self._path = path
        self._lock = threading.Lock()
        self._cap = _open_capture(str(path), f"video {path}")
        ok, first = self._cap.read()
        if not ok or first is None:
            self._cap.release()
            raise SourceError(f"video {path} has no readable frames")
        if max(first.shape[:2]) > MAX_FRAME_SIDE or first.shape[0] * first.shape[1] > MAX_IMAGE_PIXELS:
            self._cap.release()
            raise SourceError(f"video {path}: frames of {first.shape[1]}x{first.shape[0]} are "
                              f"larger than the {MAX_IMAGE_PIXELS} pixels allowed")
        self._next = 1  # index of the frame the capture decodes next
        reported = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.count = reported if reported > 0 else self._count_by_decoding()
        fps = self._cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and np.isfinite(fps) and fps > 0 else DEFAULT_FPS
        self._source_shape = (first.shape[1], first.shape[0])
        # The first frame's grey at its own size, until the first sequential read has decided
        # whether the luma plane gives it (_sequential_capture); then the decision is kept.
        self._first_grey: np.ndarray | None = to_working_grey(first, self._source_shape, colour_order="BGR")
        self._luma_grey: np.ndarray | None = None
        self.size, self.scale = working_shape(self._source_shape, working_size)
        self._working_size = working_size

    def _sequential_decoder_threads(self) -> int:
        """One decoder thread up to SMALL_VIDEO_PIXELS a frame: there its consumer (analysis,
        rendering) costs as much as decoding, so the reader thread and the consumer fill two
        cores and FFmpeg's frame threads only compete with them (measured: decode CPU 0.54 →
        0.34 ms a 320x240 H.264 frame); larger frames keep FFmpeg's threads."""
        width, height = self._source_shape
        return 1 if width * height <= SMALL_VIDEO_PIXELS else 0

    def _count_by_decoding(self) -> int:
        cap = _open_capture(str(self._path), f"video {self._path}")
        n = 0
        while cap.grab():
            n += 1
        cap.release()
        return n

    def read(self, i: int) -> np.ndarray:
        i = self._check_index(i)
        with self._lock:
            if self._cap is None:
                raise SourceError(f"video {self.name} is closed")
            if not self._next <= i <= self._next + MAX_FORWARD_SKIP:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, i)
                self._next = i
            while self._next < i:
                if not self._cap.grab():
                    break
                self._next += 1
            ok, frame = self._cap.read()
            self._next += 1
        if not ok or frame is None:
            raise SourceError(f"cannot read frame {i} of video {self.name}")
        return to_working_grey(frame, self.size, colour_order="BGR")

    def __iter__(self) -> Iterator[np.ndarray]:
        # A capture of its own, so iterating does not disturb random access (and vice versa),
        # decoded on a reader thread: read() and the grey conversion release the GIL, so the
        # decoding overlaps the consumer's work when a second core is free (the frames are
        # the same, in the same order).
        def decoded() -> Iterator[np.ndarray]:
            with _opencv_warnings_off:
                yield from grey_frames()

        def grey_frames() -> Iterator[np.ndarray]:
            cap, luma_grey, first = self._sequential_capture()
            buffer = None  # reused: a fresh 230 kB array per frame costs its page faults
            try:
                if first is not None:
                    yield to_working_grey(first, self.size)
                for _ in range(self.count - (first is not None)):
                    ok, frame = cap.read(buffer)
                    if not ok or frame is None:
                        return
                    buffer = frame
                    if luma_grey is not None:
                        frame = cv2.LUT(frame, luma_grey)
                    yield to_working_grey(frame, self.size, colour_order="BGR")
            finally:
                cap.release()
        return prefetched(decoded)

    def _sequential_capture(self) -> tuple[cv2.VideoCapture, np.ndarray | None, np.ndarray | None]:
        """(capture, LUT, grey frame 0 or None): the decoder's luma plane through the LUT that
        gives exactly the BGR→grey of the first frame (a grey video: the actor's IR camera);
        else (the video has colour, or its decoder gives no luma plane) a BGR capture, no LUT,
        frame 0 still to read. Reading the plane skips YUV→BGR and BGR→grey: measured 0.335 →
        0.283 ms a 320x240 H.264 frame. Decided on the first sequential read and kept, so a
        colour video is opened and its frame 0 decoded twice only once per source."""
        name, threads = f"video {self._path}", self._sequential_decoder_threads()
        cap = _open_capture(str(self._path), name, decoder_threads=threads)
        first_grey = self._first_grey   # a local: two readers may decide at once (alike)
        if first_grey is not None or self._luma_grey is not None:   # undecided, or luma
            if cap.set(cv2.CAP_PROP_CONVERT_RGB, 0):
                ok, plane = cap.read()
                if first_grey is not None:   # the first read decides, once per source
                    self._luma_grey = luma_to_grey_lut(plane, first_grey) if ok else None
                    self._first_grey = None
                if ok and self._luma_grey is not None:
                    return cap, self._luma_grey, cv2.LUT(plane, self._luma_grey)
            cap.release()
            cap = _open_capture(str(self._path), name, decoder_threads=threads)
        return cap, None, None

    def close(self) -> None:
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None


class CameraSource(FrameSource):
    """A live camera (device index). Unbounded: count is None, len() raises TypeError.

    `read(i)` returns the newest frame whatever `i` is: a live device cannot seek. The device
    may also be given as a video path (or URL), which is how the tests drive this code.
    """

    def __init__(self, device: int | str = 0, working_size: tuple[int, int] = WORKING_SIZE):
        self.name = f"camera {device}"
        self._lock = threading.Lock()
        self._cap = _open_capture(device, self.name)
        ok, first = self._cap.read()
        if not ok or first is None:
            self._cap.release()
            raise SourceError(f"{self.name} delivers no frames")
        self._pending: np.ndarray | None = first
        self.count = None
        fps = self._cap.get(cv2.CAP_PROP_FPS)
        self.fps = float(fps) if fps and np.isfinite(fps) and fps > 0 else DEFAULT_FPS
        self.size, self.scale = working_shape((first.shape[1], first.shape[0]), working_size)

    def _grab_frame(self) -> np.ndarray | None:
        with self._lock:
            if self._cap is None:
                return None
            if self._pending is not None:
                frame, self._pending = self._pending, None
                return frame
            ok, frame = self._cap.read()
        return frame if ok else None

    def read(self, i: int = 0) -> np.ndarray:
        frame = self._grab_frame()
        if frame is None:
            raise SourceError(f"{self.name} stopped delivering frames")
        return to_working_grey(frame, self.size, colour_order="BGR")

    def __iter__(self) -> Iterator[np.ndarray]:
        while (frame := self._grab_frame()) is not None:
            yield to_working_grey(frame, self.size, colour_order="BGR")

    def close(self) -> None:
        with self._lock:
            if self._cap is not None:
                self._cap.release()
                self._cap = None


_CAMERA_SPEC = re.compile(r"camera:(\d+)")


def open_source(spec: str | os.PathLike | int | np.ndarray | FrameSource,
                working_size: tuple[int, int] = WORKING_SIZE) -> FrameSource:
    """A frame source for a path (video, image folder, image), int / "camera:N", or an array."""
    if isinstance(spec, FrameSource):
        return spec
    if isinstance(spec, np.ndarray):
        return ArraySource(spec, working_size)
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        return CameraSource(int(spec), working_size)
    if isinstance(spec, str) and (m := _CAMERA_SPEC.fullmatch(spec.strip())):
        return CameraSource(int(m.group(1)), working_size)
    if not isinstance(spec, (str, os.PathLike)):
        raise SourceError(f"cannot open a frame source from {type(spec).__name__} {spec!r}")
    path = Path(spec)
    if not path.exists():
        raise SourceError(f"{path} does not exist")
    if path.is_dir() or path.suffix.lower() in IMAGE_SUFFIXES:
        return ImageFolderSource(path, working_size)
    return VideoFileSource(path, working_size)


def check_fps(fps: object, what: str = "fps") -> float:
    """`fps` as a float when it is a finite rate in (0, MAX_FPS]; SourceError otherwise."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise SourceError(f"{what} must be a number of frames per second, got {fps!r}") from None
    if not (math.isfinite(value) and 0 < value <= MAX_FPS):
        raise SourceError(f"{what} must be a frame rate above 0 and at most {MAX_FPS:g}, got {fps!r}")
    return value


def count_video_frames(path: str | os.PathLike) -> int:
    """Frames a video file really holds (decoded, not the container's claim); 0 if unreadable."""
    import av
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                return 0
            return sum(1 for _ in container.decode(video=0))
    except (av.FFmpegError, OSError, ValueError):
        return 0


def write_video(path: str | os.PathLike, frames: Iterable[np.ndarray], fps: float, *,
                cancel: Callable[[], bool] | None = None, verify: bool = True,
                audio_source: str | os.PathLike | None = None, alpha: bool | None = None) -> int:
    """THE video writer of the project: gray (H, W), RGB or RGBA frames through FFmpeg (PyAV,
    model.video_av): .mp4 H.264 yuv420p, .mov ProRes (4444 with alpha), .webm VP9 (with
    alpha), .mkv FFV1 lossless; `alpha` None keeps it where the format can. With
    `audio_source`, that video's sound is carried along in sync.

    Written to a temporary name beside `path` (model.outputs.atomic_file), reopened and its
    frames counted (a full disk can leave a truncated file), then renamed over `path`. On any
    error or cancel nothing is left and an earlier file at `path` is untouched. Returns the
    number of frames written. Raises RenderError / OutputError, CancelledError."""
    from model.outputs import OutputError, atomic_file
    from model.video_av import write_video_av
    path = Path(path)
    fps = check_fps(fps)
    with atomic_file(path, make_parents=True) as tmp:
        n = write_video_av(tmp, frames, fps, alpha=alpha, audio_source=audio_source, cancel=cancel)
        if verify:
            found = count_video_frames(tmp)
            if found != n:
                raise OutputError(f"{path}: the video could not be written completely ({found} of "
                                  f"{n} frames readable back; is the disk full?); nothing was changed")
    return n
