"""Finding and tracking the four glasses LEDs (DESIGN §1, step 1).

Full detection (`detect_leds`): threshold and binarise; connected components; keep the clusters
whose area lies in [area_min, area_max] (fractions of the image) and whose compactness p²/a
(contour perimeter and area; 4π for a disc) is below `max_compactness`; among those choose the
four of most similar area that also form a plausible quadrilateral (convex, not collinear, close
to a parallelogram). With the automatic threshold a short ladder of levels between the image's
peak (the LEDs are near-saturated) and its median is tried, brightest first, so a brighter face
or a lighting gradient does not merge the LEDs with the skin. When no single level gives four,
the candidates of all levels are pooled (each blob at the highest level where it passes), so
each LED may be cut at its own level: an LED with a soft (Gaussian) profile is too small above
a high level and merges with bright skin below a low one, and on a real face (a lit cheek beside
one LED, a dark hairline beside another) no one level suits all four. Measured on the
photographed-face benchmark (tests/bench_realface.py): frames lost 53 -> 0 of 500 with strong
noise, 919 -> 0 of 2044 with slightly smaller LEDs.

Finding is not measuring (`measure_blob`): a blob found at a high level is only its saturated
core, whose noisy edge makes the centre jitter; each found LED is measured on its whole soft
blob, intensity-weighted, one step above the lowest level where it is still isolated (clear of
the skin around it, filling its box, its centroid not pulled to one side). A core that shares
the finding level with bright skin beside it is first cut at the higher level where it is
round (`round_core`). When the paper's area floor (0.13 %) finds nothing, the floor is lowered
(`find_area_factor`): soft LEDs near the floor show only a small core above the levels where
they stay apart from the cheek. Whatever found them, the four must be equally bright at their
peaks (LEDs saturate; a lit cheek does not quite) and clear of the image edge.

Learned bounds (`learn_bounds`, `LedBounds`): the session's reference LEDs (found or seeded on
the neutral frame) give the level that cuts every core and the core area there, stored in
LedParams (reference_level, reference_area). A lost track is re-acquired with one threshold of
the frame at that level and the components of the learned size (`_acquire`, ~0.1 ms; a
blackout ends at the count of bright pixels), so re-acquisition is immediate on the first frame
where the four are visible; the paper's ladder runs only every FULL_SEARCH_EVERY lost frames
(in case the LEDs dimmed), and its four must be equally bright. Without learned bounds (an old project) the
tracker learns them from its first detection.

Tracking (`LedTracker`): each centroid is predicted from its velocity and only a small window
around each prediction is examined, with that LED's finding threshold. When the window holds
more than the LED above that threshold (bright skin, the rim of the glasses, a highlight) only
the blob nearest the prediction counts; it must have an area close to the last frame's, not
touch the window edge and not be elongated, and the four together must keep their order and
shape. The centre is then measured at the LED's soft level when the window holds only it there
(and the soft centre agrees with the core's). Otherwise the frame is re-acquired
("redetected"); failing that it is "lost" (points None) and the last good points are kept for
the next prediction. On the photographed face (tests/bench_realface.py, mirror config)
requiring the window to hold nothing else sent 424 of 500 frames to full detection; keeping the
nearest blob tracks 499 of 500. A manual seed (four clicks) is refined to the nearest blob
centroids (`refine_seed`; `reference_from_clicks` snaps them one by one and keeps a click on
a hidden LED where it is).

Points are float64 (4, 2) arrays of (x, y) ordered TL, TR, BL, BR.
"""
from __future__ import annotations

import functools
import itertools
import math
from dataclasses import asdict, dataclass, fields, replace

import cv2
import numpy as np

from model.errors import LedError

STATUSES = ("tracked", "redetected", "seeded", "lost")
# Candidates beyond this many (the brightest are kept) would make the 4-subset search explode.
MAX_CANDIDATES = 12
# The lowest rung, as a fraction of the way from the peak down to the median. Pooling keeps each
# blob at its highest passing rung, so a deep ladder cannot merge an LED that a higher rung found;
# it finds LEDs over dark hair whose soft edge passes the area floor only at a lower level.
LADDER_DEPTH = 0.75


@dataclass
class LedParams:
    """Every detection and tracking threshold, with the paper's defaults where it gives them."""

    threshold: int | None = None        # binarisation level 0..255; None = automatic ladder
    area_min: float = 0.0013            # blob area, fraction of the image area (paper: 0.13 %)
    area_max: float = 0.008             # (paper: 0.8 %)
    max_compactness: float = 20.0       # p²/a bound; a disc is 4π ≈ 12.6, a 3:1 ellipse ≈ 19
    area_ratio_max: float = 2.5         # largest / smallest area among the four
    max_shape_deviation: float = 0.6    # distance from a parallelogram, relative to the side length
    auto_levels: int = 6                # rungs of the automatic threshold ladder
    search_radius: float = 12.0         # px a centroid may stray from its prediction while tracked
    max_elongation: float = 2.5         # ratio of principal axes of a tracked blob (moments)
    max_area_change: float = 1.6        # tracked blob area vs the previous frame, either way
    max_shape_change: float = 0.2       # relative change of the quad's sides between frames
    seed_radius: float = 25.0           # px from a click to the blob it selects
    find_area_factor: float = 0.25      # area floor x this when nothing passes the paper's floor
    # Learned from the session's reference LEDs (found or seeded on the neutral frame, see
    # learn_bounds): the level that cuts every LED's core and the core's area there. When set,
    # a lost track is re-acquired with one threshold of the frame at that level.
    reference_level: int | None = None
    reference_area: float | None = None
    area_tolerance: float = 3.0         # re-acquired core area within reference_area x/÷ this

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> LedParams:
        if not isinstance(d, dict):
            raise LedError(f"LED parameters must be an object, got {type(d).__name__}")
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise LedError(f"unknown LED parameter(s): {', '.join(unknown)}")
        values = {}
        for name, value in d.items():
            values[name] = _checked_param(name, value)
        params = cls(**values)
        params.validate()
        return params

    def validate(self) -> None:
        if self.threshold is not None and not 0 <= self.threshold <= 254:
            raise LedError(f"LED parameter threshold must be within 0..254, got {self.threshold}")
        if not 0 < self.area_min < self.area_max < 1:
            raise LedError(f"LED parameters need 0 < area_min < area_max < 1, "
                           f"got {self.area_min} and {self.area_max}")
        if self.reference_level is not None and not 1 <= self.reference_level <= 254:
            raise LedError(f"LED parameter reference_level must be within 1..254, "
                           f"got {self.reference_level}")
        if self.reference_area is not None and not self.reference_area > 0:
            raise LedError(f"LED parameter reference_area must be positive, got {self.reference_area}")
        if not 0 < self.find_area_factor <= 1:
            raise LedError(f"LED parameter find_area_factor must be within (0, 1], "
                           f"got {self.find_area_factor}")
        if self.auto_levels < 1:
            raise LedError(f"LED parameter auto_levels must be at least 1, got {self.auto_levels}")
        for name in ("max_compactness", "area_ratio_max", "max_shape_deviation", "search_radius",
                     "max_elongation", "max_area_change", "max_shape_change", "seed_radius",
                     "area_tolerance"):
            if not getattr(self, name) > 0:
                raise LedError(f"LED parameter {name} must be positive, got {getattr(self, name)}")


