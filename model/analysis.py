"""Per-frame analysis (DESIGN §1 steps 1-4) and the states CSV (DESIGN §4).

Per frame: track the LEDs, pose-normalise (warp) only the box holding every CR
(model.training.Descriptor, the same as in training), copy each CR's rectangle out of it, project
it with the CR's projection folded with the descriptor's Laplacian, blur and feather (so the frame
is neither filtered nor blurred), normalise and compare with every training signature; the CR's state comes from its
nearest signatures (model.training.nearest_signatures_state: the nearest picks the muscle, a
neutral majority of the NEIGHBOURS nearest makes the CR neutral, their inverse-distance weighted
intensities give the intensity). The state vector has at most one non-zero intensity per CR.

Everything that does not depend on the frame is precomputed in the constructor: each CR's
rectangle and folded projection, the signatures of all CRs stacked, and one row per CR of
signature labels, so the neighbour search runs on all CRs at once. The full normalised frame
(last_normalised, for display) is only built when read.

Registration goes through model.registration (the project's registrar, with the technician's
seeds where they apply). A frame that cannot be registered still yields a result, flagged
led_status "lost", with NaN distances: never a confident state. Offline (`analyze_source`,
`iter_analysis`) a gap of at most `max_gap` lost frames between two registered frames is
analysed on interpolated points and flagged "interpolated"; a longer gap *holds the previous
frame's states* (neutral before the first registered frame) and stays "lost", because a
character that snaps to neutral for a dropped frame flickers, while a held pose is invisible.
Live (`analyze_frame`) the character holds for `hold_frames` and then eases to neutral over
`ease_frames` (the project's "lost_hold_s"/"lost_ease_s" at the video's rate).

Temporal stabilisation (optional, `Stabiliser`): a CR only changes muscle when the new muscle
has won for `hold_frames` consecutive frames, or beats the current one by `margin` in cosine
similarity; intensity can be smoothed exponentially. It is off by default (`DEFAULT_STABILISER`):
on held-out synthetic performances it lowered active-CR accuracy (onsets are delayed by the
hold) without reducing neutral false positives; a project can turn it on with the setting
"stabilisation": true.

`NeutralMedian` (setting "neutral_median", off by default: measured worse, see the class) is a
causal 3-frame median of the CR states against one-frame neutral false positives.
"""
from __future__ import annotations

import csv
import itertools
import math
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from model.aligned import aligned_empty
from model.catalogue import MUSCLES, N_MUSCLES, PSEUDO_BASE, components, muscle_name
from model.errors import CancelledError, SourceError, TrainingError
from model.fold_cache import cached_folds, fold_key
from model.leds import LedParams
from model.regions import Template
from model.registration import (DEFAULT_MAX_GAP, FrameRegistration, LedRegistrar, Registrar,
                                fill_gaps_stream, max_gap_of, registrar_for)
from model.training import EPS, Descriptor, NearestSignatures, RegionModel


@dataclass(frozen=True, init=False)
class RegionState:
    muscle: int       # -1 = neutral
    intensity: float  # 0 for neutral
    distance: float   # to the nearest signature; NaN when the LEDs were lost
    # A pseudo-muscle's id (model.catalogue.pseudo_id) when the state is a combination: every
    # muscle of it is at `intensity`, and `muscle` is its first, for readers of one muscle.
    combination: int = -1

    def __init__(self, muscle: int, intensity: float, distance: float, combination: int = -1):
        # Into the instance's dict rather than through the frozen dataclass's object.__setattr__
        # per field: one is made per CR and frame (measured 9 states 7.4 -> 4.1 us).
        fields = self.__dict__
        fields["muscle"], fields["intensity"], fields["distance"] = muscle, intensity, distance
        fields["combination"] = combination

    @property
    def muscles(self) -> tuple[int, ...]:
        """The muscles this state drives: none, one, or a combination's."""
        return components(self.combination if self.combination >= 0 else self.muscle)

    def name(self) -> str:
        if self.muscle < 0:
            return "neutral"
        if self.combination >= 0:
            return f"{muscle_name(self.combination)}@{self.intensity:.2f}"
        return f"{MUSCLES[self.muscle].name}@{self.intensity:.2f}"


NEUTRAL_STATE = RegionState(-1, 0.0, math.nan)


@dataclass
class FrameResult:
    index: int
    state: np.ndarray                 # float32 (16,)
    led_status: str                   # model.registration.STATUSES
    regions: dict[str, RegionState]
    points: np.ndarray | None = None  # the registration (4, 2) in the frame; None when lost
    confidence: float = 1.0           # of the registration; 0 when lost


@dataclass(frozen=True)
class Stabiliser:
    hold_frames: int = 2      # frames a new muscle must win in a row before the CR switches
    margin: float = 0.05      # ... unless it beats the current muscle by this cosine similarity
    smoothing: float = 0.0    # intensity ← s·previous + (1−s)·new, while the muscle stays


