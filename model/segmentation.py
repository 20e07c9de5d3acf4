"""Segmenting the calibration video (Qt-free; the Labels page and `coart propose` use it).

- Motion energy: per frame, the mean |blurred Laplacian change from the neutral frame| inside
  the face and inside each CR, on pose-normalised frames. Registration goes through
  model.registration (`registrar_for(project)`), so the technician's hand seeds are honoured.
- Proposals: P/A/N segments from the energy (active runs; rise, plateau, fall), each take given
  to a gesture by which CRs move in it (the CRs holding the gesture's muscles), the gestures
  kept in calibration order so that a missing or extra take shifts nothing after it.
- Problems: model.labels validation plus gestures without a take, gaps inside a take, gestures
  whose number of takes differs from the others', and takes whose motion is another gesture's.
- Label edits used by the page's keys (start a phase at the playhead, the take of a segment).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from model.calibration import combination_gestures
from model.catalogue import GESTURES, gesture_of_muscle, is_combination_gesture
from model.errors import CancelledError, LedError
from model.labels import Labels, Segment
from model.regions import Template
from model.warp import PoseNormaliser

FACE = "whole face"            # energy scope: the union of every CR
DEFAULT_PHASE_FRAMES = 10      # length of a phase started with P/A/N when nothing bounds it
# The Laplacian amplifies pixel noise: unblurred, a gesture raises the mean |change| by only
# ~20 % over the noise floor of the synthetic session; blurring the change (sigma 3 px) before
# the absolute value averages the noise out and leaves a 4x rise.
ENERGY_BLUR_SIGMA = 3.0
PROGRESS_EVERY = 10            # frames between progress reports of the energy worker

# propose_segments: a frame is active when the normalised, smoothed activity exceeds
# ACTIVE_LEVEL; active runs closer than MERGE_GAP frames are one event, shorter than
# MIN_EVENT_FRAMES are noise; the apex is the span where activity stays >= APEX_LEVEL x peak.
ACTIVE_LEVEL = 0.2
APEX_LEVEL = 0.8
MERGE_GAP = 2
MIN_EVENT_FRAMES = 5
SMOOTH_FRAMES = 3
NORMALISE_PERCENTILES = (5.0, 99.0)
# Classifying takes: a gesture's score in a take is the mean activity of its CRs minus that of
# the other CRs (-1..1). Each take of a gesture more or fewer than the expected count costs
# COUNT_PENALTY (so gestures moving the same CRs share the takes evenly, while a clear motion
# outweighs it); a take whose gesture scores MATCH_TOLERANCE below the best is a problem.
COUNT_PENALTY = 0.25
MATCH_TOLERANCE = 0.2


# ---- motion energy -----------------------------------------------------

def drawn_regions(template: Template) -> list:
    return [r for r in template.regions if len(r.polygon) >= 3 and r.mask(template.frame_size).any()]


def motion_energy(source, template: Template, led_reference: np.ndarray, registrar,
                  neutral_frame: int, laplacian_ksize: int = 3, *,
                  progress: Callable[[float, str], None] | None = None,
                  cancel: Callable[[], bool] | None = None) -> dict[str, np.ndarray]:
    """Per frame, the mean |G * (L(frame) − L(neutral))| (L = Laplacian of the pose-normalised
    frame, G a Gaussian blur of ENERGY_BLUR_SIGMA) inside the union of the CRs (key FACE) and
    inside each CR (key = its name). `registrar` (model.registration, from
    `registrar_for(project)`) registers each frame, honouring the technician's seeds; the
    neutral frame's LEDs are `led_reference` by definition. A frame that is not registered
    gets NaN."""
    regions = drawn_regions(template)
    w, h = template.frame_size
    roi = Template(template.frame_size, regions).union_bbox() if regions else (0, 0, w, h)
    x0, y0, x1, y1 = roi
    masks = np.stack([r.mask(template.frame_size)[y0:y1, x0:x1] for r in regions]) if regions \
        else np.ones((0, y1 - y0, x1 - x0), bool)
    face = masks.any(axis=0) if regions else np.ones((y1 - y0, x1 - x0), bool)
    weights = np.concatenate([face[None], masks]).reshape(len(regions) + 1, -1).astype(np.float32)
    weights /= weights.sum(axis=1, keepdims=True)
    normaliser = PoseNormaliser(led_reference, template.frame_size, laplacian_ksize, roi=roi)
    neutral = normaliser.normalise(source.read(neutral_frame), led_reference)[y0:y1, x0:x1]
    n_frames = len(source)
    energy = np.full((len(weights), n_frames), np.nan, np.float32)
    for i, img in enumerate(source):
        if i >= n_frames:
            break
        if cancel is not None and cancel():
            raise CancelledError("motion energy cancelled")
        found = registrar.update(img, i)
        if found.points is not None:
            change = normaliser.normalise(img, found.points)[y0:y1, x0:x1] - neutral
            change = cv2.GaussianBlur(change, (0, 0), ENERGY_BLUR_SIGMA)
            energy[:, i] = weights @ np.abs(change).ravel()
        if progress is not None and i % PROGRESS_EVERY == 0:
            progress(i / n_frames, f"frame {i} of {n_frames}")
    return {FACE: energy[0], **{r.name: energy[k + 1] for k, r in enumerate(regions)}}


def project_motion_energy(project, *, progress: Callable[[float, str], None] | None = None,
                          cancel: Callable[[], bool] | None = None) -> dict[str, np.ndarray]:
    """motion_energy of a project's session video, with its registration and seeds."""
    from model.registration import registrar_for
    if project.led_reference is None:
        raise LedError("the project has no LED reference (LEDs of the neutral frame): seed "
                       "them first")
    neutral = project.labels.neutral_frame if project.labels is not None else 0
    source = project.training_source()
    try:
        return motion_energy(source, project.template, project.led_reference,
                             registrar_for(project), neutral,
                             int(project.settings["laplacian_ksize"]), progress=progress,
                             cancel=cancel)
    finally:
        source.close()