_INT_PARAMS = {"threshold", "auto_levels", "reference_level"}
_OPTIONAL_PARAMS = {"threshold", "reference_level", "reference_area"}


def _checked_param(name: str, value):
    if name in _OPTIONAL_PARAMS and value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise LedError(f"LED parameter {name} must be a number, got {type(value).__name__} {value!r}")
    if name in _INT_PARAMS:
        if not float(value).is_integer():
            raise LedError(f"LED parameter {name} must be an integer, got {value!r}")
        return int(value)
    if not math.isfinite(value):
        raise LedError(f"LED parameter {name} must be finite, got {value!r}")
    return float(value)


@dataclass
class LedResult:
    points: np.ndarray | None   # (4, 2) float64 TL, TR, BL, BR; None when lost
    status: str                 # one of STATUSES

    @property
    def found(self) -> bool:
        return self.points is not None


@dataclass
class _Blobs:
    """The four LEDs of a detection: centres (TL, TR, BL, BR), areas in px, and the threshold
    each was cut at (all equal unless the detection pooled the ladder's levels)."""

    points: np.ndarray
    areas: np.ndarray
    thresholds: tuple[int, int, int, int]
    # The level each centre is measured at (the lowest where the blob stayed isolated, see
    # measure_blob); None = the finding thresholds.
    soft: tuple[int, int, int, int] | None = None


# ----------------------------------------------------------------------------- geometry

# These run on four points, several times per frame: plain floats beat numpy at this size.

def order_quad(points: np.ndarray) -> np.ndarray:
    """Indices that put four points in TL, TR, BL, BR order, robust to a roll up to ±30° and more.

    The points are taken in cyclic order around their centroid; of the four rotations of that
    cycle, the upright one has its top/bottom edges closest to +x and its left/right edges
    closest to +y (summed angular deviations), which also tolerates trapezoids and shear.
    """
    pts = np.asarray(points, float).tolist()
    mx = sum(p[0] for p in pts) / 4
    my = sum(p[1] for p in pts) / 4
    cycle = sorted(range(4), key=lambda i: math.atan2(pts[i][1] - my, pts[i][0] - mx))  # clockwise (y down)
    best, best_cost = None, math.inf
    for k in range(4):
        tl, tr, br, bl = cycle[k:] + cycle[:k]
        hx = pts[tr][0] - pts[tl][0] + pts[br][0] - pts[bl][0]
        hy = pts[tr][1] - pts[tl][1] + pts[br][1] - pts[bl][1]
        vx = pts[bl][0] - pts[tl][0] + pts[br][0] - pts[tr][0]
        vy = pts[bl][1] - pts[tl][1] + pts[br][1] - pts[tr][1]
        cost = abs(math.atan2(hy, hx)) + abs(math.atan2(-vx, vy))  # both 0 when upright
        if cost < best_cost:
            best, best_cost = [tl, tr, bl, br], cost
    return np.array(best)


def quad_shape_deviation(quad: np.ndarray) -> float:
    """How far an ordered quad (TL, TR, BL, BR) is from a convex parallelogram; inf if not.

    0 for a parallelogram: the mismatch of opposite sides relative to the mean side length.
    Non-convex or nearly collinear quads (tiny area for their sides) are inf.
    """
    tl, tr, bl, br = quad.tolist() if isinstance(quad, np.ndarray) else quad
    # Written out (it runs on every tracked frame): the ring TL -> TR -> BR -> BL, its edges,
    # the turns between consecutive edges, in the order the sums were always taken.
    (ax, ay), (bx, by), (cx, cy), (dx, dy) = tl, tr, br, bl
    e0x, e0y, e1x, e1y = bx - ax, by - ay, cx - bx, cy - by
    e2x, e2y, e3x, e3y = dx - cx, dy - cy, ax - dx, ay - dy
    mean_side = (math.hypot(e0x, e0y) + math.hypot(e1x, e1y) + math.hypot(e2x, e2y)
                 + math.hypot(e3x, e3y)) / 4
    if mean_side <= 0 or min(e0x * e1y - e0y * e1x, e1x * e2y - e1y * e2x,
                             e2x * e3y - e2y * e3x, e3x * e0y - e3y * e0x) <= 0:
        return math.inf
    # Shoelace area; twice the area is the sum of the cross products of consecutive vertices.
    area = 0.5 * abs((ax * by - ay * bx) + (bx * cy - by * cx) + (cx * dy - cy * dx)
                     + (dx * ay - dy * ax))
    if area < 0.05 * mean_side ** 2:
        return math.inf
    mismatch = (math.hypot(tr[0] - tl[0] - br[0] + bl[0], tr[1] - tl[1] - br[1] + bl[1])
                + math.hypot(bl[0] - tl[0] - br[0] + tr[0], bl[1] - tl[1] - br[1] + tr[1]))
    return mismatch / (2 * mean_side)


def _quad_sides(quad: np.ndarray) -> list[float]:
    """Lengths of the top, bottom, left and right sides of an ordered quad."""
    tl, tr, bl, br = np.asarray(quad, float).tolist()
    return [math.dist(tl, tr), math.dist(bl, br), math.dist(tl, bl), math.dist(tr, br)]


# ----------------------------------------------------------------------------- detection

def automatic_thresholds(img: np.ndarray, levels: int) -> list[int]:
    """Thresholds from near the image peak down towards its median, brightest first.

    LEDs are near-saturated, so they stay above a level close to the peak whatever the lighting
    does to the face; lower rungs recover dimmer LEDs (off-axis, compressed video).
    """
    sample = img[::4, ::4]
    peak = int(img.max())
    median = float(np.median(sample))
    span = peak - median
    if span < 8:
        return []
    fractions = np.linspace(0.15, LADDER_DEPTH, levels) if levels > 1 else np.array([0.3])
    return sorted({int(round(peak - f * span)) for f in fractions}, reverse=True)


def _blob_centroid(img: np.ndarray, mask: np.ndarray, x0: int, y0: int, threshold: int) -> tuple[float, float]:
    """Sub-pixel centre of a blob: moments of (I - threshold)+ restricted to its mask."""
    weights = np.where(mask, img.astype(np.float32) - threshold, 0.0).astype(np.float32)
    # Summed here rather than with cv2.moments, which returns m00 = 0 for some tiny patches
    # (2x2, 1x2 px: a high fixed threshold leaves blobs that small).
    total = float(weights.sum(dtype=np.float64))
    if total <= 0:  # no pixel above the threshold: the mask's plain centre
        ys, xs = np.nonzero(mask)
        if len(xs) == 0:
            return float(x0), float(y0)
        return x0 + float(xs.mean()), y0 + float(ys.mean())
    ys, xs = np.indices(weights.shape)
    return (x0 + float((xs * weights).sum(dtype=np.float64)) / total,
            y0 + float((ys * weights).sum(dtype=np.float64)) / total)