class NeutralMedian:
    """A causal 3-frame median of each CR's state, against one-frame neutral false positives:
    a CR is active when its latest active muscle won at least two of the last three tracked
    frames, with the median of the three intensities of that muscle (0 where another or no
    muscle was active). Onsets come one frame later. Vectorised over the CRs. Off by default
    (setting "neutral_median"): measured on the real-face bench (ICA, engine labels) it *raises*
    neutral false positives (base 0.014 -> 0.025, mirror 0.015 -> 0.029, subtle 0.004 -> 0.017:
    a CR stays on one frame past each offset) and intensity MAE (base 0.033 -> 0.056: the lag);
    the isolated false positives it removes are rare."""

    FRAMES = 3

    def __init__(self, n_regions: int):
        self.muscle = np.full((self.FRAMES, n_regions), -1, np.int64)
        self.intensity = np.zeros((self.FRAMES, n_regions))

    def reset(self) -> None:
        self.muscle[...] = -1
        self.intensity[...] = 0.0

    def __call__(self, states: list[RegionState]) -> list[RegionState]:
        self.muscle = np.roll(self.muscle, -1, axis=0)
        self.intensity = np.roll(self.intensity, -1, axis=0)
        self.muscle[-1] = [s.muscle for s in states]
        self.intensity[-1] = [s.intensity for s in states]
        active = self.muscle >= 0
        latest = np.where(active[-1], self.muscle[-1], np.where(active[-2], self.muscle[-2], -1))
        same = self.muscle == latest[None, :]
        level = np.median(np.where(same, self.intensity, 0.0), axis=0)
        keep = (same.sum(axis=0) >= 2) & (latest >= 0)
        return [RegionState(int(m), float(i), s.distance) if k else RegionState(-1, 0.0, s.distance)
                for m, i, k, s in zip(latest.tolist(), level.tolist(), keep.tolist(), states)]


PADDING = -2  # muscle label of the padding in _AllRegions' per-CR rows (-1 is neutral)

DEFAULT_STABILISER = None  # measured: hysteresis lags onsets and lowers accuracy (report)
DEFAULT_LOST_HOLD_S = 0.5    # live: a lost frame holds the last state this long ...
DEFAULT_LOST_EASE_S = 0.5    # ... then eases to neutral over this long
DEFAULT_FPS = 30.0
# Offline, frames classified per GEMM: measured 100 -> 44 us/frame at 16; past ~64 the batch
# leaves L2 and it slows again.
OFFLINE_BATCH = 16


class _RegionClassifier:
    """One CR's signatures sorted by muscle (so the stabilised path finds the best match of every
    muscle with one `np.maximum.reduceat`), and its temporal state for that path, which keeps
    the single nearest signature's intensity."""

    def __init__(self, model: RegionModel, projection: np.ndarray | None, pixel_offset: int,
                 k_offset: int):
        self.name = model.region
        self.projection = projection
        n_inputs = model.n_pixels if projection is None else projection.shape[1]
        self.pixels = slice(pixel_offset, pixel_offset + n_inputs)
        self.k = model.n_pixels if model.uses_identity else model.M.shape[0]
        self.coefficients = slice(k_offset, k_offset + self.k)
        order = np.argsort(model.muscle, kind="stable")
        self.signatures = np.ascontiguousarray(model.signatures[order])
        self.intensity = model.intensity[order]
        self.muscle = model.muscle[order]
        self.group_start = np.flatnonzero(np.r_[True, self.muscle[1:] != self.muscle[:-1]])
        self.group_muscle = self.muscle[self.group_start].astype(int)
        self.reset()

    def reset(self) -> None:
        self.current = -1           # index into group_muscle, -1 = nothing yet
        self.candidate = -1
        self.candidate_run = 0
        self.intensity_now = 0.0

    def classify_stabilised(self, similarity: np.ndarray, stabiliser: Stabiliser) -> RegionState:
        best_of_group = np.maximum.reduceat(similarity, self.group_start)
        group = self._stabilise(int(best_of_group.argmax()), best_of_group, stabiliser)
        start = self.group_start[group]
        stop = self.group_start[group + 1] if group + 1 < len(self.group_start) else len(similarity)
        best = start + int(similarity[start:stop].argmax())
        muscle = int(self.group_muscle[group])
        intensity = float(self.intensity[best]) if muscle >= 0 else 0.0
        if stabiliser.smoothing > 0 and group == self.current and muscle >= 0:
            intensity = stabiliser.smoothing * self.intensity_now + (1 - stabiliser.smoothing) * intensity
        self.current, self.intensity_now = group, intensity
        distance = math.sqrt(max(2.0 - 2.0 * float(similarity[best]), 0.0))
        return RegionState(muscle, intensity, distance)

    def _stabilise(self, winner: int, best_of_group: np.ndarray, s: Stabiliser) -> int:
        if self.current < 0 or winner == self.current:
            self.candidate, self.candidate_run = -1, 0
            return winner
        self.candidate_run = self.candidate_run + 1 if winner == self.candidate else 1
        self.candidate = winner
        lead = best_of_group[winner] - best_of_group[self.current]
        if self.candidate_run >= s.hold_frames or lead > s.margin:
            self.candidate, self.candidate_run = -1, 0
            return winner
        return self.current


