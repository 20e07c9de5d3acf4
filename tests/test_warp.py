"""Bilinear model and PoseNormaliser (model/warp.py)."""
import cv2
import numpy as np
import pytest

from model.errors import CoartError, LedError, RegionError, SourceError
from model.warp import PoseNormaliser, apply_bilinear, solve_bilinear
from tests.led_scenes import NEUTRAL_LEDS, scene

W, H = 320, 240
# A known distortion reference -> frame: slight rotation and scale, a shift, and a real xy term.
TRUE_COEFFS = np.array([1.03, 0.06, 2.0e-4, -4.0, -0.05, 0.98, -1.5e-4, 6.0])


def texture(x, y):
    """Smooth analytic texture (wavelengths 14-40 px), so pixel values are exact anywhere."""
    return (120 + 40 * np.sin(x / 6.0 + 0.3 * y / 5.0) + 30 * np.cos(y / 4.5 - x / 11.0)
            + 20 * np.sin((x + y) / 3.0))


def inverse_bilinear(coeffs, xq, yq, iterations=8):
    """Solve f(p) = q for p by Newton's method (vectorised)."""
    c1, c2, c3, c4, c5, c6, c7, c8 = coeffs
    x, y = xq.copy(), yq.copy()
    for _ in range(iterations):
        fx, fy = apply_bilinear(coeffs, x, y)
        rx, ry = fx - xq, fy - yq
        a, b, c, d = c1 + c3 * y, c2 + c3 * x, c5 + c7 * y, c6 + c7 * x
        det = a * d - b * c
        x -= (d * rx - b * ry) / det
        y -= (a * ry - c * rx) / det
    return x, y


def distorted_frame(coeffs):
    """The frame whose pixel q shows texture(f⁻¹(q)): the canonical texture moved by f."""
    yq, xq = np.mgrid[0:H, 0:W].astype(np.float64)
    return texture(*inverse_bilinear(coeffs, xq, yq)).astype(np.float32)


def local_shifts(warped, reference, tile=40, margin=30):
    """Least-squares displacement (dx, dy) of `warped` against `reference` in each tile."""
    gy, gx = np.gradient(reference)
    shifts = []
    for y0 in range(margin, H - margin - tile + 1, tile):
        for x0 in range(margin, W - margin - tile + 1, tile):
            sl = np.s_[y0:y0 + tile, x0:x0 + tile]
            a = np.stack([gx[sl].ravel(), gy[sl].ravel()], axis=1)
            d, *_ = np.linalg.lstsq(a, (reference[sl] - warped[sl]).ravel(), rcond=None)
            shifts.append(d)
    return np.array(shifts)


def test_solve_and_apply_recover_known_coefficients():
    rng = np.random.default_rng(0)
    src = NEUTRAL_LEDS + rng.normal(0, 3, (4, 2))
    dst = np.stack(apply_bilinear(TRUE_COEFFS, src[:, 0], src[:, 1]), axis=1)
    coeffs = solve_bilinear(src, dst)
    np.testing.assert_allclose(coeffs, TRUE_COEFFS, rtol=1e-9, atol=1e-9)
    px, py = rng.uniform(0, W, 500), rng.uniform(0, H, 500)
    fx, fy = apply_bilinear(coeffs, px, py)
    tx, ty = apply_bilinear(TRUE_COEFFS, px, py)
    assert max(np.abs(fx - tx).max(), np.abs(fy - ty).max()) < 1e-6


def test_normaliser_map_matches_the_distortion_at_many_points():
    leds = np.stack(apply_bilinear(TRUE_COEFFS, NEUTRAL_LEDS[:, 0], NEUTRAL_LEDS[:, 1]), axis=1)
    coeffs = PoseNormaliser(NEUTRAL_LEDS).coefficients(leds)
    yy, xx = np.mgrid[0:H:7, 0:W:7].astype(np.float64)
    got = np.stack(apply_bilinear(coeffs, xx, yy))
    want = np.stack(apply_bilinear(TRUE_COEFFS, xx, yy))
    assert np.abs(got - want).max() < 1e-6


def test_warp_undoes_a_known_bilinear_distortion_within_0_05_px():
    frame = distorted_frame(TRUE_COEFFS)
    leds = np.stack(apply_bilinear(TRUE_COEFFS, NEUTRAL_LEDS[:, 0], NEUTRAL_LEDS[:, 1]), axis=1)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    reference = texture(xx, yy)
    normaliser = PoseNormaliser(NEUTRAL_LEDS)
    # The frame is float here so that 8-bit rounding does not blur the measurement.
    warped = normaliser.warp(frame, leds)
    shifts = local_shifts(warped, reference)
    assert len(shifts) >= 20
    assert np.abs(shifts).max() < 0.05, shifts
    # The measurement can see an error of this size: LEDs 0.2 px off give ~0.2 px shifts.
    off = normaliser.warp(frame, leds + [0.2, 0.0])
    assert np.abs(local_shifts(off, reference)[:, 0]).min() > 0.15


