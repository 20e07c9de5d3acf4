"""Synthetic test scenes for the LED tracker and the normaliser: a soft face-like background with
fine texture and saturated gaussian LED blobs. Independent of model/synth.py on purpose."""
from __future__ import annotations

import functools

import cv2
import numpy as np

SIZE = (320, 240)
# Glasses corners in a neutral pose: TL, TR, BL, BR.
NEUTRAL_LEDS = np.array([[110.0, 80.0], [210.0, 80.0], [110.0, 125.0], [210.0, 125.0]])


@functools.lru_cache(maxsize=16)
def _face_background(seed: int, size: tuple[int, int], gain: float, gradient: float) -> np.ndarray:
    w, h = size
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.full((h, w), 50.0, np.float32)
    face = ((xx - w / 2) / (w * 0.3)) ** 2 + ((yy - h / 2) / (h * 0.45)) ** 2
    img += 90.0 * np.clip(1.2 - face, 0, 1)
    for cx, cy, rx, ry, depth in ((w * 0.4, h * 0.42, 18, 8, 50), (w * 0.6, h * 0.42, 18, 8, 50),
                                  (w * 0.5, h * 0.75, 30, 9, 40)):
        img -= depth * np.exp(-(((xx - cx) / rx) ** 2 + ((yy - cy) / ry) ** 2))
    texture = cv2.GaussianBlur(rng.normal(0, 12, (h, w)).astype(np.float32), (0, 0), 1.2)
    img += texture
    img = img * gain + gradient * (xx - w / 2)
    img.flags.writeable = False
    return img


def face_background(seed: int = 0, size=SIZE, gain: float = 1.0, gradient: float = 0.0) -> np.ndarray:
    """float32 face-ish image: bright ellipse, darker eyes and mouth, fine texture, lighting."""
    return _face_background(seed, tuple(size), float(gain), float(gradient)).copy()


def draw_leds(img: np.ndarray, points: np.ndarray, sigma: float = 6.0) -> np.ndarray:
    """Saturated-core gaussian blobs at sub-pixel `points` over a float image; returns uint8."""
    h, w = img.shape
    out = img.astype(np.float32).copy()
    sigmas = np.broadcast_to(np.asarray(sigma, np.float32), (len(points),))
    for (x, y), s in zip(points, sigmas):
        r = int(5 * s)  # beyond 5 sigma the blob is far below any background
        x0, x1 = max(int(x) - r, 0), min(int(x) + r + 1, w)
        y0, y1 = max(int(y) - r, 0), min(int(y) + r + 1, h)
        yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32)
        led = 255.0 * np.minimum(1.0, 1.6 * np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / (2 * s * s)))
        out[y0:y1, x0:x1] = np.maximum(out[y0:y1, x0:x1], led)
    return np.clip(out, 0, 255).astype(np.uint8)


def rolled(points: np.ndarray, degrees: float, shift=(0.0, 0.0), centre=None) -> np.ndarray:
    """Rotate points (image coordinates, positive = clockwise on screen) and shift them."""
    centre = points.mean(axis=0) if centre is None else np.asarray(centre, float)
    a = np.deg2rad(degrees)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return (points - centre) @ rot.T + centre + np.asarray(shift, float)


def scene(points=NEUTRAL_LEDS, seed: int = 0, sigma: float = 6.0, noise: float = 2.0, **lighting) -> np.ndarray:
    img = face_background(seed, **lighting)
    img += np.random.default_rng(seed + 1000).normal(0, noise, img.shape).astype(np.float32)
    return draw_leds(img, np.asarray(points, float), sigma)
