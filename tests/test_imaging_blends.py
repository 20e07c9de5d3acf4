"""model.imaging's flat-colour 'over' and premultiplied resampling (used by render, background,
the PyAV writer and the Character page's image placement)."""
import cv2
import numpy as np

from model.imaging import over_colour, premultiply, unpremultiply


def _random_rgba(seed=0, shape=(30, 40)):
    return np.random.default_rng(seed).integers(0, 256, shape + (4,), dtype=np.uint8)


def test_over_colour_is_the_straight_alpha_formula():
    rgba = _random_rgba()
    out = over_colour(rgba, (10, 200, 90))
    a = rgba[:, :, 3:4] / 255.0
    expected = rgba[:, :, :3] * a + np.array([10, 200, 90]) * (1 - a)
    assert out.shape == (30, 40, 3) and out.dtype == np.uint8
    assert np.abs(out - expected).max() <= 0.51   # rounded to nearest (float32 weights)


def test_over_colour_keeps_opaque_and_rgb_images_and_fills_transparent_pixels():
    rgba = _random_rgba(1)
    rgba[:, :, 3] = 255
    np.testing.assert_array_equal(over_colour(rgba, (0, 0, 0)), rgba[:, :, :3])
    rgb = rgba[:, :, :3].copy()
    np.testing.assert_array_equal(over_colour(rgb, (0, 0, 0)), rgb)
    rgba[:, :, 3] = 0
    assert (over_colour(rgba, (1, 2, 3)) == np.array([1, 2, 3], np.uint8)).all()


def test_premultiply_round_trip_is_exact_where_visible():
    rgba = _random_rgba(2)
    back = unpremultiply(premultiply(rgba))
    visible = rgba[:, :, 3] > 0
    np.testing.assert_array_equal(back[visible], rgba[visible])
    assert (back[~visible] == 0).all()


def test_premultiplied_resize_does_not_darken_edges():
    rgba = np.zeros((20, 20, 4), np.uint8)
    rgba[:, 10:] = (250, 40, 40, 255)          # a red half next to transparent black
    small = unpremultiply(cv2.resize(premultiply(rgba), (7, 7), interpolation=cv2.INTER_AREA))
    edge = (small[:, :, 3] > 0) & (small[:, :, 3] < 255)
    assert edge.any() and (small[edge, 0] >= 245).all()
    naive = cv2.resize(rgba, (7, 7), interpolation=cv2.INTER_AREA)   # the fringe it avoids
    assert (naive[edge, 0] < 200).any()
