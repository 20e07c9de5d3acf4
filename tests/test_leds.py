"""LED detection, ordering, tracking, seeding and parameters (model/leds.py)."""
import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.led_scenes import NEUTRAL_LEDS, face_background, draw_leds, rolled, scene
from model.errors import LedError
from model.leds import LedParams, LedTracker, detect_leds, order_quad

TOL = 0.1  # px; the blobs are drawn at sub-pixel positions


def assert_leds(found, truth, tol=TOL):
    assert found is not None, "LEDs not found"
    np.testing.assert_allclose(found, truth, atol=tol)


def test_detects_four_leds_with_subpixel_centres():
    truth = NEUTRAL_LEDS + [[0.3, 0.7], [-0.45, 0.2], [0.1, -0.35], [0.8, 0.5]]
    assert_leds(detect_leds(scene(truth)), truth, tol=0.05)


@pytest.mark.parametrize("degrees", range(-30, 31, 5))
def test_order_is_tl_tr_bl_br_under_roll(degrees):
    truth = rolled(NEUTRAL_LEDS, degrees, shift=(5, -8))
    assert_leds(detect_leds(scene(truth)), truth)


def test_order_quad_on_a_square_rolled_40_degrees():
    square = rolled(np.array([[0.0, 0], [10, 0], [0, 10], [10, 10]]), 40)
    assert order_quad(square[[3, 1, 0, 2]]).tolist() == [2, 1, 3, 0]


def test_ignores_a_bright_elongated_bar():
    img = face_background(0)
    # 60 x 4 px = 240 px, inside the LED area range, but p²/a is about 35.
    cv2.rectangle(img, (130, 160), (190, 163), 255.0, -1)
    cv2.line(img, (40, 60), (80, 110), 255.0, 5)
    assert_leds(detect_leds(draw_leds(img, NEUTRAL_LEDS)), NEUTRAL_LEDS)


def test_ignores_a_white_spotted_shirt():
    img = face_background(0)
    rng = np.random.default_rng(5)
    for x, y in zip(rng.uniform(10, 310, 80), rng.uniform(175, 235, 80)):
        cv2.circle(img, (int(x), int(y)), int(rng.integers(1, 4)), 255.0, -1)
    assert_leds(detect_leds(draw_leds(img, NEUTRAL_LEDS)), NEUTRAL_LEDS)


@pytest.mark.parametrize("fifth, sigma", [((290.0, 215.0), 6.0),   # LED-like, far away
                                          ((160.0, 190.0), 10.0),  # of a different size
                                          ((30.0, 30.0), 6.0)])
def test_ignores_a_fifth_led_like_spot(fifth, sigma):
    points = np.vstack([NEUTRAL_LEDS, fifth])
    img = draw_leds(face_background(1), points, sigma=[6.0, 6.0, 6.0, 6.0, sigma])
    assert_leds(detect_leds(img), NEUTRAL_LEDS)


def test_survives_a_lighting_change():
    truth = rolled(NEUTRAL_LEDS, 8, shift=(-6, 4))
    img = scene(truth, gain=1.5, gradient=0.25)
    assert_leds(detect_leds(img), truth)


def test_fixed_threshold_is_honoured():
    img = scene(NEUTRAL_LEDS)
    assert_leds(detect_leds(img, LedParams(threshold=200)), NEUTRAL_LEDS)
    # So low that the whole face is one cluster: the automatic ladder would have found them.
    assert detect_leds(img, LedParams(threshold=60)) is None


def test_three_leds_are_not_four():
    assert detect_leds(scene(NEUTRAL_LEDS[:3])) is None


def sway(n, peak_speed):
    """Side-to-side head motion (with some nodding and roll) reaching `peak_speed` px/frame."""
    omega = 2 * np.pi / 16
    amplitude = peak_speed / omega
    return [rolled(NEUTRAL_LEDS, 5 * np.sin(omega * t),
                   shift=(amplitude * np.sin(omega * t), 0.25 * amplitude * np.sin(2 * omega * t)))
            for t in range(n)]