def propose_labels(project, *, progress: Callable[[float, str], None] | None = None,
                   cancel: Callable[[], bool] | None = None) -> Labels:
    """Labels proposed from the session video's motion energy (the neutral frame kept)."""
    energies = project_motion_energy(project, progress=progress, cancel=cancel)
    neutral = project.labels.neutral_frame if project.labels is not None else 0
    return Labels(neutral, propose_segments(energies, template=project.template))


# ---- proposing segments ---------------------------------------------------------------------

def normalised_curve(curve: np.ndarray) -> np.ndarray:
    """NaNs filled from their neighbours, then (x − p5) / (p99 − p5) clipped to [0, 1]."""
    values = np.asarray(curve, np.float64)
    known = np.flatnonzero(np.isfinite(values))
    if known.size == 0:
        return np.zeros(len(values))
    values = np.interp(np.arange(len(values)), known, values[known])
    lo, hi = np.percentile(values, NORMALISE_PERCENTILES)
    return np.clip((values - lo) / (hi - lo), 0.0, 1.0) if hi > lo else np.zeros(len(values))


def activity(energies: dict[str, np.ndarray], scope: str) -> np.ndarray:
    """How active the face is per frame, in [0, 1]. For the whole face: the most active CR, each
    CR normalised to its own range (so a blink counts as much as a smile); for one CR, its own
    curve."""
    if scope != FACE:
        return normalised_curve(energies[scope])
    curves = [normalised_curve(c) for name, c in energies.items() if name != FACE]
    return np.max(curves, axis=0) if curves else normalised_curve(energies[FACE])