def _compactness(mask: np.ndarray) -> float:
    padded = np.pad(mask.astype(np.uint8), 1)
    contours, _ = cv2.findContours(padded, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=len)
    area = cv2.contourArea(contour)
    if area <= 0:
        return math.inf
    return cv2.arcLength(contour, True) ** 2 / area


def _candidates(img: np.ndarray, threshold: int, params: LedParams):
    """Compact blobs within the area range: (centres (n, 2), areas (n,), brightness (n,))."""
    _, binary = cv2.threshold(img, threshold, 255, cv2.THRESH_BINARY)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8,
                                                           ltype=_label_type(img.shape))
    image_area = img.shape[0] * img.shape[1]
    areas = stats[1:, cv2.CC_STAT_AREA]
    in_range = np.flatnonzero((areas >= params.area_min * image_area) & (areas <= params.area_max * image_area)) + 1
    centres, kept_areas, brightness = [], [], []
    for label in in_range:
        x, y, w, h = stats[label, :4]
        mask = labels[y:y + h, x:x + w] == label
        if _compactness(mask) > params.max_compactness:
            continue
        patch = img[y:y + h, x:x + w]
        centres.append(_blob_centroid(patch, mask, x, y, threshold))
        kept_areas.append(stats[label, cv2.CC_STAT_AREA])
        brightness.append(float(patch[mask].mean()))
    return np.array(centres, float).reshape(-1, 2), np.array(kept_areas, float), np.array(brightness)


