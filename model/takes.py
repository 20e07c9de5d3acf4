"""Recorded takes: a performance's states (and optionally its source frames) kept in the project.

A take is what the Perform page records: per frame the 16-muscle state vector, the muscle each
CR showed (-1 neutral), the LED status, and optionally the grayscale input frame. It replays
with any character (the states are actor-independent) and exports as a states CSV/JSON or, via
model.render.render_take(states=take.states), as mp4 / PNG sequence / GIF.

Storage in a Project (model/project.py): the list of takes is JSON in
``project.extra["takes"]`` (one record per take: id, name, frames, fps, regions, has_frames,
created, asset, format_version), the arrays one ``.npz`` asset per take (``takes/<id>.npz``,
no pickle). Encoding a long take with its frames takes a while, so the GUI encodes in a worker
(`encode_take`) and then adds the bytes as one undoable step (`add_encoded_take`).

Deleting removes the take's record and releases its asset (``Project.release_asset`` keeps the
bytes in memory, so undoing a delete is exact; the file goes with the first save that no longer
needs it, once no kept backup references it). A take's arrays are a project asset like a model's:
written in the project's transaction under a content-addressed name, re-verified and repaired by
every save (model/storage.py).

    rec = TakeRecorder(template.names(), fps=30.0)
    rec.append(state, region_muscles, "tracked", frame)      # per analysed frame
    take = rec.take("take_1")
    info = add_take(project, take)
    again = load_take(project, info.id)
"""
from __future__ import annotations

import json
import math
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model.analysis import FrameResult, RegionState, write_states_csv
from model.catalogue import MUSCLES, N_MUSCLES
from model.errors import CoartError, ProjectLoadError
from model.fileio import load_npz, npz_bytes
from model.head_motion import AXES
from model.names import name_problem

EXTRA_KEY = "takes"
ASSET_PREFIX = "takes/"
TAKE_FORMAT_VERSION = 1
# LedResult.status values, stored as small integers per frame.
# The registration statuses (model.registration.STATUSES) as stored codes: the order is part of
# the take format, so a status added later is appended (old takes keep their codes).
LED_STATUSES = ("tracked", "redetected", "seeded", "lost", "interpolated")
MAX_TAKE_FRAMES = 10_000_000      # 92 hours at 30 fps
MAX_TAKE_BYTES = 2 * 1024 ** 3    # what a take's arrays may expand to when loaded


class TakeError(CoartError):
    """A take that cannot be recorded, stored, found or read."""