def active_runs(level: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (start, end) runs where the smoothed level exceeds ACTIVE_LEVEL, gaps of up to
    MERGE_GAP frames bridged, runs shorter than MIN_EVENT_FRAMES dropped."""
    smooth = np.convolve(level, np.ones(SMOOTH_FRAMES) / SMOOTH_FRAMES, mode="same")
    active = np.concatenate([[False], smooth > ACTIVE_LEVEL, [False]])
    edges = np.flatnonzero(np.diff(active.astype(np.int8)))
    runs = [[int(a), int(b) - 1] for a, b in zip(edges[::2], edges[1::2])]
    merged: list[list[int]] = []
    for run in runs:
        if merged and run[0] - merged[-1][1] - 1 <= MERGE_GAP:
            merged[-1][1] = run[1]
        else:
            merged.append(run)
    return [(a, b) for a, b in merged if b - a + 1 >= MIN_EVENT_FRAMES]


def phases_of_run(level: np.ndarray, start: int, end: int) -> list[tuple[str, int, int]]:
    """positive = the rise up to the plateau, apex = the plateau (>= APEX_LEVEL x peak), negative
    = the fall after it; each at least one frame."""
    window = level[start:end + 1]
    plateau = np.flatnonzero(window >= APEX_LEVEL * window.max())
    apex_start = int(np.clip(start + plateau[0], start + 1, end - 1))
    apex_end = int(np.clip(start + plateau[-1], apex_start, end - 1))
    return [("positive", start, apex_start - 1), ("apex", apex_start, apex_end),
            ("negative", apex_end + 1, end)]


def propose_segments(energies: dict[str, np.ndarray], scope: str = FACE,
                     template: Template | None = None, reps: int | None = None) -> list[Segment]:
    """P/A/N segments from the motion energy: every active run is one take. With `template`
    (whose CRs' muscles say which CRs each gesture moves) each take goes to the gesture whose
    CRs move in it (classify_takes); without, takes go to the gestures in calibration order,
    `reps` (default round(takes / 9)) each."""
    level = activity(energies, scope)
    runs = active_runs(level)
    reps = reps or max(1, round(len(runs) / len(GESTURES)))
    regions = {} if template is None else gesture_regions(template)
    if any(name in energies for crs in regions.values() for name in crs):
        gestures = classify_takes(energies, runs, regions, reps)
    else:
        gestures = [GESTURES[min(k // reps, len(GESTURES) - 1)] for k in range(len(runs))]
    segments = []
    for gesture, (start, end) in zip(gestures, runs):
        segments.extend(Segment(gesture, phase, a, b) for phase, a, b in
                        phases_of_run(level, start, end))
    return segments


# ---- which gesture a take is ------------------------------------------------------------------

def gesture_regions(template: Template) -> dict[str, set[str]]:
    """gesture -> the CRs holding one of its muscles."""
    regions: dict[str, set[str]] = {g: set() for g in GESTURES}
    for region in template.regions:
        for muscle in region.muscles:
            regions.setdefault(gesture_of_muscle(muscle), set()).add(region.name)
    return regions


def gesture_scores(energies: dict[str, np.ndarray], start: int, end: int,
                   regions: dict[str, set[str]]) -> dict[str, float]:
    """Per gesture: the mean activity of its CRs over frames start..end minus that of the other
    CRs (each CR's curve normalised to its own range); gestures without a CR are left out."""
    profile = {name: float(normalised_curve(curve)[start:end + 1].mean())
               for name, curve in energies.items() if name != FACE}
    scores = {}
    for gesture in GESTURES:
        inside = [profile[c] for c in regions.get(gesture, ()) if c in profile]
        outside = [v for c, v in profile.items() if c not in regions.get(gesture, ())]
        if inside:
            scores[gesture] = float(np.mean(inside)) - (float(np.mean(outside)) if outside else 0.0)
    return scores


def classify_takes(energies: dict[str, np.ndarray], runs: list[tuple[int, int]],
                   regions: dict[str, set[str]], reps: int) -> list[str]:
    """The gesture of each take: the assignment, in calibration order (a block of takes per
    gesture, possibly empty), that maximises the takes' scores less COUNT_PENALTY per take a
    gesture has more or fewer than `reps` (dynamic programming over the blocks' ends)."""
    n, gestures = len(runs), list(GESTURES)
    if n == 0:
        return []
    worst = -2.0   # a gesture without CRs scores below any that has them
    score = np.array([[gesture_scores(energies, a, b, regions).get(g, worst) for g in gestures]
                      for a, b in runs])
    prefix = np.vstack([np.zeros(len(gestures)), np.cumsum(score, axis=0)])
    # best[g][k]: the best value of giving takes 0..k-1 to gestures 0..g
    best = np.full((len(gestures), n + 1), -np.inf)
    start_of = np.zeros((len(gestures), n + 1), np.int64)
    for g in range(len(gestures)):
        for k in range(n + 1):
            for j in range(k + 1):   # gesture g gets takes j..k-1
                before = (0.0 if j == 0 else -np.inf) if g == 0 else best[g - 1][j]
                value = before + prefix[k][g] - prefix[j][g] - COUNT_PENALTY * abs(k - j - reps)
                if value > best[g][k]:
                    best[g][k], start_of[g][k] = value, j
    labels, k = [""] * n, n
    for g in range(len(gestures) - 1, -1, -1):
        j = int(start_of[g][k])
        labels[j:k] = [gestures[g]] * (k - j)
        k = j
    return labels


# ---- problems -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Problem:
    message: str
    frame: int
    segment: int | None    # index into labels.segments, when the problem names one


SEGMENT_IN_MESSAGE = re.compile(r"segment (\d+)")


def find_problems(labels: Labels, n_frames: int, template: Template,
                  energies: dict[str, np.ndarray] | None = None,
                  takes_per_gesture: int | None = None) -> list[Problem]:
    """model.labels validation (overlaps, order, segments past the end, unknown names) plus what
    the page can see: gestures without a take, gaps between the phases of a take, gestures with
    another number of takes than `takes_per_gesture` (default: the most common count) and,
    given the motion `energies`, takes in which other CRs move than their gesture's."""
    messages = labels.validate(n_frames, template) + gap_problems(labels)
    labelled = {s.gesture for s in labels.segments if s.phase == "positive"}
    problems = [_problem(m, labels) for m in messages]
    first = labels.segments[0].start if labels.segments else 0
    problems += [Problem(f"gesture {g} has no take (no positive segment)", first, None)
                 for g in GESTURES if g not in labelled]
    problems += combination_problems(labels, template)
    problems += count_problems(labels, takes_per_gesture)
    if energies is not None:
        problems += motion_problems(labels, energies, template, n_frames)
    return problems


def combination_problems(labels: Labels, template) -> list[Problem]:
    """The combinations' (pseudo-muscles') problems: a combination of the template without a
    take, and takes of a combination that no CR lists (they would train nothing)."""
    labelled = {s.gesture for s in labels.segments if s.phase == "positive"}
    first = labels.segments[0].start if labels.segments else 0
    problems = [Problem(f"combination {g} has no take (no positive segment)", first, None)
                for g in combination_gestures(template) if g not in labelled]
    listed = set(combination_gestures(template))
    for index, segment in enumerate(labels.segments):
        if (segment.phase == "positive" and is_combination_gesture(segment.gesture)
                and segment.gesture not in listed and segment.regions is None):
            problems.append(Problem(f"segment {index}: no CR lists the combination "
                                    f"{segment.gesture} (add it on Regions)",
                                    segment.start, index))
    return problems


def gesture_takes(labels: Labels) -> dict[str, list[list[Segment]]]:
    takes: dict[str, list[list[Segment]]] = {}
    for take in labels.takes(labels.segments):
        takes.setdefault(take[0].gesture, []).append(take)
    return takes


def count_problems(labels: Labels, expected: int | None = None) -> list[Problem]:
    """Gestures (with at least one take) whose number of takes is not `expected` (default: the
    most common number among the gestures, the session recording each the same number)."""
    takes = {g: t for g, t in gesture_takes(labels).items() if g in GESTURES}
    counts = [len(t) for t in takes.values()]
    if not counts:
        return []
    if expected is None:
        values, frequency = np.unique(counts, return_counts=True)
        if frequency.max() < 2:   # no count is shared: nothing to compare against
            return []
        expected = int(values[np.argmax(frequency)])
    index = {id(s): i for i, s in enumerate(labels.segments)}
    return [Problem(f"gesture {g} has {len(t)} take{'s' * (len(t) != 1)}, not {expected}",
                    t[0][0].start, index[id(t[0][0])])
            for g, t in takes.items() if len(t) != expected]


def motion_problems(labels: Labels, energies: dict[str, np.ndarray], template: Template,
                    n_frames: int) -> list[Problem]:
    """Takes whose gesture scores well below the best one over the take's frames (another
    gesture's CRs move), as model.segmentation.gesture_scores measures it."""
    regions = gesture_regions(template)
    index = {id(s): i for i, s in enumerate(labels.segments)}
    problems = []
    for gesture, takes in gesture_takes(labels).items():
        for number, take in enumerate(takes, 1):
            start, end = max(0, take[0].start), min(n_frames - 1, take[-1].end)
            if end < start:
                continue
            scores = gesture_scores(energies, start, end, regions)
            if gesture not in scores or not scores:
                continue
            best = max(scores, key=scores.get)
            if scores[gesture] < scores[best] - MATCH_TOLERANCE:
                moving = ", ".join(sorted(regions[best]))
                problems.append(Problem(
                    f"take {number} of {gesture} (frames {start}–{end}) moves {moving} like "
                    f"{best}, not {', '.join(sorted(regions[gesture]))}", start,
                    index[id(take[0])]))
    return problems


def gap_problems(labels: Labels) -> list[str]:
    index = {id(s): i for i, s in enumerate(labels.segments)}
    problems = []
    for take in labels.takes(labels.segments):
        for a, b in zip(take, take[1:]):
            gap = b.start - a.end - 1
            if gap > 0:
                problems.append(f"{b.describe(index[id(b)])}: a gap of {gap} frame"
                                f"{'s' if gap > 1 else ''} after {a.describe(index[id(a)])}")
    return problems


def _problem(message: str, labels: Labels) -> Problem:
    match = SEGMENT_IN_MESSAGE.search(message)
    if match and int(match.group(1)) < len(labels.segments):
        index = int(match.group(1))
        return Problem(message, max(0, labels.segments[index].start), index)
    return Problem(message, max(0, labels.neutral_frame), None)


# ---- label edits ----------------------------------------------------------------------------

def start_phase(segments: list[Segment], gesture: str, phase: str, frame: int,
                n_frames: int) -> int:
    """Start `phase` of `gesture` at `frame`, in place; returns the new segment's index.

    A segment of the gesture starting at `frame` changes phase; one running over `frame` is
    split there (its end goes to the new phase); otherwise the new phase runs until the next
    segment of the gesture, at most DEFAULT_PHASE_FRAMES."""
    own = [(i, s) for i, s in enumerate(segments) if s.gesture == gesture]
    for i, s in own:
        if s.start == frame:
            s.phase = phase
            return i
    for i, s in own:
        if s.start < frame <= s.end:
            segments.append(Segment(gesture, phase, frame, s.end, s.regions))
            s.end = frame - 1
            return len(segments) - 1
    following = [s.start for _, s in own if s.start > frame]
    end = min([frame + DEFAULT_PHASE_FRAMES - 1, n_frames - 1] + [f - 1 for f in following])
    segments.append(Segment(gesture, phase, frame, end))
    return len(segments) - 1


def take_of(labels: Labels, index: int) -> list[int]:
    """Indices of the segments in the take of segment `index`."""
    segment = labels.segments[index]
    for take in labels.takes([s for s in labels.segments if s.gesture == segment.gesture]):
        if any(s is segment for s in take):
            return [i for i, s in enumerate(labels.segments) if any(s is t for t in take)]
    return [index]