def _label_type(shape: tuple[int, int]) -> int:
    """16-bit labels for connectedComponentsWithStats where they cannot overflow: 8-connected
    components lie at least a pixel apart, so an h x w image holds at most ceil(h/2) * ceil(w/2)
    of them (the labels are half the memory to write: a failed detection on the demo frames
    8.8 -> 4.8 ms)."""
    h, w = shape
    return cv2.CV_16U if ((h + 1) // 2) * ((w + 1) // 2) < 1 << 16 else cv2.CV_32S


def _best_four(centres: np.ndarray, areas: np.ndarray, brightness: np.ndarray, params: LedParams,
               prior: np.ndarray | None):
    """Indices (TL, TR, BL, BR) of the 4-subset of most similar area forming a plausible quad
    (closest to `prior` if given), or None."""
    keep = np.arange(len(centres))
    if len(centres) > MAX_CANDIDATES:
        if prior is not None:
            nearest = np.linalg.norm(centres[:, None, :] - prior[None], axis=2).min(axis=1)
            keep = np.argsort(nearest)[:MAX_CANDIDATES]
        else:
            keep = np.argsort(-brightness)[:MAX_CANDIDATES]
        centres, areas = centres[keep], areas[keep]
    best, best_score = None, math.inf
    for combo in itertools.combinations(range(len(centres)), 4):
        combo = np.array(combo)
        ratio = areas[combo].max() / areas[combo].min()
        if ratio > params.area_ratio_max:
            continue
        quad_idx = combo[order_quad(centres[combo])]
        quad = centres[quad_idx]
        deviation = quad_shape_deviation(quad)
        if deviation > params.max_shape_deviation:
            continue
        score = math.log(ratio) + deviation
        if prior is not None:
            score += float(np.linalg.norm(quad - prior, axis=1).mean()) / (sum(_quad_sides(prior)) / 4)
        if score < best_score:
            best, best_score = quad_idx, score
    return None if best is None else keep[best]


def _detect(img: np.ndarray, params: LedParams, prior: np.ndarray | None = None) -> _Blobs | None:
    """Find the four LEDs (the paper's area window, then a lower floor: an LED whose soft edge
    merges with the skin before its core passes the floor), then measure each on its soft blob."""
    img = _as_grey(img)
    found = _find(img, params, prior)
    if found is not None and not _led_like(img, found.points):
        found = None  # a spot of bright skin stood in for an LED
    if found is None and params.find_area_factor < 1:
        found = _find(img, replace(params, area_min=params.area_min * params.find_area_factor), prior)
        if found is not None and not _led_like(img, found.points):
            found = None
    return None if found is None else measure_blobs(img, found)


# Spots of bright skin (a lit cheek) can pass for an LED, more so below the paper's floor; four
# LEDs are equally bright (within this many grey levels at their peaks: they saturate) and none
# is cut by the image edge.
PEAK_SPREAD = 6
EDGE_MARGIN = 3


def _led_like(img: np.ndarray, points: np.ndarray) -> bool:
    h, w = img.shape
    peaks = []
    for x, y in points.tolist():
        if not (EDGE_MARGIN <= x < w - EDGE_MARGIN and EDGE_MARGIN <= y < h - EDGE_MARGIN):
            return False
        cx, cy = int(round(x)), int(round(y))
        peaks.append(int(img[max(cy - 2, 0):cy + 3, max(cx - 2, 0):cx + 3].max()))
    return max(peaks) - min(peaks) <= PEAK_SPREAD


def _find(img: np.ndarray, params: LedParams, prior: np.ndarray | None) -> _Blobs | None:
    levels = [params.threshold] if params.threshold is not None else automatic_thresholds(img, params.auto_levels)
    per_level = []
    for threshold in levels:
        centres, areas, brightness = _candidates(img, threshold, params)
        per_level.append((centres, areas, brightness, threshold))
        if len(centres) < 4:
            continue
        found = _best_four(centres, areas, brightness, params, prior)
        if found is not None:
            return _Blobs(centres[found], areas[found], (threshold,) * 4)
    if len(per_level) < 2:
        return None
    centres, areas, brightness, thresholds = _pool_levels(per_level)
    found = _best_four(centres, areas, brightness, params, prior) if len(centres) >= 4 else None
    if found is None:
        return None
    return _Blobs(centres[found], areas[found], tuple(int(t) for t in thresholds[found]))


# ----------------------------------------------------------------------------- measuring

# Levels tried below the finding level, and the margin kept above the window's border.
MEASURE_STEPS = 6
MEASURE_BORDER_MARGIN = 3
# A blob that stays one blob fills at least this share of its bounding box (see MIN_LONE_BLOB_FILL).
MEASURE_MIN_FILL = 0.5


def measure_blobs(img: np.ndarray, blobs: _Blobs) -> _Blobs:
    """Each found blob measured on its whole soft profile (`measure_blob`); the finding areas and
    thresholds are kept (tracking finds the blob as it was found, then measures it soft)."""
    points, areas, thresholds, levels = [], [], [], []
    for (x, y), area, level in zip(blobs.points.tolist(), blobs.areas.tolist(), blobs.thresholds):
        x, y, area, level = round_core(img, x, y, int(level), area)
        cx, cy, _, t = measure_blob(img, x, y, level, area)
        points.append((cx, cy))
        areas.append(area)
        thresholds.append(level)
        levels.append(int(t))
    return _Blobs(np.array(points, float), np.array(areas, float), tuple(thresholds), tuple(levels))


# An LED's core is round: principal axes within this ratio. A longer one shares its level with
# bright skin beside it.
ROUND_MAX = 1.3


def round_core(img: np.ndarray, x: float, y: float, level: int, area: float
               ) -> tuple[float, float, float, int]:
    """(x, y, area, level) of the LED found at (x, y) above `level`: itself when its blob is
    round, else the round core above a higher level (skin as bright as the LED's skirt merged
    with it at the finding level and would pull its centre: the LED's core is brighter)."""
    h, w = img.shape
    half = int(2.0 * math.sqrt(max(area, 1.0) / math.pi)) + 4
    cx, cy = int(round(x)), int(round(y))
    x0, y0, x1, y1 = max(cx - half, 0), max(cy - half, 0), min(cx + half + 1, w), min(cy + half + 1, h)
    patch = img[y0:y1, x0:x1]
    px, py = min(max(cx - x0, 0), x1 - x0 - 1), min(max(cy - y0, 0), y1 - y0 - 1)
    blob = _blob_at(patch, level, px, py, check=False)
    if blob is None or _axis_ratio(blob) <= ROUND_MAX:
        return x, y, area, level
    peak = int(patch[blob].max())
    for t in (int(round(v)) for v in np.linspace(level, peak, 7)[1:-1]):
        bright = np.where(blob, patch, 0)
        by, bx = np.unravel_index(int(np.argmax(bright)), bright.shape)  # the core's brightest pixel
        core = _blob_at(patch, t, int(bx), int(by), check=False)
        if core is not None and core.sum() >= 4 and _axis_ratio(core) <= ROUND_MAX:
            ys, xs = np.nonzero(core)
            return x0 + float(xs.mean()), y0 + float(ys.mean()), float(core.sum()), t
    return x, y, area, level


def _axis_ratio(mask: np.ndarray) -> float:
    m = cv2.moments(mask.view(np.uint8) if mask.dtype == bool else mask, binaryImage=True)
    if m["m00"] <= 0:
        return math.inf
    cxx, cyy, cxy = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = math.sqrt((cxx - cyy) ** 2 + 4 * cxy * cxy)
    major, minor = (cxx + cyy + spread) / 2, (cxx + cyy - spread) / 2
    return math.inf if minor <= 0 else math.sqrt(major / minor)


def measure_blob(img: np.ndarray, x: float, y: float, level: int, area: float
                 ) -> tuple[float, float, float, int]:
    """(x, y, area, level) of the blob found at (x, y) above `level`, measured at the lowest level
    where it is still one isolated blob: clear of the window border (so of the skin around it)
    and still filling its bounding box (not merged with a neighbour). The centre is the
    intensity-weighted centroid of (I - level)+ over the blob. Finding a blob at a high level
    sees only its saturated core, whose edge is noise; the soft skirt around it carries the
    position (measured on the photographed face, LEDs near the area floor: the centre jitters
    0.09 px measured on the core alone, 0.03 px on the soft blob, detected or tracked).
    """
    h, w = img.shape
    half = int(3.0 * math.sqrt(max(area, 1.0) / math.pi)) + 6
    cx, cy = int(round(x)), int(round(y))
    x0, y0, x1, y1 = max(cx - half, 0), max(cy - half, 0), min(cx + half + 1, w), min(cy + half + 1, h)
    patch = img[y0:y1, x0:x1]
    border = max(int(patch[0].max()), int(patch[-1].max()), int(patch[:, 0].max()), int(patch[:, -1].max()))
    floor = border + MEASURE_BORDER_MARGIN
    best = None
    if floor < level:
        steps = np.linspace(level, floor, MEASURE_STEPS + 1)[1:]
        px, py = min(max(cx - x0, 0), x1 - x0 - 1), min(max(cy - y0, 0), y1 - y0 - 1)
        limit = _soft_shift_max(area)
        isolated = []
        for t in (int(round(v)) for v in steps):
            blob = _blob_at(patch, t, px, py)
            if blob is None:
                break
            ys, xs = np.nonzero(blob)
            if math.hypot(x0 + xs.mean() - x, y0 + ys.mean() - y) > limit:
                break  # merged with a neighbour on one side
            isolated.append((t, blob))
        # One step above the lowest isolated level: the next frames' noise and motion must not
        # merge it (tracking measures at this level too).
        if isolated:
            best = isolated[-2] if len(isolated) >= 2 else isolated[-1]
    if best is None:
        blob = _blob_at(patch, level, min(max(cx - x0, 0), x1 - x0 - 1), min(max(cy - y0, 0), y1 - y0 - 1),
                        check=False)
        if blob is None:  # nothing above the level at the centre: keep what was found
            return x, y, area, level
        best = (level, blob)
    t, mask = best
    weights = np.where(mask, patch.astype(np.float32) - t, 0.0).astype(np.float32)
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return x, y, area, level
    return x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"], float(mask.sum()), t


def _blob_at(patch: np.ndarray, level: int, px: int, py: int, check: bool = True):
    """Mask of the component above `level` at (or brightest next to) (px, py); None when there is
    none or (with `check`) when it is not an isolated, box-filling blob."""
    binary = (patch > level).view(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=8, ltype=cv2.CV_16U)
    label = int(labels[py, px])
    if label == 0:
        y0, y1, x0, x1 = max(py - 2, 0), py + 3, max(px - 2, 0), px + 3
        near = labels[y0:y1, x0:x1]
        if not near.any():
            return None
        label = int(np.bincount(near[near > 0]).argmax())
    x, y, bw, bh, area = stats[label].tolist()
    if check:
        h, w = patch.shape
        if x == 0 or y == 0 or x + bw == w or y + bh == h or area < MEASURE_MIN_FILL * bw * bh:
            return None
    return labels == label


# ----------------------------------------------------------------------------- learned bounds

@dataclass(frozen=True)
class LedBounds:
    """What the session's reference LEDs look like: the level that cuts every core, and the
    range of core areas at that level (scale changes with the head's distance)."""

    level: int
    area_min: float
    area_max: float

    @classmethod
    def of(cls, params: LedParams) -> LedBounds | None:
        if params.reference_level is None or params.reference_area is None:
            return None
        # A fixed threshold is the technician's choice of level: it wins over the learned one.
        level = params.threshold if params.threshold is not None else params.reference_level
        return cls(int(level), params.reference_area / params.area_tolerance,
                   params.reference_area * params.area_tolerance)


def learn_bounds(img: np.ndarray, points: np.ndarray, params: LedParams = LedParams(),
                 visible=None) -> LedParams:
    """`params` with reference_level and reference_area learned from the reference LEDs at
    `points` of `img` (those flagged `visible`; all by default): the level a quarter of the
    way from the dimmest LED's peak down to its surroundings, and the median core area there.
    Unchanged when no LED is bright above its surroundings."""
    img = _as_grey(img)
    points = np.asarray(points, float)
    visible = np.ones(len(points), bool) if visible is None else np.asarray(visible, bool)
    h, w = img.shape
    peaks, grounds = [], []
    for (x, y) in points[visible].tolist():
        cx, cy = int(round(x)), int(round(y))
        if not (0 <= cx < w and 0 <= cy < h):
            continue
        core = img[max(cy - 2, 0):cy + 3, max(cx - 2, 0):cx + 3]
        ring = img[max(cy - 14, 0):cy + 15, max(cx - 14, 0):cx + 15]
        peaks.append(int(core.max()))
        grounds.append(float(np.median(ring)))
    if not peaks:
        return params
    peak, ground = min(peaks), max(grounds)
    if peak - ground < 16:
        return params
    level = int(round(peak - 0.25 * (peak - ground)))
    areas = []
    for (x, y) in points[visible].tolist():
        cx, cy = int(round(x)), int(round(y))
        x0, y0 = max(cx - 20, 0), max(cy - 20, 0)
        mask = _blob_at(img[y0:cy + 21, x0:cx + 21], level, cx - x0, cy - y0, check=False)
        if mask is not None:
            areas.append(float(mask.sum()))
    if not areas:
        return params
    return replace(params, reference_level=min(level, 254), reference_area=float(np.median(areas)))


def _acquire(img: np.ndarray, bounds: LedBounds, params: LedParams, prior: np.ndarray | None
             ) -> _Blobs | None:
    """Re-acquire the four LEDs with one threshold at the learned level (the cheap path after a
    lost frame: on a blackout the count of bright pixels ends it before any labelling)."""
    _, binary = cv2.threshold(img, bounds.level, 255, cv2.THRESH_BINARY)
    if cv2.countNonZero(binary) < 4 * bounds.area_min:
        return None
    n, _, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8,
                                                              ltype=_label_type(binary.shape))
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    bw, bh = stats[1:, cv2.CC_STAT_WIDTH], stats[1:, cv2.CC_STAT_HEIGHT]
    ok = ((areas >= bounds.area_min) & (areas <= bounds.area_max)
          & (areas >= MEASURE_MIN_FILL * bw * bh)
          & (np.maximum(bw, bh) <= params.max_elongation * np.minimum(bw, bh)))
    index = np.flatnonzero(ok)
    if len(index) < 4:
        return None
    centres, kept = centroids[1:][index], areas[index]
    # More candidates than the 4-subset search takes: those nearest the learned size first.
    likeness = -np.abs(np.log(kept / math.sqrt(bounds.area_min * bounds.area_max)))
    found = _best_four(centres, kept, likeness, params, prior)
    if found is None or not _led_like(img, centres[found]):
        return None  # with an LED hidden, a spot of skin may complete a quad: it is dimmer
    return measure_blobs(img, _Blobs(centres[found], kept[found], (bounds.level,) * 4))