@dataclass
class Take:
    """One recorded performance. `region_muscles[i, r]` is the muscle CR `regions[r]` showed in
    frame i (-1 = neutral); `frames` is (n, h, w) uint8 or None."""
    name: str
    states: np.ndarray             # float32 (n, 16)
    regions: tuple[str, ...]
    region_muscles: np.ndarray     # int16 (n, len(regions))
    led_status: np.ndarray         # uint8 (n,), index into LED_STATUSES
    fps: float
    frames: np.ndarray | None = None
    # The trigger keys held / latched in each frame (model.behaviours): triggers[i, k] is 1 when
    # trigger_keys[k] was on in frame i. The states already carry their effect; this is the record.
    triggers: np.ndarray | None = None     # uint8 (n, len(trigger_keys))
    trigger_keys: tuple[str, ...] = ()
    # The head motion the character followed in each frame (model.head_motion.HeadPose, AXES
    # order), so a replay and an export move it exactly as performed; None: it did not move.
    head: np.ndarray | None = None         # float32 (n, len(AXES))
    # The take's sound, in sync with its frames (sample 0 at frame 0), when the source had any.
    audio: np.ndarray | None = None        # int16 (samples, channels)
    audio_rate: int = 0

    def __post_init__(self) -> None:
        self.states = np.asarray(self.states, np.float32)
        self.region_muscles = np.asarray(self.region_muscles, np.int16)
        self.led_status = np.asarray(self.led_status, np.uint8)
        self.regions = tuple(str(r) for r in self.regions)
        n = len(self.states)
        where = f"take {self.name!r}"
        if (problem := name_problem("take", self.name)) is not None:
            raise TakeError(problem)
        if self.states.ndim != 2 or self.states.shape[1] != N_MUSCLES:
            raise TakeError(f"{where}: states must be (n, {N_MUSCLES}), got {self.states.shape}")
        if not np.isfinite(self.states).all() or self.states.min(initial=0) < 0 \
                or self.states.max(initial=0) > 1:
            raise TakeError(f"{where}: states must be finite intensities in [0, 1]")
        if self.region_muscles.shape != (n, len(self.regions)):
            raise TakeError(f"{where}: region_muscles must be ({n}, {len(self.regions)}), "
                            f"got {self.region_muscles.shape}")
        if self.led_status.shape != (n,) or (n and self.led_status.max() >= len(LED_STATUSES)):
            raise TakeError(f"{where}: led_status must be {n} codes < {len(LED_STATUSES)}")
        if self.frames is not None:
            self.frames = np.asarray(self.frames)
            if self.frames.dtype != np.uint8 or self.frames.ndim != 3 or len(self.frames) != n:
                raise TakeError(f"{where}: frames must be ({n}, h, w) uint8, got "
                                f"{self.frames.shape} {self.frames.dtype}")
        if not (math.isfinite(self.fps) and self.fps > 0):
            raise TakeError(f"{where}: fps must be positive, got {self.fps!r}")
        self.trigger_keys = tuple(str(k) for k in self.trigger_keys)
        if self.triggers is not None:
            self.triggers = np.asarray(self.triggers, np.uint8)
            if self.triggers.shape != (n, len(self.trigger_keys)):
                raise TakeError(f"{where}: triggers must be ({n}, {len(self.trigger_keys)}), "
                                f"got {self.triggers.shape}")

        if self.head is not None:
            self.head = np.asarray(self.head, np.float32)
            if self.head.shape != (n, len(AXES)) or not np.isfinite(self.head).all():
                raise TakeError(f"{where}: head must be finite ({n}, {len(AXES)}), "
                                f"got {self.head.shape}")
        if self.audio is not None:
            self.audio = np.asarray(self.audio)
            if self.audio.dtype != np.int16 or self.audio.ndim != 2 \
                    or self.audio.shape[1] not in (1, 2):
                raise TakeError(f"{where}: audio must be int16 (samples, 1 or 2 channels), got "
                                f"{self.audio.shape} {self.audio.dtype}")
            if not 8000 <= int(self.audio_rate) <= 192000:
                raise TakeError(f"{where}: audio_rate must be 8000..192000, got {self.audio_rate!r}")
            self.audio_rate = int(self.audio_rate)

    def head_at(self, i: int):
        """The head pose of frame i (model.head_motion.HeadPose; neutral when not stored)."""
        from model.head_motion import NEUTRAL_POSE, HeadPose
        if self.head is None:
            return NEUTRAL_POSE
        return HeadPose(*(float(v) for v in self.head[i]))

    def triggers_at(self, i: int) -> tuple[str, ...]:
        """The trigger keys on in frame i."""
        if self.triggers is None:
            return ()
        return tuple(k for k, on in zip(self.trigger_keys, self.triggers[i].tolist()) if on)

    def __len__(self) -> int:
        return len(self.states)

    def region_states(self, i: int) -> dict[str, RegionState]:
        """Per CR of frame i: its muscle and intensity (distance unknown: NaN)."""
        out = {}
        for name, m in zip(self.regions, self.region_muscles[i].tolist()):
            out[name] = RegionState(m, float(self.states[i, m]) if m >= 0 else 0.0, math.nan)
        return out

    def frame_results(self) -> Iterator[FrameResult]:
        """The take as analysis results, one at a time (for model.analysis.write_states_csv)."""
        return (FrameResult(i, self.states[i], LED_STATUSES[int(s)], self.region_states(i))
                for i, s in enumerate(self.led_status.tolist()))