class _AllRegions:
    """Classify every CR of a frame with a fixed number of numpy calls: one projection per CR,
    the rest vectorised over all CRs.

    When every CR has a projection, the coefficients are one (CRs, longest k) matrix, zero-padded,
    and the signatures one (CRs, most signatures, longest k) stack, so normalising and comparing
    take one call each (measured: 9 small matmuls cost more in call overhead than in arithmetic).
    The implicit identity of "pixels" models has thousands of coefficients, too many to pad: then
    each CR's coefficients and signature product are computed one by one."""

    def __init__(self, ordered: list[RegionModel], projections: list[np.ndarray | None]):
        pixel_offsets = np.cumsum([0] + [m.n_pixels if p is None else p.shape[1]
                                         for m, p in zip(ordered, projections)])
        k_sizes = [m.n_pixels if m.uses_identity else m.M.shape[0] for m in ordered]
        k_offsets = np.cumsum([0] + k_sizes)
        self.regions = [_RegionClassifier(m, proj, int(p), int(k)) for m, proj, p, k
                        in zip(ordered, projections, pixel_offsets, k_offsets)]
        self.n_inputs = int(pixel_offsets[-1])
        self.k_start, self.k_size = k_offsets[:-1], np.array(k_sizes)
        self.coefficients = np.empty(int(k_offsets[-1]), np.float32)
        # The k-NN rule runs on all CRs at once: one row of similarities per CR, padded to the
        # longest with similarity -inf and muscle PADDING, so padding never counts as a neighbour.
        n_signatures = [len(m.muscle) for m in ordered]
        shape = (len(ordered), max(n_signatures))
        self.similarity = np.full(shape, -np.inf, np.float32)
        self.muscle = np.full(shape, PADDING, np.int16)
        self.intensity = np.zeros(shape, np.float32)
        for row, r in enumerate(self.regions):
            self.muscle[row, :len(r.muscle)] = r.muscle
            self.intensity[row, :len(r.muscle)] = r.intensity
        # The rule on these labels, prepared once; and a batch's, the labels once per frame (kept
        # for the next batch of as many frames).
        self.rule = self._batch_rule = NearestSignatures(self.muscle, self.intensity)
        self.stacked = all(r.projection is not None for r in self.regions)
        if self.stacked:
            self.coefficients = np.zeros((len(ordered), max(k_sizes)), np.float32)
            self.signatures = np.zeros((*shape, max(k_sizes)), np.float32)
            for row, r in enumerate(self.regions):
                self.signatures[row, :len(r.muscle), :r.k] = r.signatures
            # Padded signatures are zero: adding -inf there makes their similarity -inf.
            self.padding = np.where(self.muscle == PADDING, -np.inf, 0).astype(np.float32)
            # (projection, its inputs in features(), its row of coefficients) per CR, made once:
            # measured 10 % off similarities() against looking them up per frame.
            self._projecting = [(r.projection, r.pixels, self.coefficients[row, :r.k])
                                for row, r in enumerate(self.regions)]

    def reset(self) -> None:
        for r in self.regions:
            r.reset()

    def similarities(self, pixels: np.ndarray) -> np.ndarray:
        """(CRs, most signatures) cosine similarity of each CR's coefficients to its signatures."""
        if not self.stacked:
            return self._similarities_one_by_one(pixels)
        for projection, inputs, coefficients in self._projecting:
            # Measured: np.dot into the row beats assigning its result (36 → 33 us) and
            # matmul(..., out=coefficients).
            np.dot(projection, pixels[inputs], out=coefficients)
        return self._similarities_of_coefficients()

    def _similarities_of_coefficients(self) -> np.ndarray:
        c = self.coefficients
        c /= np.maximum(np.sqrt(np.einsum("ij,ij->i", c, c)), EPS)[:, None]  # padding stays 0
        np.matmul(self.signatures, c[:, :, None], out=self.similarity[:, :, None])
        self.similarity += self.padding
        return self.similarity

    def _batch_similarities(self, pixels: np.ndarray, out: np.ndarray) -> None:
        """similarities() of each row of `pixels` into `out` (frames, CRs, most signatures),
        with the very same calls per frame, but the projections applied CR by CR to every
        frame: each CR's projection (~130 kB) then stays in cache for the batch instead of all
        of them (1.2 MB on the demo, more than L2) streaming in again for every frame."""
        coefficients = np.zeros((len(pixels), *self.coefficients.shape), np.float32)
        for row, (projection, inputs, own) in enumerate(self._projecting):
            # A stack of matrix-vector products: matmul runs the GEMV of np.dot for each frame
            # (the same bits, test) in one call (offline 37 → 23 us a frame).
            np.matmul(projection, pixels[:, inputs, None], out=coefficients[:, row, :len(own), None])
        # _similarities_of_coefficients on all frames at once: elementwise operations, the
        # einsum's reduction over each row and matmul's GEMV per (frame, CR) are the very
        # kernels of one frame (bit-identical, test), in 5 numpy calls instead of 5 per frame.
        c = coefficients
        c /= np.maximum(np.sqrt(np.einsum("fij,fij->fi", c, c)), EPS)[:, :, None]
        np.matmul(self.signatures, c[:, :, :, None], out=out[:, :, :, None])
        out += self.padding
        if len(out):   # left as one frame's call leaves them (the last frame's)
            self.coefficients[...], self.similarity[...] = c[-1], out[-1]

    def classify_batch(self, pixels: np.ndarray, stabiliser: Stabiliser | None
                       ) -> list[list[RegionState]]:
        """classify() of each row of `pixels` (frames, n_inputs), in order (the stabiliser's
        state advances frame by frame as it would one frame at a time)."""
        if not self.stacked:
            return [self.classify(row, stabiliser) for row in pixels]
        # Each frame's similarities come from the very calls of classify() (a GEMM over the
        # batch rounds differently from a GEMV per frame, and the inverse-distance weights
        # magnify that near an exact match: measured 3e-5 on intensities); the k-NN rule, the
        # most numpy calls per frame, runs once on the whole batch, row by row the same.
        n, (n_regions, n_signatures) = len(pixels), self.similarity.shape
        similarity = np.empty((n, n_regions, n_signatures), np.float32)
        self._batch_similarities(pixels, similarity)
        if stabiliser is not None:
            return [[r.classify_stabilised(frame[row, :len(r.muscle)], stabiliser)
                     for row, r in enumerate(self.regions)] for frame in similarity]
        if len(self._batch_rule.muscle) != n * n_regions:
            self._batch_rule = NearestSignatures(np.tile(self.muscle, (n, 1)), np.tile(self.intensity, (n, 1)))
        muscle, intensity, best = self._batch_rule(similarity.reshape(n * n_regions, n_signatures))
        distance = np.sqrt(np.maximum(2.0 - 2.0 * best, 0.0))
        states = [RegionState(m, i, d) for m, i, d
                  in zip(muscle.tolist(), intensity.tolist(), distance.tolist())]
        return [states[f * n_regions:(f + 1) * n_regions] for f in range(n)]

    def _similarities_one_by_one(self, pixels: np.ndarray) -> np.ndarray:
        c = self.coefficients
        for r in self.regions:
            if r.projection is None:
                c[r.coefficients] = pixels[r.pixels]
            else:
                np.matmul(r.projection, pixels[r.pixels], out=c[r.coefficients])
        norms = np.maximum(np.sqrt(np.add.reduceat(c * c, self.k_start)), EPS)
        unit = c / np.repeat(norms, self.k_size)
        for row, r in enumerate(self.regions):
            np.matmul(r.signatures, unit[r.coefficients], out=self.similarity[row, :len(r.muscle)])
        return self.similarity

    def classify(self, pixels: np.ndarray, stabiliser: Stabiliser | None) -> list[RegionState]:
        similarity = self.similarities(pixels)
        if stabiliser is not None:
            return [r.classify_stabilised(similarity[row, :len(r.muscle)], stabiliser)
                    for row, r in enumerate(self.regions)]
        muscle, intensity, best = self.rule.states(similarity)
        # Both vectors have unit length, so ‖K − s‖² = 2 − 2 K·s.
        distance = np.sqrt(np.maximum(2.0 - 2.0 * best, 0.0))
        return [RegionState(m, i, d) for m, i, d in zip(muscle, intensity, distance.tolist())]


