"""The leaner tracking step (issue 12) gives what the step before it gave, bit for bit: the same
LED positions, the same tracked / lost / redetected decisions. `FrozenTracker` keeps the old
step (one cv2.moments per window and per soft blob) as it was; both trackers run on the same
frames: the demo's kind of performance, and synthetic sequences with fast motion, noise, LEDs
going off and on, soft LEDs (measured at a lower level), bright skin in a window and LEDs at
the image edge."""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from model import leds
from model.leds import LedParams, LedTracker, _Blobs, _excess_lut, _quad_sides, _soft_shift_max
from tests.led_scenes import NEUTRAL_LEDS, draw_leds, face_background, rolled


# ----------------------------------------------------------------------------- the old step, frozen

def _old_lone_blob(weights, area):
    x, y, bw, bh = cv2.boundingRect(weights)
    h, w = weights.shape
    inside = x > 0 and y > 0 and x + bw < w and y + bh < h
    return inside and area >= 0.5 * bw * bh


def _old_nearest_blob(weights, px, py):
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(
        (weights > 0).view(np.uint8), connectivity=8, ltype=cv2.CV_16U)
    label = 1 + int(np.argmin(np.hypot(centroids[1:, 0] - px, centroids[1:, 1] - py)))
    x, y, bw, bh, area = stats[label].tolist()
    h, w = weights.shape
    if x == 0 or y == 0 or x + bw == w or y + bh == h:
        return weights, 0
    return np.where(labels == label, weights, 0).astype(np.uint8), area


def _old_window_centroid(weights, max_elongation):
    m = cv2.moments(weights)
    if m["m00"] <= 0:
        return None
    cxx, cyy, cxy = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    spread = math.sqrt((cxx - cyy) ** 2 + 4 * cxy * cxy)
    major, minor = (cxx + cyy + spread) / 2, (cxx + cyy - spread) / 2
    if minor <= 0 or major / minor > max_elongation ** 2:
        return None
    return m["m10"] / m["m00"], m["m01"] / m["m00"]


def _old_soft_centre(window, level):
    weights = cv2.LUT(window, _excess_lut(level))
    area = cv2.countNonZero(weights)
    if not area or not _old_lone_blob(weights, area):
        return None
    m = cv2.moments(weights)
    return m["m10"] / m["m00"], m["m01"] / m["m00"]


class FrozenTracker(LedTracker):
    """LedTracker with the tracking step as it was before issue 12."""

    def __init__(self, *args, **kwargs):
        self.windows_seen = {"soft": 0, "nearest": 0, "edge": 0}
        super().__init__(*args, **kwargs)

    def _track(self, img, prediction):
        last, p = self._last, self.params
        h, w = img.shape
        points, areas = [], []
        soft = last.soft or last.thresholds
        for (px, py), last_area, threshold, soft_level in zip(prediction.tolist(), last.areas.tolist(),
                                                               last.thresholds, soft):
            half = int(math.sqrt(last_area / math.pi) * 1.5 + p.search_radius) + 1
            cx, cy = int(round(px)), int(round(py))
            x0, y0 = max(cx - half, 0), max(cy - half, 0)
            x1, y1 = min(cx + half + 1, w), min(cy + half + 1, h)
            if x1 - x0 < 3 or y1 - y0 < 3:
                return None
            if x1 - x0 != 2 * half + 1 or y1 - y0 != 2 * half + 1:
                self.windows_seen["edge"] += 1
            window = img[y0:y1, x0:x1]
            weights = cv2.LUT(window, _excess_lut(threshold))
            area = cv2.countNonZero(weights)
            lone = bool(area) and _old_lone_blob(weights, area)
            if area and not lone:
                self.windows_seen["nearest"] += 1
                weights, area = _old_nearest_blob(weights, px - x0, py - y0)
            if area == 0 or not 1 / p.max_area_change <= area / last_area <= p.max_area_change:
                return None
            centre = _old_window_centroid(weights, p.max_elongation)
            if centre is None:
                return None
            if lone and soft_level < threshold:
                soft_centre = _old_soft_centre(window, soft_level)
                if soft_centre is not None and math.dist(soft_centre, centre) <= _soft_shift_max(last_area):
                    self.windows_seen["soft"] += 1
                    centre = soft_centre
            points.append((x0 + centre[0], y0 + centre[1]))
            areas.append(area)
        if not self._old_consistent(points):
            return None
        blobs = _Blobs(np.array(points), np.array(areas, float), last.thresholds, last.soft)
        self._tracked_sides = _quad_sides(blobs.points)
        return blobs

    def _old_consistent(self, points):
        tl, tr, bl, br = points
        if leds.quad_shape_deviation(points) > self.params.max_shape_deviation:
            return False
        hx = tr[0] - tl[0] + br[0] - bl[0]
        hy = tr[1] - tl[1] + br[1] - bl[1]
        if abs(hy) >= hx:
            return False
        before = self._last_sides
        now = (math.dist(tl, tr), math.dist(bl, br), math.dist(tl, bl), math.dist(tr, br))
        return max(abs(a / b - 1) for a, b in zip(now, before)) <= self.params.max_shape_change