def test_uint8_frames_warp_within_0_05_px_too():
    frame = np.clip(distorted_frame(TRUE_COEFFS), 0, 255).round().astype(np.uint8)
    leds = np.stack(apply_bilinear(TRUE_COEFFS, NEUTRAL_LEDS[:, 0], NEUTRAL_LEDS[:, 1]), axis=1)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    warped = PoseNormaliser(NEUTRAL_LEDS).warp(frame, leds)
    assert warped.dtype == np.float32 and warped.shape == (H, W)
    assert np.abs(local_shifts(warped, texture(xx, yy))).max() < 0.05


def test_identity_pose_returns_the_frame():
    img = scene(NEUTRAL_LEDS)
    np.testing.assert_array_equal(PoseNormaliser(NEUTRAL_LEDS).warp(img, NEUTRAL_LEDS), img.astype(np.float32))


@pytest.mark.parametrize("ksize", [1, 3, 5])
def test_normalise_is_warp_then_laplacian(ksize):
    img = scene(NEUTRAL_LEDS + [4.0, -3.0])
    leds = NEUTRAL_LEDS + [[4.0, -3.0], [5.0, -2.0], [3.5, -3.0], [4.5, -2.5]]
    normaliser = PoseNormaliser(NEUTRAL_LEDS, laplacian_ksize=ksize)
    want = cv2.Laplacian(normaliser.warp(img, leds), cv2.CV_32F, ksize=ksize)
    np.testing.assert_allclose(normaliser.normalise(img, leds), want, atol=1e-3)


@pytest.mark.parametrize("roi", [(60, 20, 260, 220), (0, 0, 100, 50), (250, 200, 320, 240)])
def test_roi_equals_the_full_frame_inside_and_is_zero_outside(roi):
    img = scene(NEUTRAL_LEDS)
    leds = NEUTRAL_LEDS + [[6.0, 2.0], [7.0, 4.0], [5.0, 1.0], [6.5, 3.5]]
    full = PoseNormaliser(NEUTRAL_LEDS).normalise(img, leds)
    part = PoseNormaliser(NEUTRAL_LEDS, roi=roi).normalise(img, leds)
    x0, y0, x1, y1 = roi
    # Maps offset to a different sub-image round differently in float32: ~1e-5 px.
    np.testing.assert_allclose(part[y0:y1, x0:x1], full[y0:y1, x0:x1], atol=1e-2)
    outside = np.ones((H, W), bool)
    outside[y0:y1, x0:x1] = False
    assert not part[outside].any()
    assert part[y0:y1, x0:x1].any()


def test_pixels_mapped_outside_the_frame_replicate_the_border():
    img = scene(NEUTRAL_LEDS)
    shift = np.array([-60.0, 0.0])  # canonical x < 60 maps left of the frame
    warped = PoseNormaliser(NEUTRAL_LEDS).warp(img, NEUTRAL_LEDS + shift)
    np.testing.assert_array_equal(warped[:, :50], np.repeat(img[:, :1], 50, axis=1).astype(np.float32))


@pytest.mark.parametrize("src", [
    np.array([[0.0, 0], [10, 10], [20, 20], [30, 30]]),      # collinear
    np.array([[5.0, 5], [5, 5], [20, 0], [0, 20]]),          # two coincide
    np.array([[0.0, 0], [10, 0], [20, 0], [0, 10]]),         # three collinear on an axis
    np.array([[0.0, np.nan], [1, 0], [0, 1], [1, 1]]),
    np.zeros((3, 2)),
])
def test_degenerate_correspondences_raise_led_error(src):
    dst = NEUTRAL_LEDS[: len(src)]
    with pytest.raises(LedError):
        solve_bilinear(src, dst)


def test_bad_normaliser_input():
    with pytest.raises(LedError):
        PoseNormaliser(np.zeros((4, 2)))
    with pytest.raises(CoartError, match="Laplacian"):
        PoseNormaliser(NEUTRAL_LEDS, laplacian_ksize=4)
    with pytest.raises(RegionError):
        PoseNormaliser(NEUTRAL_LEDS, roi=(400, 10, 500, 50))
    normaliser = PoseNormaliser(NEUTRAL_LEDS)
    with pytest.raises(LedError):
        normaliser.normalise(scene(NEUTRAL_LEDS), None)
    with pytest.raises(SourceError):
        normaliser.normalise(np.zeros((120, 160), np.uint8), NEUTRAL_LEDS)