def _pool_levels(per_level):
    """Candidates of every level, each blob once: at the highest level where it passed (a blob
    seen again at a lower level lies within its own radius of where it was seen first)."""
    centres, areas, brightness, thresholds = [], [], [], []
    for level_centres, level_areas, level_brightness, threshold in per_level:  # brightest first
        for c, a, b in zip(level_centres.tolist(), level_areas.tolist(), level_brightness.tolist()):
            if any(math.dist(c, seen) < math.sqrt(seen_area / math.pi)
                   for seen, seen_area in zip(centres, areas)):
                continue
            centres.append(c)
            areas.append(a)
            brightness.append(b)
            thresholds.append(threshold)
    return (np.array(centres, float).reshape(-1, 2), np.array(areas, float), np.array(brightness),
            np.array(thresholds, int))


def detect_leds(img: np.ndarray, params: LedParams = LedParams()) -> np.ndarray | None:
    """The four LED centres (4, 2) TL, TR, BL, BR in one frame, or None when not found."""
    found = _detect(img, params)
    return None if found is None else found.points


def _as_grey(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.ndim != 2 or img.dtype != np.uint8:
        raise LedError(f"LED detection needs a grayscale uint8 frame, got {img.dtype} {img.shape}")
    return img


# ----------------------------------------------------------------------------- seeding

def refine_seed(img: np.ndarray, clicks: np.ndarray, params: LedParams = LedParams()) -> _Blobs:
    """Snap each of four clicks to the nearest bright blob (centroid within `seed_radius`).

    Only blobs no larger than `area_max` count (not the lit face); the lower area bound,
    compactness and similarity are not applied, since the clicks say which blobs are the LEDs.
    Raises LedError naming the clicks when no threshold gives four distinct blobs near them.
    """
    img = _as_grey(img)
    clicks = np.asarray(clicks, float)
    if clicks.shape != (4, 2) or not np.all(np.isfinite(clicks)):
        raise LedError(f"a seed needs four (x, y) points, got {clicks.shape}")
    levels = [params.threshold] if params.threshold is not None else automatic_thresholds(img, params.auto_levels)
    for threshold in levels:
        snapped = _snap_clicks(img, clicks, threshold, params.seed_radius, params.area_max)
        if snapped is not None:
            order = order_quad(snapped[0])
            return measure_blobs(img, _Blobs(snapped[0][order], snapped[1][order], (threshold,) * 4))
    raise LedError(f"no bright blob within {params.seed_radius:g} px of the seed points "
                   f"{np.round(clicks, 1).tolist()}")


def reference_from_clicks(img: np.ndarray, clicks, params: LedParams = LedParams()
                          ) -> tuple[np.ndarray, np.ndarray]:
    """The reference LEDs from four clicks on the neutral frame, TL TR BL BR as clicked:
    (points (4, 2), found (4,) bool). Each click snaps to the measured centre of the bright blob
    nearest it (within `seed_radius`, no larger than `area_max`) if there is one; a click with no
    blob near it (an LED hidden on that frame) is kept as clicked."""
    img = _as_grey(img)
    clicks = np.asarray(clicks, float)
    if clicks.shape != (4, 2) or not np.all(np.isfinite(clicks)):
        raise LedError(f"a seed needs four (x, y) points, got {clicks.shape}")
    levels = [params.threshold] if params.threshold is not None else automatic_thresholds(img, params.auto_levels)
    points, found = clicks.copy(), np.zeros(4, bool)
    for threshold in levels:  # brightest first: each click keeps the first blob it snaps to
        _, binary = cv2.threshold(img, threshold, 255, cv2.THRESH_BINARY)
        _, labels, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
        small = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] <= params.area_max * img.size) + 1
        for k in np.flatnonzero(~found):
            if not len(small):
                break
            distance = np.hypot(*(centroids[small] - clicks[k]).T)
            label = small[int(distance.argmin())]
            if distance.min() <= params.seed_radius:
                x, y = centroids[label]
                cx, cy, _, _ = measure_blob(img, float(x), float(y), int(threshold),
                                            float(stats[label, cv2.CC_STAT_AREA]))
                points[k], found[k] = (cx, cy), True
    # A click on a hidden LED may have snapped to a spot of skin: the LEDs are the brightest.
    peaks = np.array([_peak(img, p) for p in points])
    if found.any():
        dim = found & (peaks < peaks[found].max() - 2 * PEAK_SPREAD)
        points[dim], found[dim] = clicks[dim], False
    return points, found