def _assert_same_tracks(frames, params=LedParams()) -> FrozenTracker:
    frozen, lean = FrozenTracker(params), LedTracker(params)
    for i, img in enumerate(frames):
        before, now = frozen.update(img), lean.update(img)
        assert now.status == before.status, f"frame {i}"
        if before.points is None:
            assert now.points is None, f"frame {i}"
        else:
            assert now.points.tobytes() == before.points.tobytes(), f"frame {i}"
    return frozen


# ----------------------------------------------------------------------------- sequences

def _synthetic_sequence(seed: int, n: int = 240, sigma=6.0, noise=3.0, edge: bool = False,
                        skin: bool = False):
    """A head swaying and jumping, rolling, coming nearer, with LEDs switched off now and then."""
    rng = np.random.default_rng(seed)
    background = face_background(seed % 4)
    base = NEUTRAL_LEDS - NEUTRAL_LEDS.mean(axis=0)
    centre = np.array([160.0, 110.0])
    frames = []
    for i in range(n):
        drift = np.array([40 * math.sin(i / 17), 25 * math.sin(i / 11)])
        if rng.random() < 0.08:
            drift += rng.normal(0, 9, 2)  # a jump the prediction does not expect
        if edge:
            drift[0] += 95 * math.sin(i / 30) ** 2  # the right LEDs' windows reach the image edge
        scale = 1 + 0.15 * math.sin(i / 23)
        points = rolled(base * scale + centre + drift, 12 * math.sin(i / 19))
        img = background + rng.normal(0, noise, background.shape).astype(np.float32)
        if skin and i % 5 == 0:  # bright skin reaching into one LED's window
            x, y = points[i % 4] + rng.normal(0, 1, 2) + (12, 6)
            cv2.circle(img, (int(x), int(y)), 4, 238.0, -1)
        off = rng.random(4) < (0.3 if 40 <= i % 97 < 50 else 0.01)
        off |= (points < 0).any(axis=1) | (points >= (320, 240)).any(axis=1)  # out of the picture
        frame = draw_leds(img, points[~off], np.broadcast_to(sigma, (4,))[~off])
        frames.append(frame)
    return frames


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("shared_lookup_max", [0.0, leds.SHARED_LOOKUP_MAX, math.inf])
def test_tracks_of_moving_flickering_leds_are_unchanged(seed, shared_lookup_max, monkeypatch):
    # One lookup per window, over the box holding them all when it is not too large, or always.
    monkeypatch.setattr(leds, "SHARED_LOOKUP_MAX", shared_lookup_max)
    frozen = _assert_same_tracks(_synthetic_sequence(seed))
    assert frozen.windows_seen["soft"] > 0  # the soft LEDs are measured at their soft level


def test_tracks_of_sharp_noisy_leds_with_skin_beside_them_are_unchanged():
    frozen = _assert_same_tracks(_synthetic_sequence(7, sigma=3.5, noise=6.0, skin=True))
    assert frozen.windows_seen["nearest"] > 0  # windows holding more than their LED


def test_tracks_reaching_the_image_edge_are_unchanged():
    frozen = _assert_same_tracks(_synthetic_sequence(11, edge=True))
    assert frozen.windows_seen["edge"] > 0  # windows cut by the image edge (no batched moments)


def test_tracks_with_learned_bounds_and_a_fixed_threshold_are_unchanged():
    frames = _synthetic_sequence(5, n=160)
    learned = leds.learn_bounds(frames[0], NEUTRAL_LEDS, LedParams())
    _assert_same_tracks(frames, learned)
    _assert_same_tracks(frames, LedParams(threshold=200))


def test_tracks_of_a_demo_like_performance_are_unchanged():
    from model.demo import CALIBRATION_SEED, PERFORMANCE_SEED
    from model.synth import SyntheticActor, make_performance
    frames = make_performance(PERFORMANCE_SEED, n_frames=120, actor=SyntheticActor(CALIBRATION_SEED)).frames
    _assert_same_tracks(frames)


def test_tracks_of_a_photographed_face_are_unchanged(monkeypatch):
    """LEDs of different areas get windows a pixel or two apart in size: their moments are
    still one matrix product (over a crop within the smallest window), the same bits."""
    from tests.realface import FaceRig, performance
    sizes = []
    moments = leds._window_moments

    def recording(blobs, union):
        sizes.append(len({weights.shape for weights, _ in blobs}))
        return moments(blobs, union)
    monkeypatch.setattr(leds, "_window_moments", recording)
    frozen = _assert_same_tracks(performance(FaceRig(), seed=1, n_frames=120).frames)
    assert max(sizes) > 1 and frozen.windows_seen["soft"] > 0


# ----------------------------------------------------------------------------- the pieces

