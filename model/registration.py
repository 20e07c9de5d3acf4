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
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from model.errors import CancelledError, LedError
from model.leds import LedParams, LedTracker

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


def registrar_for(project) -> Registrar:
    """The project's registration: its method, parameters and the technician's seeds."""
    method = project.settings.get("registration", DEFAULT_METHOD)
    if method == "leds":
        return LedRegistrar(project.led_params, project.led_seeds())
    if method == "markerless":
        from model.markerless import markerless_registrar
        return markerless_registrar(project)
    raise LedError(f"registration method {method!r} is not available (use {', '.join(METHODS)})")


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
                cancel: Cancel = None) -> Track:
    """Register the session video (or `source`) from frame 0 up to `stop` (exclusive)."""
    own = source is None
    if own:
        source = project.training_source()
    try:
        n = len(source) if stop is None else min(stop, len(source))
        return track_frames(registrar_for(project), iter(source), count=n, progress=progress,
                            cancel=cancel)
    finally:
        if own:
            source.close()

