"""Labels of the calibration video (labels.json, DESIGN §4) and training-frame selection.

A segment is one phase (positive = rise, apex = hold, negative = fall) of one gesture over an
inclusive frame range. Without a `regions` override it holds for every CR that the gesture's
muscles touch; with one, for those CRs only (so asymmetric gestures can be labelled per side).
A *take* is one repetition of a gesture: a positive segment and the apex/negative that follow it
with the same gesture and scope. Takes are the folds of leave-one-take-out cross-validation.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from model.catalogue import (COMBINE, GESTURES, PHASES, PSEUDO_BASE, combination_gesture,
                             gesture_of_muscle, is_combination_gesture, is_label_gesture,
                             muscles_of_gesture)
from model.errors import LabelError
from model.fileio import atomic_write_json, read_json
from model.names import name_problem
from model.regions import Region, Template

PHASE_ORDER = {p: i for i, p in enumerate(PHASES)}
# Frames this close to any segment are not used as neutral: hand-placed edges are rarely exact.
NEUTRAL_MARGIN = 2
# At most this many neutral frames per CR, spread evenly over the video.
NEUTRAL_MAX = 120
# Neutral frames taken from other CRs' gestures, per muscle frame of the CR: enough to teach
# the CR its neighbours' spill-over, few enough that neutral does not outvote the muscles.
FOREIGN_NEUTRAL_RATIO = 0.5
# Input limits (checked while parsing, before any work): a calibration session is minutes long.
MAX_SEGMENTS = 100_000
MAX_FRAME = 500_000          # 4.6 hours at 30 fps; the Labels page draws every frame's slot
MAX_SEGMENT_REGIONS = 64


@dataclass
class Segment:
    gesture: str
    phase: str
    start: int
    end: int
    regions: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.regions is not None:
            self.regions = tuple(self.regions)

    def describe(self, index: int) -> str:
        scope = f" [{', '.join(self.regions)}]" if self.regions else ""
        return f"segment {index} ({self.gesture} {self.phase} {self.start}-{self.end}{scope})"

    def frames(self) -> np.ndarray:
        return np.arange(self.start, self.end + 1)

    def to_dict(self) -> dict:
        d = {"gesture": self.gesture, "phase": self.phase, "start": self.start, "end": self.end}
        if self.regions is not None:
            d["regions"] = list(self.regions)
        return d


@dataclass
class Labels:
    neutral_frame: int
    segments: list[Segment]

    # ---- files -------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        return {"neutral_frame": self.neutral_frame, "segments": [s.to_dict() for s in self.segments]}

    @classmethod
    def from_dict(cls, d: object, source: str = "labels") -> Labels:
        """Parse the structure (types only); LabelError names `source` and the segment."""
        if not isinstance(d, dict):
            raise LabelError(f"{source}: expected a JSON object with neutral_frame and segments")
        neutral = d.get("neutral_frame", 0)
        if not _is_int(neutral) or not 0 <= neutral <= MAX_FRAME:
            raise LabelError(f"{source}: neutral_frame must be an integer frame 0..{MAX_FRAME}, "
                             f"got {_short(neutral)}")
        raw = d.get("segments")
        if not isinstance(raw, list):
            raise LabelError(f"{source}: segments must be a list")
        if len(raw) > MAX_SEGMENTS:
            raise LabelError(f"{source}: {len(raw)} segments, more than the {MAX_SEGMENTS} allowed")
        return cls(neutral, [_segment_from_dict(s, i, source) for i, s in enumerate(raw)])

    @classmethod
    def load(cls, path: str | Path) -> Labels:
        return cls.from_dict(read_json(path, LabelError, "the labels"), source=str(path))

    def save(self, path: str | Path) -> None:
        atomic_write_json(path, self.to_dict())

    # ---- scope -------------------------------------------------------------------------------
    def scope(self, segment: Segment, template: Template) -> frozenset[str]:
        """Names of the CRs a segment holds for."""
        if segment.regions is not None:
            return frozenset(segment.regions)
        if is_combination_gesture(segment.gesture):   # the CRs holding that combination
            return frozenset(r.name for r in template.regions
                             if any(combination_gesture(c) == segment.gesture
                                    for c in r.combinations))
        touched = (template.region_of_muscle(m) for m in muscles_of_gesture(segment.gesture))
        return frozenset(r.name for r in touched if r is not None)

    def segments_for(self, region: Region, template: Template) -> list[Segment]:
        """The segments that hold for `region` (gesture touches it, or the override names it)."""
        return [s for s in self.segments
                if is_label_gesture(s.gesture) and region.name in self.scope(s, template)]

    def takes(self, segments: list[Segment]) -> list[list[Segment]]:
        """Group segments into takes: a positive opens a take for its (gesture, scope); apex and
        negative segments join the open take of the same gesture and scope, in time order."""
        takes: list[list[Segment]] = []
        open_take: dict[tuple, list[Segment]] = {}
        for s in sorted(segments, key=lambda s: (s.start, PHASE_ORDER.get(s.phase, 0))):
            key = (s.gesture, s.regions)
            current = open_take.get(key)
            if s.phase == "positive" or current is None or current[-1].phase == "negative":
                current = []
                takes.append(current)
                open_take[key] = current
            current.append(s)
        return takes

    # ---- validation --------------------------------------------------------------------------
    def validate(self, n_frames: int, template: Template) -> list[str]:
        problems: list[str] = []
        if not 0 <= self.neutral_frame < n_frames:
            problems.append(f"neutral_frame {self.neutral_frame} is outside the video "
                            f"(frames 0-{n_frames - 1})")
        names = set(template.names())
        for i, s in enumerate(self.segments):
            problems.extend(_segment_problems(i, s, n_frames, names))
        problems.extend(self._overlap_problems(template))
        problems.extend(self._order_problems())
        return problems

    def check(self, n_frames: int, template: Template, source: str = "labels") -> None:
        problems = self.validate(n_frames, template)
        if problems:
            shown = "; ".join(problems[:3])
            more = f" (and {len(problems) - 3} more)" if len(problems) > 3 else ""
            raise LabelError(f"{source}: {shown}{more}")

    def _overlap_problems(self, template: Template) -> list[str]:
        """Segments of one gesture that overlap in a CR they both hold for: a sweep in start
        order keeping, per CR, the segment reaching furthest so far (O(n log n), one problem per
        overlapping segment, however many segments overlap)."""
        problems = []
        index = {id(s): i for i, s in enumerate(self.segments)}
        by_gesture: dict[str, list[Segment]] = {}
        for s in self.segments:
            if is_label_gesture(s.gesture) and s.start <= s.end:
                by_gesture.setdefault(s.gesture, []).append(s)
        for segs in by_gesture.values():
            segs.sort(key=lambda s: (s.start, s.end))
            furthest: dict[str, Segment] = {}
            for sb in segs:
                clashes: dict[int, list[str]] = {}
                for name in sorted(self.scope(sb, template)):
                    sa = furthest.get(name)
                    if sa is not None and sa.end >= sb.start:
                        clashes.setdefault(id(sa), [sa]).append(name)
                    if sa is None or sb.end > sa.end:
                        furthest[name] = sb
                for sa, *shared in clashes.values():
                    problems.append(
                        f"{sb.describe(index[id(sb)])}: overlaps {sa.describe(index[id(sa)])} "
                        f"in {', '.join(shared)}")
        return problems

    def _order_problems(self) -> list[str]:
        """Within a run of back-to-back segments of one gesture and scope the phases must go
        positive -> apex -> negative; an apex or negative directly before a positive is reversed."""
        problems = []
        index = {id(s): i for i, s in enumerate(self.segments)}
        chains: dict[tuple, list[Segment]] = {}
        for s in self.segments:
            if s.phase in PHASE_ORDER and s.start <= s.end:
                chains.setdefault((s.gesture, s.regions), []).append(s)
        for segs in chains.values():
            segs.sort(key=lambda s: s.start)
            for prev, nxt in zip(segs, segs[1:]):
                back_to_back = nxt.start <= prev.end + 1 + NEUTRAL_MARGIN
                if back_to_back and PHASE_ORDER[nxt.phase] < PHASE_ORDER[prev.phase]:
                    problems.append(f"{prev.describe(index[id(prev)])}: {prev.phase} comes before "
                                    f"the {nxt.phase} of the same take, "
                                    f"{nxt.describe(index[id(nxt)])}")
        return problems


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _short(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _segment_from_dict(s: object, i: int, source: str) -> Segment:
    if not isinstance(s, dict):
        raise LabelError(f"{source}: segment {i} is not an object")
    for key in ("gesture", "phase"):
        value = s.get(key)
        if not isinstance(value, str) or len(value) > 64:
            raise LabelError(f"{source}: segment {i}: {key} must be a gesture/phase name, got "
                             f"{_short(value)}")
    for key in ("start", "end"):
        value = s.get(key)
        if not _is_int(value) or not 0 <= value <= MAX_FRAME:
            raise LabelError(f"{source}: segment {i} ({s['gesture']} {s['phase']}): {key} must be "
                             f"an integer frame 0..{MAX_FRAME}, got {_short(value)}")
    regions = s.get("regions")
    if regions is not None and (not isinstance(regions, list) or len(regions) > MAX_SEGMENT_REGIONS
                                or not all(isinstance(r, str) for r in regions)):
        raise LabelError(f"{source}: segment {i} ({s['gesture']} {s['phase']}): regions must be a "
                         f"list of CR names (at most {MAX_SEGMENT_REGIONS}), got {_short(regions)}")
    for name in regions or ():
        if (problem := name_problem("region", name)) is not None:
            raise LabelError(f"{source}: segment {i} ({s['gesture']} {s['phase']}): {problem}")
    return Segment(s["gesture"], s["phase"], s["start"], s["end"],
                   tuple(regions) if regions is not None else None)


def _segment_problems(i: int, s: Segment, n_frames: int, region_names: set[str]) -> list[str]:
    where = s.describe(i)
    problems = []
    if not is_label_gesture(s.gesture):
        problems.append(f"{where}: unknown gesture {s.gesture!r} (known: {', '.join(GESTURES)}; "
                        f"a combination joins them with {COMBINE!r}, e.g. smile{COMBINE}cheek_pinch)")
    if s.phase not in PHASES:
        problems.append(f"{where}: unknown phase {s.phase!r} (known: {', '.join(PHASES)})")
    if s.start > s.end:
        problems.append(f"{where}: starts after it ends")
    if s.start < 0:
        problems.append(f"{where}: starts at a negative frame {s.start}")
    if max(s.start, s.end) > n_frames - 1:
        problems.append(f"{where}: ends at frame {max(s.start, s.end)}, past the last frame "
                        f"{n_frames - 1}")
    for name in s.regions or ():
        if name not in region_names:
            problems.append(f"{where}: regions names unknown CR {name!r}")
    return problems


def training_frames(labels: Labels, region: Region, template: Template, *,
                    n_frames: int | None = None, phases: tuple[str, ...] = PHASES,
                    neutral_max: int = NEUTRAL_MAX,
                    foreign_ratio: float = FOREIGN_NEUTRAL_RATIO) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The frames a CR is trained on, with their labels.

    Returns (frames int64, muscle int16 (-1 = neutral), intensity float32, take int16):
    - for each muscle of the region, the frames of the `phases` (default all: positive, apex,
      negative) of its gesture's takes that hold for this region, with the intensities
      interpolated between the states bracketing each segment (segment_intensities: a rise
      from 0 to 1.0 at its last frame, the apex at 1.0, a fall from 1.0 to 0 just past its end);
    - quiet neutral frames: the labelled neutral frame plus frames at least NEUTRAL_MARGIN away
      from every segment, evenly subsampled to at most `neutral_max` x the neutral scale;
    - foreign neutral frames: frames of the apex and positive segments (the rise's second half)
      that do NOT hold for this region (another CR's gesture, or a side the `regions` override
      leaves out), at least NEUTRAL_MARGIN away from this region's own segments, evenly
      subsampled to at most `foreign_ratio` x the region's positive frames x the neutral scale.
      Why: under the single-active-muscle model (DESIGN §1) a CR is neutral while only its
      neighbour's muscle works, and that neighbour's spill over the CR border is what quiet
      frames cannot teach. Measured (real-face bench, ICA, neutral false positives): base
      0.040 -> 0.032, mirror 0.028 -> 0.023, subtle 0.004 -> 0.002, accuracy unchanged; a ratio
      of 1.0 lowers the synthetic held-out accuracy (faint frames voted neutral).
    The neutral scale (neutral_scale) keeps the neutral share of the nearest-neighbour vote
    where it was tuned on positive frames alone: the vote between neutral and a faint muscle is
    decided by the faint samples near neutral, and falls add as many of those as rises.
    Neutral frames have intensity 0, muscle -1. Take ids number this region's takes in time
    order; each neutral frame gets the id of the take nearest in time so that every
    cross-validation fold also holds out some neutral frames.
    `n_frames` bounds the neutral search (default: just past the last segment).
    """
    own = labels.segments_for(region, template)
    rows: list[tuple[np.ndarray, int, np.ndarray, int]] = []
    positive_rows: list[np.ndarray] = []
    take_centres: list[float] = []
    for take in labels.takes(own):
        muscle = _muscle_of_take(take[0].gesture, region)
        if muscle is None:
            continue
        take_id = len(take_centres)
        take_centres.append(float(np.mean([(s.start + s.end) / 2 for s in take])))
        for s in take:
            if s.phase in phases and s.start <= s.end:
                rows.append((s.frames(), muscle, segment_intensities(s), take_id))
            if s.phase == "positive":
                positive_rows.append(segment_intensities(s))
    scale = neutral_scale([r[2] for r in rows], positive_rows)
    n_positive = sum(len(r) for r in positive_rows)
    foreign = _foreign_neutral_frames(labels, region, template, own,
                                      int(round(foreign_ratio * n_positive * scale)))
    neutral = np.concatenate([_neutral_frames(labels, n_frames, int(round(neutral_max * scale))),
                              foreign])
    if take_centres:
        centres = np.array(take_centres)
        neutral_take = np.abs(neutral[:, None] - centres[None, :]).argmin(axis=1)
    else:
        neutral_take = np.zeros(len(neutral), np.int64)
    frames = np.concatenate([r[0] for r in rows] + [neutral]).astype(np.int64)
    muscle = np.concatenate([np.full(len(r[0]), r[1]) for r in rows] + [np.full(len(neutral), -1)])
    intensity = np.concatenate([r[2] for r in rows] + [np.zeros(len(neutral))])
    take = np.concatenate([np.full(len(r[0]), r[3]) for r in rows] + [neutral_take])
    return frames, muscle.astype(np.int16), intensity.astype(np.float32), take.astype(np.int16)