@dataclass(frozen=True)
class TakeInfo:
    """The JSON record of a stored take (project.extra["takes"])."""
    id: str
    name: str
    frames: int
    fps: float
    regions: tuple[str, ...]
    has_frames: bool
    created: float                 # seconds since the epoch
    has_audio: bool = False

    @property
    def asset(self) -> str:
        return f"{ASSET_PREFIX}{self.id}.npz"

    @property
    def duration(self) -> float:
        return self.frames / self.fps

    def to_dict(self) -> dict:
        return {"format_version": TAKE_FORMAT_VERSION, "id": self.id, "name": self.name,
                "frames": self.frames, "fps": self.fps, "regions": list(self.regions),
                "has_frames": self.has_frames, "created": self.created, "asset": self.asset,
                "has_audio": self.has_audio}

    @classmethod
    def from_dict(cls, d: dict, where: str) -> "TakeInfo":
        try:
            version = d.get("format_version", 1)
            if not isinstance(version, int) or version > TAKE_FORMAT_VERSION:
                raise ValueError(f"format_version {version!r} is not supported "
                                 f"(this program reads up to {TAKE_FORMAT_VERSION})")
            info = cls(str(d["id"]), str(d["name"]), int(d["frames"]), float(d["fps"]),
                       tuple(str(r) for r in d["regions"]), bool(d["has_frames"]),
                       float(d.get("created", 0.0)), bool(d.get("has_audio", False)))
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            raise ProjectLoadError(f"{where}: malformed take record ({err})") from None
        if not (info.id.isascii() and info.id.isalnum() and len(info.id) <= 64):
            raise ProjectLoadError(f"{where}: take id {info.id[:80]!r} must be letters and digits")
        if (problem := name_problem("take", info.name)) is not None:
            raise ProjectLoadError(f"{where}: {problem}")
        if not 0 < info.frames <= MAX_TAKE_FRAMES or not (math.isfinite(info.fps) and info.fps > 0):
            raise ProjectLoadError(f"{where}: malformed take record (frames {info.frames}, fps "
                                   f"{info.fps}; frames must be 1..{MAX_TAKE_FRAMES}, fps positive)")
        for region in info.regions:
            if (problem := name_problem("region", region)) is not None:
                raise ProjectLoadError(f"{where}: {problem}")
        return info


class TakeRecorder:
    """Collects one take frame by frame (the Perform page's analysis thread appends)."""

    def __init__(self, regions, fps: float, keep_frames: bool = True):
        self.regions = tuple(regions)
        self.fps = float(fps)
        self.keep_frames = keep_frames
        self._states: list[np.ndarray] = []
        self._muscles: list[list[int]] = []
        self._status: list[int] = []
        self._frames: list[np.ndarray] = []
        self._triggers: list[tuple[str, ...]] = []
        self._head: list[tuple[float, ...]] = []
        self._moved = False
        self.times: list[float] = []      # each frame's time in the source, seconds

    def __len__(self) -> int:
        return len(self._states)

    def append(self, state: np.ndarray, region_muscles, led_status: str,
               frame: np.ndarray | None = None, triggers=(), head=None,
               time: float | None = None) -> None:
        """One frame: its state vector, the muscle per CR (in `regions` order, -1 neutral), the
        LED status, (when keeping frames) the input frame, the trigger keys on, the head pose
        the character followed (HeadPose or None) and the frame's time in the source (seconds:
        a video's frame index / fps, a camera's read time), which lines up the sound."""
        pose = (0.0,) * len(AXES) if head is None else tuple(float(getattr(head, a)) for a in AXES)
        self._moved = self._moved or any(pose)
        self._head.append(pose)
        self.times.append(len(self.times) / self.fps if time is None else float(time))
        self._states.append(np.asarray(state, np.float32))
        self._muscles.append([int(m) for m in region_muscles])
        self._status.append(LED_STATUSES.index(led_status))
        self._triggers.append(tuple(triggers))
        if self.keep_frames:
            if frame is None:
                raise TakeError("this recorder keeps frames: append needs the input frame")
            self._frames.append(frame)

    def take(self, name: str) -> Take:
        if not self._states:
            raise TakeError(f"take {name!r}: nothing was recorded")
        n = len(self._states)
        frames = np.stack(self._frames) if self.keep_frames else None
        keys = tuple(sorted({k for on in self._triggers for k in on}))
        triggers = (np.array([[k in on for k in keys] for on in self._triggers], np.uint8)
                    if keys else None)
        head = np.asarray(self._head, np.float32) if self._moved else None
        return Take(name, np.stack(self._states),
                    self.regions, np.asarray(self._muscles, np.int16).reshape(n, len(self.regions)),
                    np.asarray(self._status, np.uint8), self.fps, frames, triggers, keys, head)