class Analyzer:
    def __init__(self, reference_leds, template: Template, models: dict[str, RegionModel],
                 led_params: LedParams | None = None, laplacian_ksize: int | None = None,
                 stabilise: Stabiliser | None = DEFAULT_STABILISER, neutral_median: bool = False, *,
                 registrar: Registrar | None = None, max_gap: int = DEFAULT_MAX_GAP,
                 hold_frames: int = round(DEFAULT_LOST_HOLD_S * DEFAULT_FPS),
                 ease_frames: int = round(DEFAULT_LOST_EASE_S * DEFAULT_FPS)):
        """`laplacian_ksize` defaults to the one the models were trained with; a different
        one raises TrainingError (the CRs must be retrained). `registrar` defaults to LED
        tracking with `led_params`; `max_gap` is the offline interpolation limit, `hold_frames`
        and `ease_frames` the live behaviour on lost frames (module docstring)."""
        self.template = template
        self.stabiliser = stabilise
        self.frame_size = template.frame_size
        ksize, blur, feather = self._check_models(template, models, laplacian_ksize)
        self.descriptor = Descriptor(reference_leds, template, ksize, blur, feather)
        self.registrar = registrar or LedRegistrar(led_params or LedParams())
        self.max_gap = int(max_gap)
        self.hold_frames, self.ease_frames = int(hold_frames), int(ease_frames)
        self._lost_run = 0
        self.region_names = template.names()
        ordered = [models[n] for n in self.region_names]
        # With a projection, the Laplacian, the blur and the feather weights are linear maps in
        # front of it and fold into it, so a frame needs none of them: c = M·(w ∘ G*(Λ W)) = M''·W
        # on the rectangle of the warped box around the CR's pixels dilated by both kernels.
        # Copying each CR's rectangle out of the box is measured faster than gathering its
        # pixels, and the rectangles hold only ~10 % more pixels. The implicit identity of
        # "pixels" models cannot fold; they gather their pixels and weight them.
        self._folded = not any(m.uses_identity for m in ordered)
        if self._folded:
            inputs = cached_folds(fold_key(ordered, template.regions, self.descriptor),
                                  [len(m.M) for m in ordered], lambda: self._fold(ordered))
            projections = [projection for _, projection in inputs]
        else:
            self.gather_index = self.descriptor.box_index(np.concatenate([m.pixel_index for m in ordered]))
            self.gather_weight = np.concatenate([self.descriptor.pixel_weights(r) for r in template.regions])
            projections = [None if m.uses_identity else np.ascontiguousarray(m.M) for m in ordered]
        self.classifier = _AllRegions(ordered, projections)
        if self._folded:
            # Every frame is warped into one box, so each CR's rectangle of it is a view made
            # once: (where in features(), that view, its shape), for each CR (the copies 30 → 24
            # us a frame, and the warp allocates nothing).
            bx0, by0, bx1, by1 = self.normaliser.box
            self._box = np.empty((by1 - by0, bx1 - bx0), np.float32)
            self._rectangles = [(r.pixels, self._box[rows, cols], (rows.stop - rows.start, cols.stop - cols.start))
                                for ((rows, cols), _), r in zip(inputs, self.classifier.regions)]
        self._last_normalised: np.ndarray | None = None
        self._warped_box: np.ndarray | None = None  # the folded path's, until last_normalised is read
        self._previous = {n: NEUTRAL_STATE for n in self.region_names}
        self.median = NeutralMedian(len(self.region_names)) if neutral_median else None
        # CRs with pseudo-muscles: their class labels PSEUDO_BASE + j become combination states.
        self._pseudo = {n: models[n] for n in self.region_names if models[n].combinations}

    def _fold(self, ordered: list[RegionModel]) -> list[tuple[tuple[slice, slice], np.ndarray]]:
        return [_fold_laplacian(*_fold_descriptor(m, r, self.descriptor), self.normaliser)
                for m, r in zip(ordered, self.template.regions)]

    @staticmethod
    def _check_models(template: Template, models: dict[str, RegionModel],
                      laplacian_ksize: int | None) -> tuple[int, float, float]:
        untrained = [n for n in template.names() if n not in models]
        if untrained:
            raise TrainingError(f"untrained CR{'s' if len(untrained) > 1 else ''}: "
                                f"{', '.join(untrained)}; train before analysing")
        for r in template.regions:
            if not np.array_equal(models[r.name].pixel_index, r.pixel_index(template.frame_size)):
                raise TrainingError(f"region {r.name}: its polygon changed since it was trained; "
                                    f"retrain it")
            if tuple(models[r.name].combinations) != tuple(r.combinations):
                raise TrainingError(f"region {r.name}: its combinations (pseudo-muscles) changed "
                                    f"since it was trained; retrain it")
        first = models[template.regions[0].name]
        wanted = (laplacian_ksize if laplacian_ksize is not None else first.laplacian_ksize,
                  first.blur, first.feather_width)
        for r in template.regions:
            m = models[r.name]
            if (m.laplacian_ksize, m.blur, m.feather_width) != wanted:
                raise TrainingError(
                    f"region {r.name}: trained with Laplacian {m.laplacian_ksize}, blur {m.blur:g}, "
                    f"feather {m.feather_width:g}; analysing with Laplacian {wanted[0]}, blur "
                    f"{wanted[1]:g}, feather {wanted[2]:g}; retrain it")
        return wanted

    @classmethod
    def from_project(cls, project, *, fps: float = DEFAULT_FPS, session: bool = False) -> Analyzer:
        """The project's analyzer; `session`: the video is the session video (the technician's
        seeds apply), `fps`: its frame rate (the live hold and ease are settings in seconds)."""
        stabilise = Stabiliser() if project.settings.get("stabilisation", False) else DEFAULT_STABILISER
        ksize = project.settings.get("laplacian_ksize")
        hold = _seconds(project.settings.get("lost_hold_s"), DEFAULT_LOST_HOLD_S)
        ease = _seconds(project.settings.get("lost_ease_s"), DEFAULT_LOST_EASE_S)
        return cls(project.led_reference, project.template, project.models, project.led_params,
                   int(ksize) if ksize is not None else None, stabilise,
                   bool(project.settings.get("neutral_median", False)),
                   registrar=registrar_for(project, seeds=session), max_gap=max_gap_of(project),
                   hold_frames=round(hold * fps), ease_frames=round(ease * fps))

    @property
    def tracker(self):
        """The LED tracker of an LED registrar (None for another method)."""
        return getattr(self.registrar, "tracker", None)

    @property
    def last_points(self) -> np.ndarray | None:
        """The registrar's most recent good points (kept through lost frames)."""
        return self.registrar.last_points

    def reset(self) -> None:
        """Forget the registration and the temporal state, e.g. before a new video."""
        self.registrar.reset()
        self.classifier.reset()
        if self.median is not None:
            self.median.reset()
        self._previous = {n: NEUTRAL_STATE for n in self.region_names}
        self._lost_run = 0

    def _check_frame(self, img: np.ndarray, index: int) -> None:
        if img.shape[:2] != (self.frame_size[1], self.frame_size[0]):
            raise SourceError(f"frame {index} is {img.shape[1]}x{img.shape[0]}, the CR template "
                              f"expects {self.frame_size[0]}x{self.frame_size[1]}")

    def analyze_frame(self, img: np.ndarray, index: int = 0) -> FrameResult:
        """One frame, live: a lost frame holds the last state, then eases it to neutral."""
        self._check_frame(img, index)
        return self.analyze_registered(img, index, self.registrar.update(img, index), ease=True)

    def analyze_registered(self, img: np.ndarray, index: int, reg: FrameRegistration, *,
                           ease: bool = False) -> FrameResult:
        """One frame whose registration is known (lost: held, and eased when `ease`)."""
        if reg.points is None:
            self._lost_run += 1
            fade = 1.0
            if ease and self._lost_run > self.hold_frames:
                fade = max(0.0, 1.0 - (self._lost_run - self.hold_frames) / max(self.ease_frames, 1))
            states = {n: (RegionState(s.muscle, s.intensity * fade, math.nan, s.combination) if fade > 0
                          else NEUTRAL_STATE) for n, s in self._previous.items()}
            return FrameResult(index, state_vector(states.values()), reg.status, states, None, 0.0)
        return self._tracked_result(index, reg, self.classify_features(self.features(img, reg.points)))

    def _tracked_result(self, index: int, reg: FrameRegistration,
                        states: dict[str, RegionState]) -> FrameResult:
        self._lost_run = 0
        if self._pseudo:
            states = combination_states(states, self._pseudo)
        self._previous = states
        return FrameResult(index, state_vector(states.values()), reg.status, states, reg.points,
                           reg.confidence)

    def iter_analysis(self, frames: Iterable[np.ndarray], *, max_gap: int | None = None,
                      cancel: Callable[[], bool] | None = None, batch: int = OFFLINE_BATCH
                      ) -> Iterator[tuple[np.ndarray, FrameResult]]:
        """(frame, result) for every frame, in order, offline: gaps of at most `max_gap` (the
        analyzer's by default) lost frames are analysed on interpolated points; results come
        at most that many frames late, plus `batch` frames: registration and warp run frame by
        frame (tracking follows the previous frame), the classification of `batch` frames at
        once (the same states as analyze_registered frame by frame, up to float32 rounding)."""
        gap = self.max_gap if max_gap is None else max_gap

        def registered():
            for i, img in enumerate(frames):
                if cancel is not None and cancel():
                    raise CancelledError("analysis cancelled")
                self._check_frame(img, i)
                yield (i, img), self.registrar.update(img, i)

        batch = max(int(batch), 1)
        # The features of a batch's tracked frames are written into one buffer, row by row:
        # measured 20 us/frame for stacking fresh per-frame vectors (and their page faults).
        rows = np.empty((batch, self.classifier.n_inputs), np.float32)
        pending: list[tuple[np.ndarray, int, FrameRegistration, bool]] = []
        n_tracked = 0
        for (i, img), reg in fill_gaps_stream(registered(), gap):
            tracked = reg.points is not None
            if tracked:
                self.features(img, reg.points, out=rows[n_tracked])
                n_tracked += 1
            pending.append((img, i, reg, tracked))
            if len(pending) >= batch:
                yield from self._classify_pending(pending, rows[:n_tracked])
                pending, n_tracked = [], 0
        yield from self._classify_pending(pending, rows[:n_tracked])

    def _classify_pending(self, pending: list, rows: np.ndarray
                          ) -> Iterator[tuple[np.ndarray, FrameResult]]:
        """The results of frames whose features are computed (`rows`, one per tracked frame of
        `pending`), in order: the tracked ones classified together, the lost ones holding the
        state before them."""
        batched = iter(self.classifier.classify_batch(rows, self.stabiliser) if len(rows) else ())
        for img, i, reg, tracked in pending:
            if not tracked:
                yield img, self.analyze_registered(img, i, reg)
                continue
            states = next(batched)
            if self.median is not None:
                states = self.median(states)
            yield img, self._tracked_result(i, reg, dict(zip(self.region_names, states)))

    # The two stages of a tracked frame, public so that `coart bench` can time them apart.
    def features(self, img: np.ndarray, leds: np.ndarray, *, out: np.ndarray | None = None
                 ) -> np.ndarray:
        """Descriptor pixels of every CR, concatenated in template order (see region_slices):
        with folded projections each CR's rectangle of the warped box (before the Laplacian),
        else its blurred, feathered pixels; written into `out` (float32, contiguous) when
        given. Also sets last_normalised."""
        if self._folded:
            box = self.normaliser.warp_box(img, leds, out=self._box)
            if box is not self._box:   # OpenCV allocated anew: the rectangles view the buffer
                self._box[...] = box
            self._warped_box, self._last_normalised = self._box, None
            # Allocated after the warp, whose temporaries are then free (measured 13 us/frame
            # live against allocating first).
            pixels = np.empty(self.classifier.n_inputs, np.float32) if out is None else out
            for in_pixels, rectangle, shape in self._rectangles:
                pixels[in_pixels].reshape(shape)[...] = rectangle
            return pixels
        normalised, box = self.descriptor.compute(img, leds)
        self._warped_box, self._last_normalised = None, normalised
        pixels = np.empty(self.classifier.n_inputs, np.float32) if out is None else out
        np.multiply(box.ravel()[self.gather_index], self.gather_weight, out=pixels)
        return pixels

    @property
    def last_normalised(self) -> np.ndarray | None:
        """The last tracked frame normalised (h, w) float32, 0 outside the descriptor box; None
        before one. Built when first read: analysis itself only needs the box."""
        if self._last_normalised is None and self._warped_box is not None:
            normaliser = self.normaliser
            self._last_normalised = normaliser.full_frame(normaliser.laplacian(self._warped_box))
        return self._last_normalised

    def classify_features(self, pixels: np.ndarray) -> dict[str, RegionState]:
        """Each CR's state from features(); advances the stabiliser and the median when set."""
        states = self.classifier.classify(pixels, self.stabiliser)
        if self.median is not None:
            states = self.median(states)
        return dict(zip(self.region_names, states))

    @property
    def region_slices(self) -> dict[str, slice]:
        """Where each CR's pixel vector lies in features()."""
        return {r.name: r.pixels for r in self.classifier.regions}

    @property
    def normaliser(self):
        """The PoseNormaliser of the descriptor box (warp + Laplacian, before blur)."""
        return self.descriptor.normaliser

    def analyze_source(self, source, *, progress: Callable[[float, str], None] | None = None,
                       cancel: Callable[[], bool] | None = None) -> list[FrameResult]:
        """Analyse every frame of a FrameSource (or an (N, H, W) array) in order, offline
        (short gaps interpolated, see iter_analysis)."""
        return list(self.iter_source(source, progress=progress, cancel=cancel))

    def iter_source(self, source, *, progress: Callable[[float, str], None] | None = None,
                    cancel: Callable[[], bool] | None = None) -> Iterator[FrameResult]:
        """analyze_source as a stream: results in frame order as they are ready (a long video
        in bounded memory)."""
        total = len(source)
        for i, (_, result) in enumerate(self.iter_analysis(iter(source), cancel=cancel)):
            yield result
            if progress is not None and i % 25 == 0:
                progress(i / max(total, 1), f"frame {i}/{total}")
        if progress is not None:
            progress(1.0, "analysed")