def segment_intensities(segment: Segment) -> np.ndarray:
    """Intensity of each frame of a segment, interpolated between the states that bracket it
    (DESIGN §1): a positive rises from 0 before its first frame to 1.0 at its last (the paper's
    j-th of k at j/k, also when no apex follows); an apex holds 1.0; a negative falls from 1.0
    before its first frame (also without an apex before it) to 0 just past its last."""
    k = segment.end - segment.start + 1
    j = np.arange(1, k + 1, dtype=np.float64)
    if segment.phase == "positive":
        return j / k
    if segment.phase == "negative":
        return (k + 1 - j) / (k + 1)
    return np.ones(k)


FAINT = 0.5  # muscle samples below this intensity are the ones a neutral frame competes with


def neutral_scale(muscle_intensities: list[np.ndarray], positive_intensities: list[np.ndarray]) -> float:
    """How many times more faint (< FAINT) muscle samples the CR has than its positive
    segments alone give (at least 1): the neutral budgets grow by it."""
    def faint(rows):
        return sum(int((r < FAINT).sum()) for r in rows)
    return max(1.0, faint(muscle_intensities) / max(faint(positive_intensities), 1))


def _muscle_of_take(gesture: str, region: Region) -> int | None:
    """The class a take of `gesture` trains in `region`: a muscle id, or PSEUDO_BASE + j for the
    region's j-th combination (the RegionModel's label of a pseudo-muscle)."""
    for j, c in enumerate(region.combinations):
        if combination_gesture(c) == gesture:
            return PSEUDO_BASE + j
    for m in region.muscles:
        if gesture_of_muscle(m) == gesture:
            return m
    return None