# ---- storage in a project ------------------------------------------------------------------

def _records(project) -> list:
    records = project.extra.get(EXTRA_KEY, [])
    if not isinstance(records, list):
        raise ProjectLoadError(f"{project.path or 'project'}: extra.{EXTRA_KEY} must be a list")
    return records


def list_takes(project) -> list[TakeInfo]:
    """The project's takes, oldest first."""
    where = f"{project.path or 'project'}: extra.{EXTRA_KEY}"
    return [TakeInfo.from_dict(d, f"{where}[{i}]") for i, d in enumerate(_records(project))]


def take_info(project, take_id: str) -> TakeInfo:
    for info in list_takes(project):
        if info.id == take_id:
            return info
    raise TakeError(f"{project.path or 'project'}: no take with id {take_id!r}")


def new_take_id() -> str:
    return uuid.uuid4().hex[:12]


def encode_take(take: Take) -> bytes:
    """The .npz bytes of a take (slow for long takes with frames: run it off the GUI thread)."""
    arrays = {"states": take.states, "region_muscles": take.region_muscles,
              "led_status": take.led_status}
    if take.frames is not None:
        arrays["frames"] = take.frames
    if take.triggers is not None:
        arrays["triggers"] = take.triggers
        arrays["trigger_keys"] = np.array(take.trigger_keys, dtype=str)   # unicode, no pickle
    if take.head is not None:
        arrays["head"] = take.head
    if take.audio is not None:
        arrays["audio"] = take.audio
        arrays["audio_rate"] = np.array([take.audio_rate], np.int32)
    return npz_bytes(arrays)


def info_for(take: Take, take_id: str | None = None) -> TakeInfo:
    return TakeInfo(take_id or new_take_id(), take.name, len(take), take.fps, take.regions,
                    take.frames is not None, time.time(), take.audio is not None)


def add_encoded_take(project, info: TakeInfo, data: bytes, index: int | None = None) -> None:
    """Store an encoded take (and its record, at `index` or last). Marks the project dirty."""
    # TODO(names): validate info.name through model/names.py once that module lands
    if any(other.id == info.id for other in list_takes(project)):
        raise TakeError(f"{project.path or 'project'}: a take with id {info.id!r} already exists")
    project.put_asset(info.asset, data)
    records = list(_records(project))
    records.insert(len(records) if index is None else index, info.to_dict())
    project.extra[EXTRA_KEY] = records
    project.mark_dirty()


def add_take(project, take: Take) -> TakeInfo:
    info = info_for(take)
    add_encoded_take(project, info, encode_take(take))
    return info


def delete_take(project, take_id: str) -> int:
    """Remove a take's record; returns its former position (for undo via restore_take)."""
    records = list(_records(project))
    for i, d in enumerate(records):
        if isinstance(d, dict) and d.get("id") == take_id:
            del records[i]
            project.extra[EXTRA_KEY] = records
            project.release_asset(TakeInfo.from_dict(d, f"take {take_id}").asset)
            project.mark_dirty()
            return i
    raise TakeError(f"{project.path or 'project'}: no take with id {take_id!r} to delete")


def restore_take(project, info: TakeInfo, index: int) -> None:
    """Put a deleted take's record back at `index`, with its arrays."""
    project.retain_asset(info.asset)
    project.read_asset(info.asset)  # ProjectLoadError if the arrays are really gone
    records = list(_records(project))
    records.insert(min(index, len(records)), info.to_dict())
    project.extra[EXTRA_KEY] = records
    project.mark_dirty()