def _fold_descriptor(model: RegionModel, region, descriptor: Descriptor
                     ) -> tuple[tuple[slice, slice], np.ndarray]:
    """(the box rectangle around the CR's pixels dilated by the blur kernel, M' = M·diag(w)·G on
    that rectangle, one raster-order row per coefficient, 0 outside the dilation).

    The Gaussian is symmetric, so the adjoint of blurring is blurring: each row of M, weighted
    and scattered into the box, is blurred with the same kernel. CR pixels lie at least the
    kernel radius inside the box, so the training blur's border handling never reaches them.
    """
    x0, y0, x1, y1 = descriptor.box
    shape = (y1 - y0, x1 - x0)
    index = descriptor.box_index(model.pixel_index)
    rows, cols = np.divmod(index, shape[1])
    radius = descriptor.blur_ksize // 2 if descriptor.blur > 0 else 0
    rectangle = (slice(max(int(rows.min()) - radius, 0), min(int(rows.max()) + radius + 1, shape[0])),
                 slice(max(int(cols.min()) - radius, 0), min(int(cols.max()) + radius + 1, shape[1])))
    # Both stacks aligned, so each image lies at the same address offset in every run: the
    # blur gives the same bits (model.aligned).
    weighted = aligned_empty((len(model.M), shape[0] * shape[1]), np.float32)
    weighted[...] = 0
    weighted[:, index] = model.M * descriptor.pixel_weights(region)[None, :]
    images = weighted.reshape(-1, *shape)
    if descriptor.blur > 0:
        ksize = descriptor.blur_ksize
        blurred = aligned_empty(images.shape, np.float32)
        for image, out in zip(images, blurred):
            cv2.GaussianBlur(image, (ksize, ksize), descriptor.blur, dst=out,
                             borderType=cv2.BORDER_CONSTANT)
        images = blurred
    return rectangle, np.ascontiguousarray(images[:, rectangle[0], rectangle[1]].reshape(len(images), -1))