def _peak(img: np.ndarray, point) -> int:
    h, w = img.shape
    cx, cy = int(round(point[0])), int(round(point[1]))
    near = img[max(cy - 2, 0):min(cy + 3, h), max(cx - 2, 0):min(cx + 3, w)]
    return int(near.max()) if near.size else 0


def _snap_clicks(img: np.ndarray, clicks: np.ndarray, threshold: int, radius: float, area_max: float):
    _, binary = cv2.threshold(img, threshold, 255, cv2.THRESH_BINARY)
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(binary, connectivity=8)
    small = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] <= area_max * img.size) + 1
    if len(small) < 4:
        return None
    distance = np.linalg.norm(centroids[None, small] - clicks[:, None], axis=2)
    chosen = small[distance.argmin(axis=1)]
    if len(set(chosen)) < 4 or np.any(distance.min(axis=1) > radius):
        return None
    points, areas = [], []
    for label in chosen:
        x, y, w, h = stats[label, :4]
        mask = labels[y:y + h, x:x + w] == label
        points.append(_blob_centroid(img[y:y + h, x:x + w], mask, x, y, threshold))
        areas.append(stats[label, cv2.CC_STAT_AREA])
    return np.array(points, float), np.array(areas, float)


# ----------------------------------------------------------------------------- tracking

# While lost with learned bounds, every this many frames the full ladder runs too (in case the
# light changed what an LED looks like); the frames between cost one threshold each.
FULL_SEARCH_EVERY = 30
# A re-acquired quad is the glasses seen nearer or further (sides x/÷ this at most) and, side by
# side, scaled alike within this ratio (roll and a turn of the head foreshorten a little).
MAX_SCALE_CHANGE = 1.6
MAX_SIDE_DISTORTION = 1.35
MAX_ROLL_CHANGE_DEG = 30.0   # ... and rolled by at most this much


def _top_angle(points: np.ndarray) -> float:
    """Direction of the mean of the top and bottom edges of an ordered quad (the head's roll)."""
    tl, tr, bl, br = np.asarray(points, float).tolist()
    return math.atan2(tr[1] - tl[1] + br[1] - bl[1], tr[0] - tl[0] + br[0] - bl[0])