def test_tracks_through_fast_motion():
    truths = sway(40, peak_speed=20.0)
    steps = np.linalg.norm(np.diff([p.mean(axis=0) for p in truths], axis=0), axis=1)
    assert steps.max() > 19.0
    tracker = LedTracker()
    statuses = []
    for i, truth in enumerate(truths):
        result = tracker.update(scene(truth, seed=i % 3))
        statuses.append(result.status)
        assert_leds(result.points, truth)
    assert statuses[0] == "redetected"
    assert statuses.count("tracked") >= 0.9 * len(truths)


def test_tracking_looks_only_near_the_predictions():
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    # A fifth LED-like spot appears far from the glasses: the windows never see it.
    img = draw_leds(face_background(0), np.vstack([NEUTRAL_LEDS + 1.5, [[280.0, 200.0]]]))
    result = tracker.update(img)
    assert result.status == "tracked"
    assert_leds(result.points, NEUTRAL_LEDS + 1.5)


def test_a_sudden_jump_falls_back_to_full_detection():
    tracker = LedTracker()
    assert tracker.update(scene(NEUTRAL_LEDS)).status == "redetected"
    assert tracker.update(scene(NEUTRAL_LEDS)).status == "tracked"
    jumped = NEUTRAL_LEDS + [60.0, 40.0]
    result = tracker.update(scene(jumped))
    assert result.status == "redetected"
    assert_leds(result.points, jumped)


def test_tracking_ignores_a_bar_crossing_an_led():
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    img = face_background(0)
    cv2.rectangle(img, (100, 122), (150, 127), 255.0, -1)  # through BL's window
    result = tracker.update(draw_leds(img, NEUTRAL_LEDS))
    assert result.status != "tracked"


def test_tracking_ignores_bright_skin_reaching_into_a_window():
    # A lit patch beside TR, apart from it but through its window's edge (a cheek, the rim of the
    # glasses on a photographed face): tracking keeps the LED's own blob.
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    img = face_background(0)
    cv2.rectangle(img, (224, 70), (240, 90), 255.0, -1)
    moved = NEUTRAL_LEDS + [1.0, 0.5]
    result = tracker.update(draw_leds(img, moved))
    assert result.status == "tracked"
    assert_leds(result.points, moved)


def test_a_highlight_inside_a_window_does_not_pull_the_centre():
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    img = face_background(0)
    cv2.rectangle(img, (127, 123), (129, 125), 255.0, -1)  # 3x3 px, 18 px right of BL
    result = tracker.update(draw_leds(img, NEUTRAL_LEDS))
    assert result.status == "tracked"
    assert_leds(result.points, NEUTRAL_LEDS)


def test_lost_frames_are_flagged_and_never_crash():
    tracker = LedTracker()
    frames = [scene(NEUTRAL_LEDS), np.zeros((240, 240 + 80), np.uint8),
              np.full((240, 320), 255, np.uint8), face_background(0).astype(np.uint8),
              scene(NEUTRAL_LEDS[:3]), scene(NEUTRAL_LEDS + 3.0)]
    results = [tracker.update(f) for f in frames]
    assert [r.status for r in results] == ["redetected", "lost", "lost", "lost", "lost", "tracked"]
    assert all(r.points is None for r in results[1:5])
    np.testing.assert_allclose(tracker.last_points, NEUTRAL_LEDS + 3.0, atol=TOL)


def test_tracker_keeps_last_points_for_prediction_while_lost():
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    tracker.update(np.zeros((240, 320), np.uint8))
    np.testing.assert_allclose(tracker.last_points, NEUTRAL_LEDS, atol=TOL)
    assert tracker.update(scene(NEUTRAL_LEDS + 2.0)).status == "tracked"


