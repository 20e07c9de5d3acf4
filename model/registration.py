"""One registration path (DESIGN §1 step 1): every place that tracks a video goes through here.

A registrar turns each frame into the positions, in that frame, of the four reference points of
the pose (TL, TR, BL, BR; the LED positions of the neutral frame for the `leds` method), so the
rest of the pipeline (the bilinear warp onto the neutral pose, normalisation, the CRs) does not
care how they were found. Each frame gets a status from STATUSES and a confidence in [0, 1].

The technician's hand seeds (frame -> four clicks, kept in the project) are honoured by every
caller because every caller builds its registrar with `registrar_for(project)`.

    reg = registrar_for(project)             # the project's method, parameters and seeds
    r = reg.update(img, frame_index)         # live, frame by frame
    track = track_video(project)             # offline, the whole session video
    track = fill_gaps(track, max_gap=10)     # offline: short gaps interpolated

A frame that cannot be registered is `lost` (points None), before the first lock as after it.
Offline, a gap of at most `max_gap` lost frames between two registered frames is filled with
points interpolated linearly between them and flagged `interpolated` (`fill_gaps` for a Track,
`fill_gaps_stream` for a stream, which delays frames by at most `max_gap`); a longer gap, or
one at either end of the video, stays `lost`. Live, nothing can wait for the next frame: the
Analyzer holds the last state and then eases it to neutral (model.analysis).
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from model.errors import CancelledError, CoartError, LedError
from model.leds import LedParams, LedTracker, detect_leds, reference_from_clicks

STATUSES = ("tracked", "redetected", "seeded", "interpolated", "lost")
METHODS = ("leds", "markerless")
DEFAULT_METHOD = "leds"

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


@dataclass(frozen=True)
class FrameRegistration:
    points: np.ndarray | None   # (4, 2) float64 in the frame, TL TR BL BR; None when not registered
    status: str                 # one of STATUSES
    confidence: float = 1.0     # 0 when lost

    @property
    def registered(self) -> bool:
        return self.points is not None


LOST = FrameRegistration(None, "lost", 0.0)
DEFAULT_MAX_GAP = 10          # frames; the project setting "max_interpolated_gap"
INTERPOLATED_CONFIDENCE = 0.5


class Registrar(Protocol):
    """What every registration method offers (LED tracking, markerless)."""

    method: str

    def update(self, img: np.ndarray, frame: int | None = None) -> FrameRegistration: ...

    def reset(self) -> None: ...

    @property
    def last_points(self) -> np.ndarray | None: ...


class LedRegistrar:
    """The four glasses LEDs, tracked frame to frame; a seeded frame restarts from the clicks."""

    method = "leds"

    def __init__(self, params: LedParams | None = None, seeds: dict[int, np.ndarray] | None = None):
        """`params` carry the bounds learned from the session's reference LEDs when the project
        has them (model.leds.learn_bounds); otherwise the tracker learns them from its first
        detection."""
        self.params = params or LedParams()
        self.seeds = {int(f): np.asarray(p, np.float64) for f, p in (seeds or {}).items()}
        self.tracker = LedTracker(self.params)

    def reset(self) -> None:
        self.tracker.reset()

    @property
    def last_points(self) -> np.ndarray | None:
        return self.tracker.last_points

    def update(self, img: np.ndarray, frame: int | None = None) -> FrameRegistration:
        seed = self.seeds.get(frame) if frame is not None else None
        if seed is not None:
            self.tracker.reset(seed)
            try:
                result = self.tracker.update(img)
            except LedError:  # no blob near the clicks: that frame is lost, tracking goes on
                return LOST
        else:
            result = self.tracker.update(img)
        if result.points is None:
            return LOST
        return FrameRegistration(result.points, result.status, 1.0)


def registrar_for(project, *, seeds: bool = True) -> Registrar:
    """The project's registration: its method, parameters and the technician's seeds (frames of
    the session video; `seeds=False` for another video, e.g. a performance)."""
    method = project.settings.get("registration", DEFAULT_METHOD)
    if method == "leds":
        return LedRegistrar(project.led_params, project.led_seeds() if seeds else None)
    if method == "markerless":
        from model.markerless import markerless_registrar
        return markerless_registrar(project)
    raise LedError(f"registration method {method!r} is not available (use {', '.join(METHODS)})")


@dataclass(frozen=True)
class MethodReference:
    """What a registration method takes from the neutral frame of the session video: the pose
    reference points (the LEDs, or the face's reference points; None when the LEDs are not
    found there: the Capture page asks for the four clicks) and, markerless, the face box
    (project.extra["markerless"])."""

    method: str
    points: np.ndarray | None
    face: dict | None = None


def method_reference(project, method: str) -> MethodReference:
    """The reference `method` would register the session video to (Project.set_registration).
    LEDs: the seed on the neutral frame when there is one (snapped to its blobs), else the
    detected LEDs. Markerless: model.markerless.neutral_reference (NoFaceError without a face)."""
    if method not in METHODS:
        raise CoartError(f"unknown registration {method!r} (use {', '.join(METHODS)})")
    neutral = project.labels.neutral_frame if project.labels is not None else 0
    where = f"neutral frame {neutral} of {project.video_path()}"
    source = project.training_source()
    try:
        if not 0 <= neutral < len(source):
            raise CoartError(f"{where}: past the end of the video ({len(source)} frames)")
        img = source.read(neutral)
    finally:
        source.close()
    if method == "markerless":
        from model.markerless import neutral_reference
        points, face = neutral_reference(img, project.template, frame=neutral, where=where)
        return MethodReference(method, points, face)
    seed = project.led_seeds().get(neutral)
    if seed is not None:
        return MethodReference(method, reference_from_clicks(img, seed, project.led_params)[0])
    return MethodReference(method, detect_leds(img, project.led_params))


def is_session_video(project, video) -> bool:
    """Whether `video` (a path, or a source with a `name`) is the project's session video,
    whose frames the technician's seeds refer to: the same file, or a copy of it (the project
    keeps a copy in media/; same size and same first megabyte)."""
    name = video if isinstance(video, (str, os.PathLike)) else getattr(video, "name", None)
    if not isinstance(name, (str, os.PathLike)):
        return False
    try:
        session = Path(project.video_path(0)).resolve()
        other = Path(name).resolve()
        if session == other:
            return True
        if not (session.is_file() and other.is_file()) or session.stat().st_size != other.stat().st_size:
            return False
        with open(session, "rb") as a, open(other, "rb") as b:
            return a.read(1 << 20) == b.read(1 << 20)
    except (CoartError, OSError):
        return False


@dataclass
class Track:
    """A whole video's registration: per frame status, points (NaN where not registered) and
    confidence."""

    statuses: list[str]
    points: np.ndarray       # float64 (n, 4, 2)
    confidence: np.ndarray   # float32 (n,)

    def __len__(self) -> int:
        return len(self.statuses)

    def __getitem__(self, i: int) -> FrameRegistration:
        pts = self.points[i]
        if not np.isfinite(pts).all():
            return FrameRegistration(None, self.statuses[i], float(self.confidence[i]))
        return FrameRegistration(pts.copy(), self.statuses[i], float(self.confidence[i]))

    def lost(self) -> int:
        return self.statuses.count("lost")


def max_gap_of(project) -> int:
    """The project's longest gap of lost frames that offline registration interpolates."""
    value = project.settings.get("max_interpolated_gap", DEFAULT_MAX_GAP)
    return max(int(value), 0) if isinstance(value, (int, float)) and not isinstance(value, bool) else DEFAULT_MAX_GAP


