"""Pose and lighting normalisation (DESIGN §1, steps 1-2).

The bilinear model maps a point of the reference (neutral) frame to the current frame:

    x' = c1·x + c2·y + c3·x·y + c4,     y' = c5·x + c6·y + c7·x·y + c8

Its eight coefficients come from the four LED correspondences (eight equations, eight unknowns;
the system is block-diagonal, the same 4x4 matrix [x, y, xy, 1] for x' and for y').
`PoseNormaliser` maps the canonical pixel grid into the current frame with that model, samples
it with bilinear interpolation (cv2.remap, border replicate) and, in `normalise`, convolves the
result with a Laplacian. Because the reference LEDs are fixed, the inverse of their 4x4 matrix is
computed once; per frame only a 4x4 product, two rank-2 matrix products for the maps, and the
remap/Laplacian of the region of interest (+ the kernel's margin) remain.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from model.errors import CoartError, LedError, RegionError, SourceError

# Below this |det| of the normalised 4x4 system (16 for a square) the four points are degenerate.
MIN_NORMALISED_DET = 1e-3


def _as_points(points, what: str) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape != (4, 2) or not np.all(np.isfinite(pts)):
        raise LedError(f"{what} must be four finite (x, y) points, got shape {pts.shape}")
    return pts


def _system_matrix(src: np.ndarray) -> np.ndarray:
    x, y = src[:, 0], src[:, 1]
    return np.stack([x, y, x * y, np.ones(4)], axis=1)


def _inverse_system(src: np.ndarray, what: str) -> np.ndarray:
    """Inverse of [x, y, xy, 1] for four points; LedError if they are (nearly) degenerate.

    Degeneracy is judged on the points centred and scaled to unit RMS radius, so the test does
    not depend on where in the image or how large the quadrilateral is.
    """
    centred = src - src.mean(axis=0)
    rms = math.sqrt(float((centred ** 2).sum(axis=1).mean()))
    if rms == 0 or abs(np.linalg.det(_system_matrix(centred / rms))) < MIN_NORMALISED_DET:
        raise LedError(f"{what} are degenerate (coincident or collinear): {np.round(src, 2).tolist()}")
    return np.linalg.inv(_system_matrix(src))


def solve_bilinear(src, dst) -> np.ndarray:
    """Coefficients c1..c8 of the bilinear map with dst = f(src) for four correspondences."""
    src = _as_points(src, "bilinear source points")
    dst = _as_points(dst, "bilinear target points")
    coeffs = _inverse_system(src, "bilinear source points") @ dst  # columns: x' then y'
    return np.concatenate([coeffs[:, 0], coeffs[:, 1]])


def apply_bilinear(coeffs, x, y):
    """Evaluate the bilinear map at points (scalars or arrays); returns (x', y')."""
    c1, c2, c3, c4, c5, c6, c7, c8 = np.asarray(coeffs, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    xy = x * y
    return c1 * x + c2 * y + c3 * xy + c4, c5 * x + c6 * y + c7 * xy + c8


def _checked_roi(roi, frame_size: tuple[int, int]) -> tuple[int, int, int, int]:
    w, h = frame_size
    if roi is None:
        return 0, 0, w, h
    try:
        x0, y0, x1, y1 = (int(v) for v in roi)
    except (TypeError, ValueError):
        raise RegionError(f"normalisation roi must be four integers (x0, y0, x1, y1), got {roi!r}") from None
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x0 >= x1 or y0 >= y1:
        raise RegionError(f"normalisation roi {tuple(roi)} does not overlap the {w}x{h} frame")
    return x0, y0, x1, y1


class PoseNormaliser:
    """Warp frames onto the reference pose (bilinear LED model) and apply a Laplacian."""

    def __init__(self, reference_leds, frame_size: tuple[int, int] = (320, 240), laplacian_ksize: int = 3,
                 roi: tuple[int, int, int, int] | None = None):
        if not (isinstance(laplacian_ksize, (int, np.integer)) and laplacian_ksize % 2 == 1
                and 1 <= laplacian_ksize <= 31):
            raise CoartError(f"Laplacian kernel size must be odd and within 1..31, got {laplacian_ksize!r}")
        self.reference_leds = _as_points(reference_leds, "reference LED positions").copy()
        self.frame_size = (int(frame_size[0]), int(frame_size[1]))
        self.laplacian_ksize = int(laplacian_ksize)
        self.roi = _checked_roi(roi, self.frame_size)
        self._reference_inverse = _inverse_system(self.reference_leds, "reference LED positions")
        # The Laplacian of a pixel reads ksize//2 pixels around it (ksize 1 uses a 3x3 aperture).
        margin = max(1, self.laplacian_ksize // 2)
        w, h = self.frame_size
        x0, y0, x1, y1 = self.roi
        self.box = (max(x0 - margin, 0), max(y0 - margin, 0), min(x1 + margin, w), min(y1 + margin, h))
        bx0, by0, bx1, by1 = self.box
        self.roi_in_box = (slice(y0 - by0, y1 - by0), slice(x0 - bx0, x1 - bx0))
        # map = rows @ cols with rows = [1, y] @ K (K from the coefficients) and cols = [x; 1].
        ys = np.arange(by0, by1, dtype=np.float32)
        self._row_basis = np.stack([np.ones_like(ys), ys], axis=1)
        self._col_basis = np.stack([np.arange(bx0, bx1), np.ones(bx1 - bx0)]).astype(np.float32)
        self._box_corners = ((bx0, by0), (bx1 - 1, by0), (bx0, by1 - 1), (bx1 - 1, by1 - 1))

    def coefficients(self, leds) -> np.ndarray:
        """c1..c8 of the map reference -> current frame for this frame's LEDs."""
        if leds is None:
            raise LedError("cannot normalise a frame whose LEDs were not found")
        leds = np.asarray(leds, dtype=np.float64)
        if leds.shape != (4, 2):
            raise LedError(f"LED positions must be four (x, y) points, got shape {leds.shape}")
        coeffs = (self._reference_inverse @ leds).T.ravel()  # x' coefficients, then y'
        if not math.isfinite(coeffs.sum()):
            raise LedError(f"LED positions must be finite, got {leds.tolist()}")
        return coeffs

    def _check_frame(self, img: np.ndarray) -> np.ndarray:
        img = np.asarray(img)
        if img.ndim != 2 or (img.shape[1], img.shape[0]) != self.frame_size:
            raise SourceError(f"frame of shape {img.shape} does not match the normaliser's "
                              f"{self.frame_size[0]}x{self.frame_size[1]} grayscale frame size")
        return img

    def _source_box(self, c: list[float], w: int, h: int) -> tuple[int, int, int, int]:
        """The part of the frame the box maps into (+1 px for interpolation), clipped.

        The map is bilinear, so over the box its extremes are at the box's corners.
        """
        c1, c2, c3, c4, c5, c6, c7, c8 = c
        xs, ys = [], []
        for x, y in self._box_corners:
            xs.append(c1 * x + c2 * y + c3 * x * y + c4)
            ys.append(c5 * x + c6 * y + c7 * x * y + c8)
        sx0 = min(max(math.floor(min(xs)) - 1, 0), w - 1)
        sy0 = min(max(math.floor(min(ys)) - 1, 0), h - 1)
        sx1 = min(max(math.ceil(max(xs)) + 2, sx0 + 1), w)
        sy1 = min(max(math.ceil(max(ys)) + 2, sy0 + 1), h)
        return sx0, sy0, sx1, sy1

    def warp_box(self, img: np.ndarray, leds, out: np.ndarray | None = None) -> np.ndarray:
        """The warped pixels of the box (roi + kernel margin, `box`), float32, written into
        `out` (float32, the box's shape) when given; `roi_in_box` locates the roi in it."""
        img = self._check_frame(img)
        c = self.coefficients(leds).tolist()
        c1, c2, c3, c4, c5, c6, c7, c8 = c
        sx0, sy0, sx1, sy1 = self._source_box(c, img.shape[1], img.shape[0])
        # Only the part of the frame that is sampled is converted to float.
        source = img[sy0:sy1, sx0:sx1].astype(np.float32)
        # x' - sx0 = (c1 + c3·y)·x + (c2·y + c4 - sx0), likewise y'; offsets folded into c4, c8.
        k = np.array([[c1, c4 - sx0, c5, c8 - sy0],
                      [c3, c2, c7, c6]], dtype=np.float32)
        rows = self._row_basis @ k
        map_x = rows[:, 0:2] @ self._col_basis
        map_y = rows[:, 2:4] @ self._col_basis
        return cv2.remap(source, map_x, map_y, cv2.INTER_LINEAR, dst=out, borderMode=cv2.BORDER_REPLICATE)

    def full_frame(self, patch: np.ndarray) -> np.ndarray:
        """The (h, w) frame of a box-sized patch: the roi's part of it, 0 elsewhere."""
        out = np.zeros((self.frame_size[1], self.frame_size[0]), np.float32)
        x0, y0, x1, y1 = self.roi
        out[y0:y1, x0:x1] = patch[self.roi_in_box]
        return out

    def warp(self, img: np.ndarray, leds) -> np.ndarray:
        """Pose-normalised frame, float32 (h, w); outside the roi it is 0."""
        return self.full_frame(self.warp_box(img, leds))

    def normalise(self, img: np.ndarray, leds) -> np.ndarray:
        """Warp, then Laplacian (ksize `laplacian_ksize`); float32 (h, w), 0 outside the roi."""
        return self.full_frame(self.laplacian(self.warp_box(img, leds)))

    def laplacian(self, box: np.ndarray) -> np.ndarray:
        """The Laplacian of a warped box (OpenCV's default border: reflect 101)."""
        return cv2.Laplacian(box, cv2.CV_32F, ksize=self.laplacian_ksize)

    def laplacian_kernel(self) -> np.ndarray:
        """The Laplacian's correlation kernel, float64 (2r+1, 2r+1); ksize 1 is 3x3."""
        radius = max(1, self.laplacian_ksize // 2)
        delta = np.zeros((2 * radius + 1, 2 * radius + 1), np.float32)
        delta[radius, radius] = 1
        response = cv2.Laplacian(delta, cv2.CV_32F, ksize=self.laplacian_ksize,
                                 borderType=cv2.BORDER_CONSTANT)
        return response[::-1, ::-1].astype(np.float64)  # a delta's response is the kernel flipped