def _fold_laplacian(rectangle: tuple[slice, slice], projection: np.ndarray, normaliser
                    ) -> tuple[tuple[slice, slice], np.ndarray]:
    """(the rectangle of the normaliser's warped box around `rectangle` (of the descriptor box)
    dilated by the Laplacian's radius, M'' with M''·W = M'·Λ(W) on it).

    Each tap of the kernel adds its weight times M' to the column of the pixel it reads. Where
    the frame clips the box, OpenCV's Laplacian reflects at the border (reflect 101), so the
    taps reflect too: the fold is exact there as well.
    """
    kernel = normaliser.laplacian_kernel()
    radius = kernel.shape[0] // 2
    bx0, by0, bx1, by1 = normaliser.box
    height, width = by1 - by0, bx1 - bx0
    row0, col0 = (s.start for s in normaliser.roi_in_box)
    rows = np.arange(rectangle[0].start, rectangle[0].stop) + row0
    cols = np.arange(rectangle[1].start, rectangle[1].stop) + col0
    out_rows = slice(max(int(rows[0]) - radius, 0), min(int(rows[-1]) + radius + 1, height))
    out_cols = slice(max(int(cols[0]) - radius, 0), min(int(cols[-1]) + radius + 1, width))
    coefficients = projection.astype(np.float64).reshape(len(projection), len(rows), len(cols))
    folded = np.zeros((len(projection), out_rows.stop - out_rows.start, out_cols.stop - out_cols.start))
    for (dy, dx), weight in np.ndenumerate(kernel):
        if weight != 0:
            read_rows = _reflect_101(rows + dy - radius, height) - out_rows.start
            read_cols = _reflect_101(cols + dx - radius, width) - out_cols.start
            if _is_run(read_rows) and _is_run(read_cols):   # no reflection: one addition each
                folded[:, read_rows[0]:read_rows[-1] + 1, read_cols[0]:read_cols[-1] + 1] += \
                    weight * coefficients
            else:
                np.add.at(folded, (slice(None), read_rows[:, None], read_cols[None, :]),
                          weight * coefficients)
    return (out_rows, out_cols), folded.reshape(len(projection), -1).astype(np.float32)