class LedTracker:
    """Frame-to-frame LED tracking with prediction, fallback to re-acquisition, and seeding.

    Re-acquisition uses the bounds learned from the session's reference LEDs (LedParams'
    reference_level/area, or else learned from the first detection): one threshold of the
    frame, so a lost stretch costs little and the LEDs are found again on the first frame where
    all four are visible.
    """

    def __init__(self, params: LedParams = LedParams(), seed: np.ndarray | None = None):
        self.params = params
        self._bounds = LedBounds.of(params)
        self._sides: list[float] | None = None   # of the first accepted quad: the glasses' shape
        self.reset(seed)

    def reset(self, seed: np.ndarray | None = None) -> None:
        """Forget the track; with `seed` (four clicks) the next frame snaps to those blobs.
        The learned bounds are kept (they describe the session, not the track)."""
        self._seed = None if seed is None else np.asarray(seed, float)
        self._last: _Blobs | None = None
        self._velocity = np.zeros((4, 2))
        self._lost_run = 0

    @property
    def bounds(self) -> LedBounds | None:
        return self._bounds

    @property
    def last_points(self) -> np.ndarray | None:
        """The most recent good LED positions (kept through lost frames)."""
        return None if self._last is None else self._last.points.copy()

    def update(self, img: np.ndarray) -> LedResult:
        img = _as_grey(img)
        if self._seed is not None:
            seed, self._seed = self._seed, None  # a seed that fails is not retried forever
            return self._accept(refine_seed(img, seed, self.params), "seeded", moved=False, img=img)
        if self._last is not None:
            prediction = self._last.points + self._velocity
            blobs = self._track(img, prediction)
            if blobs is not None:
                return self._accept(blobs, "tracked", moved=True, sides=self._tracked_sides)
        blobs = self.reacquire(img)
        if blobs is not None:
            return self._accept(blobs, "redetected", moved=self._last is not None and self._lost_run == 0,
                                img=img)
        self._velocity[:] = 0.0
        self._lost_run += 1
        return LedResult(None, "lost")

    def reacquire(self, img: np.ndarray) -> _Blobs | None:
        """The four LEDs found again (learned bounds, the full ladder now and then), or None."""
        prior = None if self._last is None else self._last.points + self._velocity
        if self._bounds is None:
            return self._plausible(_detect(img, self.params, prior))
        blobs = self._plausible(_acquire(img, self._bounds, self.params, prior))
        if blobs is not None or self._lost_run % FULL_SEARCH_EVERY != FULL_SEARCH_EVERY - 1:
            return blobs
        # Now and then the paper's ladder (the LEDs may have dimmed below the learned level);
        # its four must be equally bright, as LEDs are, not four spots of skin in a blackout.
        found = _find(img, self.params, prior)
        if found is None or not _led_like(img, found.points):
            return None
        return self._plausible(measure_blobs(img, found))

    def _plausible(self, blobs: _Blobs | None) -> _Blobs | None:
        """`blobs` unless their quad is not the glasses' shape (the first accepted quad's) up to a
        scale: with an LED hidden, a highlight elsewhere (the teeth) may complete some quad."""
        if blobs is None or self._sides is None:
            return blobs
        ratios = [now / max(before, 1e-6) for now, before in zip(_quad_sides(blobs.points), self._sides)]
        if min(ratios) < 1 / MAX_SCALE_CHANGE or max(ratios) > MAX_SCALE_CHANGE \
                or max(ratios) > MAX_SIDE_DISTORTION * min(ratios):
            return None
        turn = abs(_top_angle(blobs.points) - self._angle)
        if min(turn, 2 * math.pi - turn) > math.radians(MAX_ROLL_CHANGE_DEG):
            return None
        return blobs

    def _accept(self, blobs: _Blobs, status: str, moved: bool, img: np.ndarray | None = None,
                sides=None) -> LedResult:
        """Take `blobs` as the track's new position; `sides` are its `_quad_sides` when known."""
        if self._bounds is None and img is not None:
            self._bounds = LedBounds.of(learn_bounds(img, blobs.points, self.params))
        if self._sides is None:
            self._sides, self._angle = _quad_sides(blobs.points), _top_angle(blobs.points)
        self._lost_run = 0
        self._velocity = blobs.points - self._last.points if moved else np.zeros((4, 2))
        self._last = blobs
        self._last_sides = _quad_sides(blobs.points) if sides is None else sides
        return LedResult(blobs.points.copy(), status)

    def _track(self, img: np.ndarray, prediction: np.ndarray) -> _Blobs | None:
        """Examine only a window around each predicted centre (the hot path: plain floats and
        conditionals written out, and the moments of all the windows in one matrix product,
        `_window_moments`)."""
        last, p = self._last, self.params
        h, w = img.shape
        radius, most_change = p.search_radius, p.max_area_change
        least_change = 1 / most_change
        soft = last.soft or last.thresholds
        centres, last_areas, thresholds = prediction.tolist(), last.areas.tolist(), last.thresholds
        # While the track holds and the windows share t: (I - t)+ in one lookup over the box
        # holding them (a lost frame rather stops at the first window without its LED).
        frames = shared = None
        if self._lost_run == 0 and thresholds[0] == thresholds[1] == thresholds[2] == thresholds[3]:
            frames = [_window_about(px, py, last_area, radius, w, h)
                      for (px, py), last_area in zip(centres, last_areas)]
            if None in frames:
                return None
            x0s, y0s, x1s, y1s = zip(*frames)
            fx0, fy0, fx1, fy1 = min(x0s), min(y0s), max(x1s), max(y1s)
            covered = sum([(x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in frames])
            if (fx1 - fx0) * (fy1 - fy0) <= SHARED_LOOKUP_MAX * covered:
                shared = cv2.LUT(img[fy0:fy1, fx0:fx1], _excess_lut(thresholds[0]))
        areas = []
        blobs = []    # (weights, bounding box of their non-zero pixels): each core, each soft blob
        windows = []  # per LED: (x0, y0, last area, index of its core in blobs, of its soft blob or -1)
        ux0 = uy0 = 1 << 30  # the union of the boxes
        ux1 = uy1 = 0
        for k, ((px, py), last_area, threshold, soft_level) in enumerate(zip(centres, last_areas,
                                                                             thresholds, soft)):
            bounds = _window_about(px, py, last_area, radius, w, h) if frames is None else frames[k]
            if bounds is None:
                return None
            x0, y0, x1, y1 = bounds
            window = img[y0:y1, x0:x1]
            if shared is None:
                weights = cv2.LUT(window, _excess_lut(threshold))  # (I - t)+: area = pixels above t
            else:
                weights = shared[y0 - fy0:y1 - fy0, x0 - fx0:x1 - fx0]
            area = cv2.countNonZero(weights)
            if area == 0:
                return None
            box = bx, by, bw, bh = cv2.boundingRect(weights)
            lone = _lone_box(box, area, x1 - x0, y1 - y0)   # one blob clear of the window edge?
            if not lone:
                # Something else above the threshold is in the window (bright skin, a rim, a
                # highlight): keep only the blob nearest the prediction.
                weights, area, box = _nearest_blob(weights, px - x0, py - y0)
                bx, by, bw, bh = box
            # Consistency with the last frame, not the detection range: a seeded LED may lie outside it.
            if area == 0 or not least_change <= area / last_area <= most_change:
                return None
            soft_index = -1
            if lone and soft_level < threshold:
                # The soft blob counts only when, at its level, the window still holds it alone
                # clear of the edge (else the skin around it came up: keep the core's centre).
                soft_weights = cv2.LUT(window, _excess_lut(soft_level))
                soft_area = cv2.countNonZero(soft_weights)
                if soft_area:
                    soft_box = cv2.boundingRect(soft_weights)
                    if _lone_box(soft_box, soft_area, x1 - x0, y1 - y0):
                        soft_index = len(blobs)
                        blobs.append((soft_weights, soft_box))
                        # The soft box holds the core's, so it stands for both in the union.
                        bx, by, bw, bh = soft_box
            windows.append((x0, y0, last_area, len(blobs), soft_index))
            blobs.append((weights, box))
            areas.append(area)
            if bx < ux0:
                ux0 = bx
            if by < uy0:
                uy0 = by
            if bx + bw > ux1:
                ux1 = bx + bw
            if by + bh > uy1:
                uy1 = by + bh
        moments = _window_moments(blobs, (ux0, uy0, ux1, uy1))
        points = []
        for x0, y0, last_area, core, soft_index in windows:
            m00, m10, m01, m20, m11, m02 = moments[core]
            elongated = _too_elongated(m00, m10, m01, m20, m11, m02, p.max_elongation)
            if elongated is None:  # too close to call in these floats: as cv2.moments decides
                elongated = _window_centroid(blobs[core][0], p.max_elongation) is None
            if elongated:
                return None
            centre = (m10 / m00, m01 / m00)
            if soft_index >= 0:
                s00, s10, s01 = moments[soft_index][:3]
                soft_centre = (s10 / s00, s01 / s00)
                if math.dist(soft_centre, centre) <= _soft_shift_max(last_area):
                    centre = soft_centre
            points.append((x0 + centre[0], y0 + centre[1]))
        sides = self._consistent(points)
        if sides is None:
            return None
        self._tracked_sides = sides
        return _Blobs(np.array(points), np.array(areas, float), last.thresholds, last.soft)

    def _consistent(self, points: list[tuple[float, float]]) -> tuple[float, float, float, float] | None:
        """The quad's sides (as `_quad_sides`) if it has the same TL, TR, BL, BR order, is still a
        plausible quad and its sides changed only a little; else None.

        The order holds when TL→TR→BR→BL is still a clockwise convex ring whose top and bottom
        edges point within 45° of +x (what `order_quad` would choose); written out in floats
        because this runs on every tracked frame.
        """
        tl, tr, bl, br = points
        if quad_shape_deviation(points) > self.params.max_shape_deviation:
            return None  # also rejects a ring that is no longer convex and clockwise
        hx = tr[0] - tl[0] + br[0] - bl[0]
        hy = tr[1] - tl[1] + br[1] - bl[1]
        if abs(hy) >= hx:
            return None
        before = self._last_sides
        now = (math.dist(tl, tr), math.dist(bl, br), math.dist(tl, bl), math.dist(tr, br))
        most = self.params.max_shape_change
        if (abs(now[0] / before[0] - 1) > most or abs(now[1] / before[1] - 1) > most
                or abs(now[2] / before[2] - 1) > most or abs(now[3] / before[3] - 1) > most):
            return None
        return now


def _window_about(px: float, py: float, last_area: float, radius: float, w: int, h: int
                  ) -> tuple[int, int, int, int] | None:
    """The window (x0, y0, x1, y1) of a w x h frame examined for an LED predicted at (px, py)
    whose blob had `last_area` pixels, or None when the frame leaves less than 3 x 3 of it."""
    half = int(math.sqrt(last_area / math.pi) * 1.5 + radius) + 1
    cx, cy = round(px), round(py)
    x0 = cx - half if cx > half else 0
    y0 = cy - half if cy > half else 0
    x1 = cx + half + 1 if cx + half + 1 < w else w
    y1 = cy + half + 1 if cy + half + 1 < h else h
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    return x0, y0, x1, y1


def _soft_shift_max(core_area: float) -> float:
    """How far the soft centre may lie from the core's: an LED is round, so both agree; a blob
    that merged with a neighbour (a second light, a highlight) pulls the soft one away."""
    return max(1.0, 0.2 * math.sqrt(core_area / math.pi))


# A new frame is not in the cache yet: one lookup over the rows of the box holding the four
# windows costs less than four over the windows apart, up to about this ratio of their areas
# (demo, 320x240: 1.5, four windows 20.5 -> 14.1 us).
SHARED_LOOKUP_MAX = 2.0

# A single blob fills at least this share of its bounding box (a disc pi/4, an ellipse at the
# largest tracked elongation turned 45 degrees about 0.54); less means more than one blob.
MIN_LONE_BLOB_FILL = 0.5


def _lone_box(box: tuple[int, int, int, int], area: int, w: int, h: int) -> bool:
    """Whether the pixels above the threshold in a w x h window, `area` of them within bounding
    box `box`, can be one blob clear of the window edge (their box reaches the edge or is
    mostly empty otherwise)."""
    x, y, bw, bh = box
    return x > 0 and y > 0 and x + bw < w and y + bh < h and area >= MIN_LONE_BLOB_FILL * bw * bh


def _nearest_blob(weights: np.ndarray, px: float, py: float
                  ) -> tuple[np.ndarray, int, tuple[int, int, int, int]]:
    """(weights of only the 8-connected blob whose centroid is nearest (px, py), its area, its
    bounding box); area 0 when that blob touches the window edge (cut by it: a bar, the
    background, a missed jump)."""
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(
        (weights > 0).view(np.uint8), connectivity=8, ltype=cv2.CV_16U)
    label = 1 + int(np.argmin(np.hypot(centroids[1:, 0] - px, centroids[1:, 1] - py)))
    x, y, bw, bh, area = stats[label].tolist()
    h, w = weights.shape
    if x == 0 or y == 0 or x + bw == w or y + bh == h:
        return weights, 0, (x, y, bw, bh)
    return np.where(labels == label, weights, 0).astype(np.uint8), area, (x, y, bw, bh)


@functools.lru_cache(maxsize=64)
def _excess_lut(threshold: int) -> np.ndarray:
    """Lookup table i -> max(i - threshold, 0): one cv2.LUT call gives a window's blob weights.
    Cached, so read-only."""
    lut = np.clip(np.arange(256) - threshold, 0, 255).astype(np.uint8)
    lut.flags.writeable = False
    return lut


@functools.lru_cache(maxsize=256)
def _moment_weights(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """((y1 - y0) * (x1 - x0), 6) float64: for each pixel (x, y) of that box, row-major,
    1, x, y, x², x y, y² (a box's pixels times these are its raw moments m00, m10, m01, m20,
    m11, m02). Cached, so read-only."""
    y, x = np.mgrid[y0:y1, x0:x1].reshape(2, -1).astype(np.float64)
    weights = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)
    weights.flags.writeable = False
    return weights


def _window_moments(blobs: list[tuple[np.ndarray, tuple[int, int, int, int]]],
                    union: tuple[int, int, int, int]) -> list[list[float]]:
    """Raw moments [m00, m10, m01, m20, m11, m02] of each window's weights, given the bounding
    box of their non-zero pixels and the union (x0, y0, x1, y1) of those boxes: all windows in
    one matrix product over a crop holding that union (nothing outside its box counts). Every
    sum is of integers far below 2**53, so exact in float64 whatever the order of summation:
    bit for bit cv2.moments' (a call and a dict per window: four windows of the demo 19.6 ->
    8.7 us). Windows may differ in size (LEDs of different areas get windows a pixel or two
    apart: on a photographed face most frames): the crop then lies in the smallest of them."""
    h, w = blobs[0][0].shape
    for weights, _ in blobs:   # written out: two min() over generators cost 4 us a frame
        if weights.shape[0] < h:
            h = weights.shape[0]
        if weights.shape[1] < w:
            w = weights.shape[1]
    ux0, uy0, ux1, uy1 = union
    if ux1 > w or uy1 > h:   # a blob beyond the smallest window (one cut by the image edge)
        return [[m["m00"], m["m10"], m["m01"], m["m20"], m["m11"], m["m02"]]
                for m in (cv2.moments(weights) for weights, _ in blobs)]
    # The crop: a square about the windows' centre holding the union, its half side rounded up so
    # that few crops (and cached moment weights) serve every frame.
    cx, cy = w // 2, h // 2
    reach = -(-max(cx - ux0, ux1 - 1 - cx, cy - uy0, uy1 - 1 - cy) // CROP_STEP) * CROP_STEP
    x0, y0 = max(cx - reach, 0), max(cy - reach, 0)
    x1, y1 = min(cx + reach + 1, w), min(cy + reach + 1, h)
    crops = np.array([weights[y0:y1, x0:x1] for weights, _ in blobs], np.float64)
    return crops.reshape(len(blobs), -1).dot(_moment_weights(x0, y0, x1, y1)).tolist()


# Half sides of the moments' crop are multiples of this: a handful of crops on a whole video.
CROP_STEP = 4


# Relative margin around the elongation bound (and around minor = 0) within which the central
# moments' last bits, which cv2.moments (IPP) rounds its own way, could change the decision.
ELONGATION_GUARD = 1e-7


def _too_elongated(m00: float, m10: float, m01: float, m20: float, m11: float, m02: float,
                   max_elongation: float) -> bool | None:
    """Whether a blob with these raw moments is more elongated than allowed (`_window_centroid`'s
    test), or None when it lies within ELONGATION_GUARD of the bound (let cv2.moments decide)."""
    inv = 1.0 / m00
    cx, cy = m10 * inv, m01 * inv
    cxx, cyy, cxy = (m20 - m10 * cx) / m00, (m02 - m01 * cy) / m00, (m11 - m10 * cy) / m00
    spread = math.sqrt((cxx - cyy) ** 2 + 4 * cxy * cxy)
    major, minor = (cxx + cyy + spread) / 2, (cxx + cyy - spread) / 2
    if minor <= ELONGATION_GUARD * major:
        return None if minor >= -ELONGATION_GUARD * major else True
    limit = max_elongation ** 2
    ratio = major / minor
    if abs(ratio - limit) <= ELONGATION_GUARD * limit:
        return None
    return ratio > limit


def _window_centroid(weights: np.ndarray, max_elongation: float) -> tuple[float, float] | None:
    """Centre of a window's weights (I - t)+, or None if the blob is more elongated than allowed."""
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return None
    # Central second moments give the covariance of the blob; its eigenvalues the axis lengths².
    cxx, cyy, cxy = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = math.sqrt((cxx - cyy) ** 2 + 4 * cxy * cxy)
    major, minor = (cxx + cyy + spread) / 2, (cxx + cyy - spread) / 2
    if minor <= 0 or major / minor > max_elongation ** 2:
        return None
    return m["m10"] / m["m00"], m["m01"] / m["m00"]