def _random_blob_window(rng, size: int):
    h, w = size, size
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.zeros((h, w), np.float64)
    for _ in range(rng.integers(1, 4)):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        sx, sy = rng.uniform(0.5, 9, 2)
        a = rng.uniform(0, math.pi)
        u, v = (xx - cx) * math.cos(a) + (yy - cy) * math.sin(a), -(xx - cx) * math.sin(a) + (yy - cy) * math.cos(a)
        img = np.maximum(img, rng.uniform(20, 400) * np.exp(-(u / sx) ** 2 / 2 - (v / sy) ** 2 / 2))
    return np.clip(img - rng.uniform(0, 40), 0, 255).astype(np.uint8)


def test_batched_window_moments_are_cv2_moments_bit_for_bit():
    rng = np.random.default_rng(0)
    for size in (3, 9, 31, 47, 69, 120):
        windows = [w for w in (_random_blob_window(rng, size) for _ in range(8)) if w.any()]
        boxes = [cv2.boundingRect(w) for w in windows]
        union = (min(b[0] for b in boxes), min(b[1] for b in boxes),
                 max(b[0] + b[2] for b in boxes), max(b[1] + b[3] for b in boxes))
        got = leds._window_moments(list(zip(windows, boxes)), union)
        for weights, moments in zip(windows, got):
            m = cv2.moments(weights)
            assert moments == [m["m00"], m["m10"], m["m01"], m["m20"], m["m11"], m["m02"]]


def test_window_moments_of_windows_of_different_sizes_are_cv2_moments_bit_for_bit(monkeypatch):
    """A crop within the smallest window when the blobs' union fits there; else each window
    alone (cv2.moments): bit for bit either way."""
    rng = np.random.default_rng(2)
    alone, moments_of = [], cv2.moments
    monkeypatch.setattr(leds.cv2, "moments", lambda weights: alone.append(1) or moments_of(weights))
    cases = [[np.pad(_random_blob_window(rng, 9), (size - 9) // 2) for size in sizes]
             for sizes in ((41, 43, 41, 45), (15, 17, 19, 15), (47, 47, 49, 47))]   # LEDs centred
    cases.append([_random_blob_window(rng, size) for size in (41, 43, 41, 45)])   # filling them
    for case, windows in enumerate(cases):
        windows = [w for w in windows if w.any()]
        boxes = [cv2.boundingRect(w) for w in windows]
        union = (min(b[0] for b in boxes), min(b[1] for b in boxes),
                 max(b[0] + b[2] for b in boxes), max(b[1] + b[3] for b in boxes))
        alone.clear()
        got = leds._window_moments(list(zip(windows, boxes)), union)
        assert bool(alone) == (case == 3)
        for weights, moments in zip(windows, got):
            m = moments_of(weights)
            assert moments == [m["m00"], m["m10"], m["m01"], m["m20"], m["m11"], m["m02"]]


def test_elongation_decision_is_cv2_moments_or_left_to_it():
    rng = np.random.default_rng(1)
    undecided = 0
    for _ in range(3000):
        weights = _random_blob_window(rng, int(rng.integers(5, 60)))
        if not weights.any():
            continue
        m = cv2.moments(weights)
        for max_elongation in (1.2, 2.5, 4.0):
            mine = leds._too_elongated(m["m00"], m["m10"], m["m01"], m["m20"], m["m11"], m["m02"],
                                       max_elongation)
            if mine is None:
                undecided += 1
            else:
                assert mine == (_old_window_centroid(weights, max_elongation) is None)
    assert undecided < 30  # single pixels and lines only


def test_detection_with_16_bit_labels_is_unchanged(monkeypatch):
    frames = _synthetic_sequence(3, n=40) + [np.zeros((240, 320), np.uint8)]
    frames += [draw_leds(face_background(1), rolled(NEUTRAL_LEDS, 8)[:3])]  # one LED off: fails
    lean = [leds._detect(img, LedParams()) for img in frames]
    monkeypatch.setattr(leds, "_label_type", lambda shape: cv2.CV_32S)
    before = [leds._detect(img, LedParams()) for img in frames]
    assert any(b is None for b in before) and any(b is not None for b in before)
    for a, b in zip(lean, before):
        assert (a is None) == (b is None)
        if a is not None:
            assert a.points.tobytes() == b.points.tobytes() and a.thresholds == b.thresholds


def test_labels_are_16_bit_only_where_they_cannot_overflow():
    assert leds._label_type((240, 320)) == cv2.CV_16U
    assert leds._label_type((480, 640)) == cv2.CV_32S  # 76,800 isolated pixels fit in 16 bits no more
    worst = np.zeros((480, 640), np.uint8)
    worst[::2, ::2] = 255
    n, labels, _, _ = cv2.connectedComponentsWithStats(worst, connectivity=8, ltype=leds._label_type(worst.shape))
    assert n == 240 * 320 + 1 and labels.max() == 240 * 320
