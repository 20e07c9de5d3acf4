"""Synthetic sample data shared by the widget examples (no project or video needed)."""
from __future__ import annotations

import cv2
import numpy as np

# Four LED centres on the glasses, TL, TR, BL, BR (x, y), in the 320x240 sample face.
SAMPLE_LEDS = np.array([[112.0, 78.0], [208.0, 78.0], [118.0, 104.0], [202.0, 104.0]])


def face(smile: float = 0.0, size=(320, 240)) -> np.ndarray:
    """A grayscale uint8 cartoon face with the four bright LEDs; ``smile`` in [0, 1] lifts the
    mouth corners, so ``face(1) - face(0)`` is a plausible difference image."""
    w, h = size
    img = np.full((h, w), 40, np.uint8)
    cv2.ellipse(img, (w // 2, h // 2 + 10), (90, 110), 0, 0, 360, 150, -1)
    for x in (125, 195):
        cv2.ellipse(img, (x, 95), (18, 9), 0, 0, 360, 230, -1)
        cv2.circle(img, (x, 95), 5, 30, -1)
    cv2.line(img, (160, 110), (152, 150), 110, 3)
    corner_lift = int(12 * smile)
    mouth = np.array([[125, 180 - corner_lift], [160, 190], [195, 180 - corner_lift]], np.int32)
    cv2.polylines(img, [mouth], False, 60, 4)
    cv2.line(img, (100, 91), (220, 91), 70, 3)  # glasses bar
    for x, y in SAMPLE_LEDS.astype(int):
        cv2.circle(img, (x, y), 4, 255, -1)
    noise = np.random.default_rng(0).normal(0, 4, img.shape)
    return np.clip(img + noise, 0, 255).astype(np.uint8)


def difference(smile: float = 1.0) -> np.ndarray:
    """Signed float32 difference image, apex - neutral, lightly blurred."""
    diff = face(smile).astype(np.float32) - face(0.0).astype(np.float32)
    return cv2.GaussianBlur(diff, (0, 0), 2.0)