def _is_run(index: np.ndarray) -> bool:
    """Whether the indices are consecutive and ascending (each read once, as a slice)."""
    return bool(np.all(np.diff(index) == 1))


def _reflect_101(index: np.ndarray, size: int) -> np.ndarray:
    """OpenCV's BORDER_REFLECT_101 of indices at most size - 1 outside [0, size)."""
    return np.where(index < 0, -index, np.where(index >= size, 2 * (size - 1) - index, index))


def _seconds(value, default: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return default
    return max(float(value), 0.0)


def state_vector(states) -> np.ndarray:
    vector = np.zeros(N_MUSCLES, np.float32)
    for s in states:
        if s.muscle >= 0:
            vector[s.muscle] = s.intensity
            if s.combination >= 0:   # a pseudo-muscle drives all its muscles
                vector[list(components(s.combination))] = s.intensity
    return vector


def combination_states(states: dict[str, RegionState], models: dict[str, RegionModel]
                       ) -> dict[str, RegionState]:
    """`states` with each class label PSEUDO_BASE + j of a CR's model made the state of its
    j-th combination (muscle = the combination's first muscle)."""
    out = dict(states)
    for name, model in models.items():
        s = states.get(name)
        if s is not None and s.muscle >= PSEUDO_BASE:
            combination = model.state_id(s.muscle)
            out[name] = RegionState(components(combination)[0], s.intensity, s.distance, combination)
    return out


# ---- states CSV ------------------------------------------------------------------------------
MUSCLE_COLUMNS = [f"m{i}" for i in range(N_MUSCLES)]


MAX_STATES_ROWS = 10_000_000        # 92 hours at 30 fps
MAX_STATES_CSV_BYTES = 8 * 1024 ** 3
_CSV_CHUNK_ROWS = 16384


def states_csv_header(template: Template) -> list[str]:
    names = template.names()
    return ["frame", *MUSCLE_COLUMNS, *(f"{n}_state" for n in names),
            *(f"{n}_distance" for n in names), "led_status"]


def states_csv_row(r: FrameResult, names: list[str]) -> list:
    states = [r.regions.get(n, NEUTRAL_STATE) for n in names]
    return [r.index, *(f"{v:.4f}" for v in r.state), *(s.name() for s in states),
            *("" if math.isnan(s.distance) else f"{s.distance:.4f}" for s in states),
            r.led_status]


def write_states_csv(path: str | Path, results: Iterable[FrameResult], template: Template) -> int:
    """frame,m0..m15, then <CR>_state (e.g. "zygomatic_left@0.75"), <CR>_distance, led_status.

    `results` may be a generator: rows are written as they come (bounded memory), into a
    temporary file renamed over `path` at the end (model.outputs.atomic_file); on any error
    nothing is left and an earlier file is untouched. Returns the number of rows."""
    from model.outputs import atomic_file
    names = template.names()
    # CR names the csv module would quote go through it; others are written as plain lines,
    # formatted by one %-format each (measured 15 -> 8 us/row, the same bytes).
    plain = not any(c in n for n in names for c in ',"\r\n') and not any(n != n.strip() for n in names)
    rows = 0
    with atomic_file(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(states_csv_header(template))
            lines = []
            for r in results:
                if plain:
                    lines.append(_states_csv_line(r, names))
                    if len(lines) == _CSV_WRITE_LINES:
                        f.write("".join(lines))
                        lines = []
                else:
                    writer.writerow(states_csv_row(r, names))
                rows += 1
            f.write("".join(lines))
    return rows


_CSV_WRITE_LINES = 256
_CSV_STATE_FORMAT = ",".join(["%.4f"] * N_MUSCLES)


def _states_csv_line(r: FrameResult, names: list[str]) -> str:
    """states_csv_row as the line csv.writer writes when no cell needs quoting."""
    states = [r.regions.get(n, NEUTRAL_STATE) for n in names]
    distances = ["" if d != d else "%.4f" % d for d in [s.distance for s in states]]  # NaN: ""
    return "%d,%s,%s,%s,%s\n" % (r.index, _CSV_STATE_FORMAT % tuple(r.state.tolist()),
                                ",".join([s.name() for s in states]), ",".join(distances),
                                r.led_status)


def read_states_csv(path: str | Path, *, max_rows: int = MAX_STATES_ROWS) -> tuple[np.ndarray, np.ndarray]:
    """(frames int64 (n,), states float32 (n, 16)); SourceError naming the file and row.

    Read line by line into numpy chunks (a million rows take ~70 MB, not Python lists of
    floats); a regular file only, at most `max_rows` rows."""
    from model.fileio import open_regular
    path = Path(path)
    fd = open_regular(path, SourceError, "the states CSV")
    try:
        if os.fstat(fd).st_size > MAX_STATES_CSV_BYTES:
            raise SourceError(f"{path}: too large for a states CSV (at most {MAX_STATES_CSV_BYTES} bytes)")
        capacity = min(_count_lines(fd), max_rows + 1)
        os.lseek(fd, 0, os.SEEK_SET)
        with os.fdopen(fd, "r", encoding="utf-8", newline="") as f:
            fd = None
            return _read_states_rows(path, _leading_cells(f), max_rows, capacity)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SourceError(f"{path}: cannot read the states CSV ({str(err)[:160]})") from None
    finally:
        if fd is not None:
            os.close(fd)


MAX_CSV_LINE = 1 << 20


def _leading_cells(lines) -> Iterator[list[str]]:
    """The first 1 + 16 cells of each line: a plain split (what write_states_csv writes), the
    csv module only for a line with quotes. Lines are read one at a time, at most 1 MiB each."""
    for line in iter(lambda: lines.readline(MAX_CSV_LINE + 1), ""):
        if len(line) > MAX_CSV_LINE:
            raise csv.Error(f"a line longer than {MAX_CSV_LINE} characters")
        line = line.rstrip("\r\n")
        if '"' in line:
            yield next(csv.reader([line]), [])[:1 + N_MUSCLES]
        else:
            yield line.split(",", 1 + N_MUSCLES)[:1 + N_MUSCLES]


def _count_lines(fd: int) -> int:
    """Line breaks in the file (read in 1 MiB blocks), so the arrays are allocated once."""
    n = 0
    while block := os.read(fd, 1 << 20):
        n += block.count(b"\n")
    return n + 1


def _read_states_rows(path: Path, reader, max_rows: int, capacity: int
                      ) -> tuple[np.ndarray, np.ndarray]:
    header = next(reader, None)
    if header is None or header[:1 + N_MUSCLES] != ["frame", *MUSCLE_COLUMNS]:
        raise SourceError(f"{path}: not a states CSV (the header must start frame,m0,...,m15)")
    all_frames = np.zeros(capacity, np.int64)
    all_states = np.zeros((capacity, N_MUSCLES), np.float32)
    frames, states = [], []
    first_line = 2
    n = 0

    def flush() -> None:
        start = first_line - 2
        all_frames[start:start + len(frames)] = _parse_frames(path, frames, first_line)
        all_states[start:start + len(frames)] = _parse_states(path, states, first_line)

    for line, row in enumerate(reader, start=2):
        if len(row) < 1 + N_MUSCLES:
            if row == [""]:
                raise SourceError(f"{path}: row {line} is empty")
            raise SourceError(f"{path}: row {line} is malformed (it has {len(row)} fields, needs "
                              f"at least {1 + N_MUSCLES})")
        n += 1
        if n > max_rows:
            raise SourceError(f"{path}: more than {max_rows} rows; not read")
        if n > capacity:   # the file grew while it was read
            raise SourceError(f"{path}: changed while it was read")
        frames.append(row[0])
        states.append(row[1:])
        if len(frames) == _CSV_CHUNK_ROWS:
            flush()
            frames, states, first_line = [], [], line + 1
    if frames:
        flush()
    return all_frames[:n], all_states[:n]


def _is_frame_number(cell: str) -> bool:
    return cell.isascii() and cell.isdigit() and len(cell) <= 12


def _parse_frames(path: Path, cells: list[str], first_line: int) -> np.ndarray:
    if not (all(map(str.isdigit, cells)) and "".join(cells).isascii()
            and max(map(len, cells)) <= 12):
        for i, c in enumerate(cells):
            if not _is_frame_number(c):
                raise SourceError(f"{path}: row {first_line + i} is malformed (frame {c[:20]!r} "
                                  "is not a frame number)")
    return np.fromiter(map(int, cells), np.int64, count=len(cells))


def _parse_states(path: Path, cells: list[list[str]], first_line: int) -> np.ndarray:
    try:
        values = np.fromiter(map(float, itertools.chain.from_iterable(cells)), np.float32,
                             count=len(cells) * N_MUSCLES).reshape(len(cells), N_MUSCLES)
    except ValueError:
        values = None
    if values is not None:
        bad = ~(np.isfinite(values) & (values >= 0) & (values <= 1))
        if not bad.any():
            return values
        first = int(np.flatnonzero(bad.any(axis=1))[0])
        raise SourceError(f"{path}: row {first_line + first} needs 16 intensities in [0, 1]")
    for i, row in enumerate(cells):
        try:
            [float(v) for v in row]
        except ValueError as err:
            raise SourceError(f"{path}: row {first_line + i} is malformed ({err})") from None
    raise SourceError(f"{path}: malformed rows from line {first_line}")