def _neutral_frames(labels: Labels, n_frames: int | None, neutral_max: int) -> np.ndarray:
    last = max((s.end for s in labels.segments), default=labels.neutral_frame)
    total = n_frames if n_frames is not None else max(last, labels.neutral_frame) + NEUTRAL_MARGIN + 1
    busy = np.zeros(total, bool)
    for s in labels.segments:
        busy[max(0, s.start - NEUTRAL_MARGIN):max(0, min(total, s.end + 1 + NEUTRAL_MARGIN))] = True
    candidates = np.flatnonzero(~busy)
    if len(candidates) > neutral_max:
        candidates = candidates[np.linspace(0, len(candidates) - 1, neutral_max).round().astype(int)]
    chosen = set(candidates.tolist())
    if 0 <= labels.neutral_frame < total:
        chosen.add(labels.neutral_frame)
    return np.array(sorted(chosen), dtype=np.int64)


def _foreign_neutral_frames(labels: Labels, region: Region, template: Template,
                            own: list[Segment], limit: int) -> np.ndarray:
    """Frames of segments that do not hold for `region` (their spilling part), away from its own
    segments (a one-sided label of the other side may overlap this side's take), at most
    `limit`, spread evenly over time so that every foreign gesture is represented."""
    foreign = [s for s in labels.segments
               if is_label_gesture(s.gesture) and s.phase in PHASES and s.start <= s.end
               and region.name not in labels.scope(s, template)
               and not _fires_without_combination(s, region)]
    if not foreign or limit <= 0:
        return np.zeros(0, np.int64)
    candidates = np.unique(np.concatenate([_spilling_frames(s) for s in foreign]))
    for s in own:
        near = (candidates >= s.start - NEUTRAL_MARGIN) & (candidates <= s.end + NEUTRAL_MARGIN)
        candidates = candidates[~near]
    if len(candidates) > limit:
        candidates = candidates[np.linspace(0, len(candidates) - 1, limit).round().astype(int)]
    return candidates.astype(np.int64)


def _fires_without_combination(segment: Segment, region: Region) -> bool:
    """A combination gesture (for every CR) that fires muscles of `region`, which does not hold
    the combination: its frames are no neutral of the region (nor one of its states)."""
    if segment.regions is not None or not is_combination_gesture(segment.gesture):
        return False
    fired = {m for g in segment.gesture.split(COMBINE) for m in muscles_of_gesture(g)}
    return bool(fired & set(region.muscles))


def _spilling_frames(segment: Segment) -> np.ndarray:
    """The frames of a foreign segment whose muscle is at least half on: the apex, the second
    half of a positive, the first half of a negative. Why: a rise's first frames (a fall's
    last) look like the quiet face, already taught by the quiet neutral frames, and crowd out
    this CR's own faint frames in the vote."""
    frames = segment.frames()
    if segment.phase == "positive":
        return frames[len(frames) // 2:]
    if segment.phase == "negative":
        return frames[:(len(frames) + 1) // 2]
    return frames