def load_take(project, take_id: str) -> Take:
    info = take_info(project, take_id)
    where = f"{project.path or 'project'}: take {info.name!r} ({info.asset})"
    try:
        data = project.read_asset(info.asset)
    except OSError as err:
        raise TakeError(f"{where}: cannot read ({err.strerror or err})") from None
    return decode_take(info, data, where)


def decode_take(info: TakeInfo, data: bytes, where: str | None = None) -> Take:
    """A take from its record and its .npz bytes (TakeError naming `where` when damaged)."""
    where = where or f"take {info.name!r} ({info.asset})"
    n = info.frames
    expected = {"states": (n, N_MUSCLES), "region_muscles": (n, len(info.regions)),
                "led_status": (n,), "frames": (n, None, None), "triggers": (n, None),
                "trigger_keys": (None,), "head": (n, len(AXES)), "audio": (None, None),
                "audio_rate": (1,)}
    try:
        arrays = load_npz(data, expected=expected, max_bytes=MAX_TAKE_BYTES)
    except ValueError as err:      # fileio.NpzError: damaged, pickled, or not the record's shape
        raise TakeError(f"{where}: damaged ({err})") from None
    except OSError as err:
        raise TakeError(f"{where}: cannot read ({err.strerror or err})") from None
    missing = {"states", "region_muscles", "led_status"} - set(arrays)
    if missing:
        raise TakeError(f"{where}: damaged (no {', '.join(sorted(missing))})")
    if info.has_frames and "frames" not in arrays:
        raise TakeError(f"{where}: damaged (its frames are missing)")
    try:
        keys = arrays.get("trigger_keys")
        if keys is not None and keys.dtype.kind != "U":
            raise TakeError("trigger_keys must be text")
        take = Take(info.name, arrays["states"], info.regions, arrays["region_muscles"],
                    arrays["led_status"], info.fps, arrays.get("frames"), arrays.get("triggers"),
                    () if keys is None else tuple(keys.tolist()), arrays.get("head"),
                    arrays.get("audio"),
                    int(arrays["audio_rate"][0]) if "audio_rate" in arrays else 0)
    except TakeError as err:
        raise TakeError(f"{where}: {err}") from None
    if len(take) != info.frames:
        raise TakeError(f"{where}: holds {len(take)} frames, its record says {info.frames}")
    return take


# ---- export ----------------------------------------------------------------------------------

def write_take_csv(take: Take, path: str | Path, template) -> None:
    """The states CSV of DESIGN §4 (frame, m0..m15, per-CR state and distance, led_status),
    streamed into a temporary file renamed at the end (model.outputs)."""
    write_states_csv(path, take.frame_results(), template)


def _take_header(take: Take) -> dict:
    return {"kind": "coart-take", "format_version": TAKE_FORMAT_VERSION, "name": take.name,
            "fps": take.fps, "muscles": [m.name for m in MUSCLES], "regions": list(take.regions)}


def _take_frames(take: Take) -> Iterator[dict]:
    names = [m.name for m in MUSCLES]
    for i, (state, status) in enumerate(zip(take.states.tolist(), take.led_status.tolist())):
        regions = {r: (names[m] if m >= 0 else "neutral")
                   for r, m in zip(take.regions, take.region_muscles[i].tolist())}
        yield {"frame": i, "state": [round(v, 4) for v in state], "regions": regions,
               "led_status": LED_STATUSES[status]}


def take_json(take: Take) -> dict:
    """A take as JSON: per frame the 16 intensities, the per-CR state names and LED status."""
    return {**_take_header(take), "frames": list(_take_frames(take))}


def _take_json_chunks(take: Take) -> Iterator[bytes]:
    """take_json(take) as JSON text, one frame at a time (bounded memory for long takes)."""
    head = json.dumps(_take_header(take), indent=1)
    yield (head[:-2] + ',\n "frames": [').encode("utf-8")
    for i, frame in enumerate(_take_frames(take)):
        yield (("," if i else "") + "\n  " + json.dumps(frame)).encode("utf-8")
    yield b"\n ]\n}\n"


def write_take_json(take: Take, path: str | Path) -> None:
    from model.outputs import write_bytes_output
    write_bytes_output(path, _take_json_chunks(take))