def test_seed_snaps_approximate_clicks_in_any_order():
    # A fifth LED-like spot close to the glasses: the clicks say which four are the LEDs.
    points = np.vstack([NEUTRAL_LEDS, [[160.0, 60.0]]])
    img = draw_leds(face_background(2), points)
    clicks = NEUTRAL_LEDS[[3, 0, 2, 1]] + [[6, -5], [-7, 4], [3, 8], [-8, -6]]
    tracker = LedTracker(seed=clicks)
    result = tracker.update(img)
    assert result.status == "seeded"
    assert_leds(result.points, NEUTRAL_LEDS)
    assert tracker.update(img).status == "tracked"


def test_reset_with_seed_and_a_click_far_from_any_blob():
    tracker = LedTracker()
    tracker.update(scene(NEUTRAL_LEDS))
    tracker.reset(seed=NEUTRAL_LEDS + [[0, 0], [0, 0], [0, 0], [60, 60]])
    with pytest.raises(LedError, match="seed"):
        tracker.update(scene(NEUTRAL_LEDS))


def test_bad_frames_raise_led_error():
    with pytest.raises(LedError):
        detect_leds(np.zeros((240, 320, 3), np.uint8))
    with pytest.raises(LedError):
        LedTracker().update(np.zeros((240, 320), np.float32))


def test_params_round_trip_and_validation():
    params = LedParams(threshold=190, area_min=0.001, search_radius=9.0)
    assert LedParams.from_dict(params.to_dict()) == params
    assert LedParams.from_dict({}) == LedParams()
    assert LedParams.from_dict({"threshold": None}).threshold is None
    for bad in ({"threshold": "high"}, {"area_min": True}, {"bogus": 1}, {"area_max": float("nan")},
                {"threshold": 12.5}, {"area_min": 0.01, "area_max": 0.005}, {"search_radius": -1}):
        with pytest.raises(LedError):
            LedParams.from_dict(bad)
    with pytest.raises(LedError):
        LedParams.from_dict([1, 2])


@settings(max_examples=200, deadline=None)
@given(roll=st.floats(-35, 35), aspect=st.floats(0.3, 3.0), tilt=st.floats(-15, 15),
       taper=st.floats(-0.2, 0.2), permutation=st.permutations(range(4)))
def test_order_quad_recovers_tl_tr_bl_br_of_any_rolled_quad(roll, aspect, tilt, taper, permutation):
    """Rectangles, parallelograms (sides tilted) and trapezoids (head yaw), rolled."""
    h = 100 * aspect
    dx = h * np.tan(np.radians(tilt))
    quad = np.array([[0.0, 0.0], [100.0, 0.0], [dx - 50 * taper, h], [100 + dx + 50 * taper, h]])
    quad = rolled(quad, roll)
    shuffled = quad[list(permutation)]
    np.testing.assert_array_equal(shuffled[order_quad(shuffled)], quad)


def test_a_seed_tracks_leds_too_small_for_full_detection():
    small = scene(NEUTRAL_LEDS, sigma=3.0)
    paper_floor = LedParams(find_area_factor=1.0)  # no lower floor: only the paper's window
    assert detect_leds(small, paper_floor) is None  # below the 0.13 % area bound
    tracker = LedTracker(paper_floor, seed=NEUTRAL_LEDS + 4.0)
    assert tracker.update(small).status == "seeded"
    result = tracker.update(scene(NEUTRAL_LEDS + [1.0, 0.5], sigma=3.0))
    assert result.status == "tracked"
    assert_leds(result.points, NEUTRAL_LEDS + [1.0, 0.5])


def test_a_failed_seed_is_reported_once_then_detection_takes_over():
    tracker = LedTracker(seed=NEUTRAL_LEDS + 80.0)
    with pytest.raises(LedError):
        tracker.update(scene(NEUTRAL_LEDS))
    assert tracker.update(scene(NEUTRAL_LEDS)).status == "redetected"
