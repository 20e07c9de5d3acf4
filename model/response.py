"""Response curves per muscle (issue 16 §4; the paper's linear-intensity assumption made
editable): a few control points (x = analysed intensity, y = output intensity, both 0..1) joined
by a monotone cubic (Fritsch-Carlson), so a curve never overshoots or turns back between points.

Stored in the project's "puppet" setting as {"curves": {muscle name: [[x, y], ...]}}; a muscle
without a curve is the identity. `fit_from_calibration` builds the curve that turns the training
frames' appearance change (the distance of their signatures from the CR's neutral ones) into a
linear ramp.
"""
from __future__ import annotations

import numpy as np

from model.catalogue import MUSCLES, N_MUSCLES
from model.errors import CoartError

MAX_POINTS = 12
IDENTITY = ((0.0, 0.0), (1.0, 1.0))


class CurveError(CoartError):
    pass


def check_points(points, name: str = "curve") -> tuple[tuple[float, float], ...]:
    """Validated control points: 2..12 pairs in 0..1, x strictly increasing, y not decreasing."""
    try:
        pts = tuple((float(x), float(y)) for x, y in points)
    except (TypeError, ValueError):
        raise CurveError(f"{name}: control points must be [x, y] pairs of numbers") from None
    if not 2 <= len(pts) <= MAX_POINTS:
        raise CurveError(f"{name}: needs 2 to {MAX_POINTS} control points, got {len(pts)}")
    xs, ys = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))
            and xs.min() >= 0 and xs.max() <= 1 and ys.min() >= 0 and ys.max() <= 1):
        raise CurveError(f"{name}: control points must lie in 0..1")
    if np.any(np.diff(xs) <= 0):
        raise CurveError(f"{name}: control points' x must increase")
    if np.any(np.diff(ys) < 0):
        raise CurveError(f"{name}: a response curve must not decrease (monotone)")
    return pts


class ResponseCurve:
    """A monotone piecewise cubic Hermite through the points; flat beyond the end points."""

    def __init__(self, points=IDENTITY):
        self.points = check_points(points)
        self.x = np.array([p[0] for p in self.points])
        self.y = np.array([p[1] for p in self.points])
        self.slopes = _fritsch_carlson_slopes(self.x, self.y)

    @property
    def is_identity(self) -> bool:
        return self.points == IDENTITY

    def __call__(self, value):
        v = np.clip(np.asarray(value, np.float64), self.x[0], self.x[-1])
        i = np.clip(np.searchsorted(self.x, v, side="right") - 1, 0, len(self.x) - 2)
        h = self.x[i + 1] - self.x[i]
        t = (v - self.x[i]) / h
        t2, t3 = t * t, t * t * t
        out = ((2 * t3 - 3 * t2 + 1) * self.y[i] + (t3 - 2 * t2 + t) * h * self.slopes[i]
               + (-2 * t3 + 3 * t2) * self.y[i + 1] + (t3 - t2) * h * self.slopes[i + 1])
        return np.clip(out, 0.0, 1.0)


def _fritsch_carlson_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    delta = np.diff(y) / np.diff(x)
    m = np.empty(len(x))
    m[0], m[-1] = delta[0], delta[-1]
    m[1:-1] = (delta[:-1] + delta[1:]) / 2
    m[1:-1][(delta[:-1] * delta[1:]) <= 0] = 0.0
    for k, d in enumerate(delta):
        if d == 0:
            m[k] = m[k + 1] = 0.0
            continue
        a, b = m[k] / d, m[k + 1] / d
        s = a * a + b * b
        if s > 9:               # Fritsch-Carlson: keep (a, b) in the circle of radius 3
            tau = 3.0 / np.sqrt(s)
            m[k], m[k + 1] = tau * a * d, tau * b * d
    return m


class ResponseCurves:
    """One curve per muscle (identity where none), applied to a (16,) state vector."""

    def __init__(self, curves: dict[str, list] | None = None):
        self.by_muscle: dict[int, ResponseCurve] = {}
        for name, points in (curves or {}).items():
            muscle = _muscle_id(name)
            curve = ResponseCurve(check_points(points, f"curve of {name}"))
            if not curve.is_identity:
                self.by_muscle[muscle] = curve

    def __bool__(self) -> bool:
        return bool(self.by_muscle)

    def apply(self, state: np.ndarray) -> np.ndarray:
        out = np.asarray(state, np.float32).copy()
        for m, curve in self.by_muscle.items():
            if out[m] > 0:
                out[m] = np.float32(curve(out[m]))
        return out


def _muscle_id(name: str) -> int:
    for m in MUSCLES:
        if m.name == name:
            return m.id
    raise CurveError(f"response curve for {name!r}: not a muscle of the catalogue")


def fit_from_calibration(model, muscle: int, n_points: int = 5) -> list[list[float]]:
    """The curve turning the training frames' appearance change into a linear ramp.

    `model` is the CR's RegionModel; appearance = distance of each training signature of
    `muscle` from the mean of the CR's neutral signatures, scaled so the strongest is 1. Control
    points at evenly spaced analysed intensities take the median appearance there (made
    monotone), so output = appearance: a muscle whose look changes early gets a curve that rises
    early."""
    if not 0 <= muscle < N_MUSCLES:
        raise CurveError(f"fit from calibration: no muscle {muscle}")
    signatures = np.asarray(model.signatures, np.float64)
    own = np.asarray(model.muscle) == muscle
    neutral = np.asarray(model.muscle) == -1
    if own.sum() < 3 or not neutral.any():
        raise CurveError(f"{model.region}: too few training frames of {MUSCLES[muscle].name} "
                         "(or no neutral ones) to fit a response curve")
    centre = signatures[neutral].mean(axis=0)
    appearance = np.linalg.norm(signatures[own] - centre, axis=1)
    appearance -= np.median(np.linalg.norm(signatures[neutral] - centre, axis=1))
    intensity = np.asarray(model.intensity, np.float64)[own]
    top = np.percentile(appearance, 95)
    if top <= 0:
        raise CurveError(f"{model.region}: {MUSCLES[muscle].name} does not change the look")
    appearance = np.clip(appearance / top, 0.0, 1.0)
    xs = np.linspace(0.0, 1.0, n_points)
    width = 0.5 / (n_points - 1)
    ys = [0.0]
    for x in xs[1:-1]:
        near = np.abs(intensity - x) <= width
        ys.append(float(np.median(appearance[near])) if near.any() else x)
    ys.append(1.0)
    ys = np.clip(np.maximum.accumulate(ys), 0.0, 1.0)
    return [[round(float(x), 4), round(float(y), 4)] for x, y in zip(xs, ys)]