def _interpolated(before: np.ndarray, after: np.ndarray, k: int, n: int) -> FrameRegistration:
    """The k-th (1-based) of n lost frames between two registered ones, points linear in time."""
    t = k / (n + 1)
    return FrameRegistration((1 - t) * before + t * after, "interpolated", INTERPOLATED_CONFIDENCE)


def fill_gaps(track: Track, max_gap: int = DEFAULT_MAX_GAP) -> Track:
    """A copy of `track` whose gaps of at most `max_gap` lost frames between two registered
    frames are interpolated; longer gaps and gaps at either end stay lost."""
    filled = [track[i] for i in range(len(track))]
    out = list(fill_gaps_stream(enumerate(filled), max_gap))
    statuses = [r.status for _, r in out]
    points = np.array([np.full((4, 2), np.nan) if r.points is None else r.points for _, r in out],
                      np.float64).reshape(-1, 4, 2)
    return Track(statuses, points, np.array([r.confidence for _, r in out], np.float32))


def fill_gaps_stream(items: Iterable[tuple[object, FrameRegistration]], max_gap: int = DEFAULT_MAX_GAP
                     ) -> Iterator[tuple[object, FrameRegistration]]:
    """(item, registration) pairs in order, with short gaps interpolated (see fill_gaps).

    Streams: lost frames after a registered one are held back until the gap closes (then
    interpolated) or grows past `max_gap` (then released as lost), so at most `max_gap` items
    wait. `item` is anything the caller carries along (the frame, its index)."""
    pending: list[tuple[object, FrameRegistration]] = []
    before: np.ndarray | None = None
    for item, reg in items:
        if reg.points is None:
            if before is None or max_gap <= 0:
                yield item, reg
                continue
            pending.append((item, reg))
            if len(pending) > max_gap:
                yield from pending
                pending, before = [], None
            continue
        if pending:
            n = len(pending)
            for k, (held, _) in enumerate(pending, start=1):
                yield held, _interpolated(before, reg.points, k, n)
            pending = []
        before = reg.points
        yield item, reg
    yield from pending


def track_frames(registrar: Registrar, frames: Iterable[np.ndarray], *, count: int | None = None,
                 progress: Progress = None, cancel: Cancel = None) -> Track:
    """Register `frames` in order (frame indices 0, 1, ...; at most `count` of them)."""
    statuses: list[str] = []
    points: list[np.ndarray] = []
    confidence: list[float] = []
    nan = np.full((4, 2), np.nan)
    for i, img in enumerate(frames):
        if count is not None and i >= count:
            break
        if cancel is not None and cancel():
            raise CancelledError("registration cancelled")
        r = registrar.update(img, i)
        statuses.append(r.status)
        points.append(nan if r.points is None else r.points)
        confidence.append(r.confidence)
        if progress is not None and count and i % 25 == 0:
            progress(i / count, f"registering frame {i + 1} of {count}")
    return Track(statuses, np.array(points, np.float64).reshape(-1, 4, 2),
                 np.array(confidence, np.float32))


def track_video(project, source=None, *, stop: int | None = None, progress: Progress = None,
                cancel: Cancel = None, seeds: bool = True, max_gap: int | None = 0) -> Track:
    """Register the session video (or `source`) from frame 0 up to `stop` (exclusive).

    The technician's seeds (frames of the session video) apply unless `seeds` is False (a
    source that is another video). `max_gap`: interpolate gaps up to that many frames (None: the project's setting;
    0, the default: none, every unregistered frame stays lost)."""
    own = source is None
    if own:
        source = project.training_source()
    try:
        n = len(source) if stop is None else min(stop, len(source))
        registrar = registrar_for(project, seeds=seeds)
        track = track_frames(registrar, iter(source), count=n, progress=progress, cancel=cancel)
    finally:
        if own:
            source.close()
    gap = max_gap_of(project) if max_gap is None else max_gap
    return fill_gaps(track, gap) if gap > 0 else track

