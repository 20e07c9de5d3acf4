"""The synthetic actor: determinism, muscle locality and distinctness, LEDs, calibration labels."""
import cv2
import numpy as np
import pytest

from model.catalogue import GESTURES, MUSCLES, N_MUSCLES, muscles_of_gesture
from model.synth import (HeadPose, Lighting, SyntheticActor, make_calibration_session,
                         make_performance)

W, H = 320, 240


@pytest.fixture(scope="module")
def actor():
    return SyntheticActor(seed=0)


@pytest.fixture(scope="module")
def session(actor):
    return make_calibration_session(seed=0, actor=actor)


def region_masks(actor):
    masks = {}
    for region in actor.regions()["regions"]:
        mask = np.zeros((H, W), np.uint8)
        cv2.fillPoly(mask, [np.round(np.asarray(region["polygon"])).astype(np.int32)], 1)
        masks[region["name"]] = mask.astype(bool)
    return masks


def one_muscle(muscle, intensity=1.0):
    state = np.zeros(N_MUSCLES, np.float32)
    state[muscle] = intensity
    return state


def test_render_is_deterministic_from_the_seed(actor):
    state = one_muscle(9, 0.7)
    pose = HeadPose(roll_deg=2.0, tx=3.0, ty=-1.0, scale=1.02)
    first = actor.render(state, pose, Lighting(0.9, 10, 0), rng=np.random.default_rng(5))
    again = SyntheticActor(seed=0).render(state, pose, Lighting(0.9, 10, 0), rng=np.random.default_rng(5))
    other_face = SyntheticActor(seed=3).render(state, pose, Lighting(0.9, 10, 0), rng=np.random.default_rng(5))
    assert first.dtype == np.uint8 and first.shape == (H, W)
    assert np.array_equal(first, again)
    assert not np.array_equal(first, other_face)


def test_skin_texture_gives_the_laplacian_something_everywhere_on_the_face(actor):
    lap = np.abs(cv2.Laplacian(actor.render(np.zeros(N_MUSCLES)).astype(np.float32), cv2.CV_32F))
    for name, mask in region_masks(actor).items():
        assert np.percentile(lap[mask], 25) > 0.3, name


@pytest.mark.parametrize("muscle", MUSCLES, ids=lambda m: m.name)
def test_each_muscle_changes_mainly_its_own_region(actor, muscle):
    masks = region_masks(actor)
    neutral = actor.render(np.zeros(N_MUSCLES)).astype(np.float32)
    energy = (actor.render(one_muscle(muscle.id)).astype(np.float32) - neutral) ** 2
    inside = energy[masks[muscle.default_region]]
    assert energy.sum() > 0
    assert inside.sum() / energy.sum() > 0.8
    assert np.sqrt(inside.mean()) > 3.0   # clearly visible: several grey levels RMS over the CR


def test_muscle_effect_is_smooth_in_intensity(actor):
    neutral = actor.render(np.zeros(N_MUSCLES)).astype(np.float32)
    for muscle in (0, 6, 9, 15):
        change = [np.abs(actor.render(one_muscle(muscle, k)).astype(np.float32) - neutral).sum()
                  for k in np.linspace(0, 1, 11)]
        steps = np.diff(change)
        assert np.all(steps > 0), MUSCLES[muscle].name
        assert steps.max() < 3.0 * np.median(steps), MUSCLES[muscle].name


def test_muscles_of_one_region_look_different(actor):
    masks = region_masks(actor)
    neutral = actor.render(np.zeros(N_MUSCLES)).astype(np.float32)
    for region in actor.regions()["regions"]:
        mask = masks[region["name"]]
        diffs = {m: (actor.render(one_muscle(m)).astype(np.float32) - neutral)[mask] for m in region["muscles"]}
        for i, a in enumerate(region["muscles"]):
            for b in region["muscles"][i + 1:]:
                correlation = np.corrcoef(diffs[a], diffs[b])[0, 1]
                assert correlation < 0.7, (region["name"], a, b, correlation)


def bright_blobs(img):
    _, binary = cv2.threshold(img, 235, 255, cv2.THRESH_BINARY)
    n, _, stats, centroids = cv2.connectedComponentsWithStats(binary)
    return stats[1:], centroids[1:]


@pytest.mark.parametrize("pose", [HeadPose(), HeadPose(3.5, 6.0, -4.0, 1.03), HeadPose(-4.0, -7.0, 3.0, 0.97)])
def test_leds_are_four_compact_bright_blobs_where_led_positions_says(actor, pose):
    img = actor.render(one_muscle(6), pose, Lighting(1.15, 20, 10), rng=np.random.default_rng(0),
                       noise_sigma=2.0)
    stats, centroids = bright_blobs(img)
    assert len(stats) == 4
    area = stats[:, cv2.CC_STAT_AREA] / (W * H)
    assert np.all((area > 0.0013) & (area < 0.008))
    expected = actor.led_positions(pose)
    for point in expected:
        assert np.min(np.hypot(*(centroids - point).T)) < 0.5
    tl, tr, bl, br = expected
    assert tl[0] < tr[0] and bl[0] < br[0] and tl[1] < bl[1] and tr[1] < br[1]


def test_pose_is_a_similarity_of_the_whole_image(actor):
    """Un-warping the posed frame with the pose inverse recovers the neutral frame (LEDs included)."""
    pose = HeadPose(3.0, 5.0, -3.0, 1.02)
    posed = actor.render(one_muscle(9), pose, blur_sigma=0).astype(np.float32)
    canonical = actor.render(one_muscle(9), blur_sigma=0).astype(np.float32)
    matrix = cv2.getAffineTransform(actor.led_positions(pose)[:3].astype(np.float32),
                                    actor.neutral_leds[:3].astype(np.float32))
    restored = cv2.warpAffine(posed, matrix, (W, H), flags=cv2.INTER_LINEAR)
    inner = (slice(30, 210), slice(60, 260))
    assert np.median(np.abs(restored - canonical)[inner]) < 2.0


def test_calibration_labels_cover_every_gesture_six_times_and_match_truth(session):
    labels, truth = session.labels, session.truth
    assert labels["neutral_frame"] == 0 and not truth[0].any()
    assert 1500 <= len(session.frames) <= 2500 and len(truth) == len(session.frames)
    segments = labels["segments"]
    for gesture in GESTURES:
        phases = [s["phase"] for s in segments if s["gesture"] == gesture]
        assert phases == ["positive", "apex", "negative"] * 6, gesture
    labelled = np.zeros(len(truth), bool)
    for s in segments:
        frames = np.arange(s["start"], s["end"] + 1)
        assert not labelled[frames].any()
        labelled[frames] = True
        muscles = list(muscles_of_gesture(s["gesture"]))
        others = np.setdiff1d(np.arange(N_MUSCLES), muscles)
        levels = truth[frames][:, muscles]
        assert not truth[frames][:, others].any()
        assert np.all(levels == levels[:, :1])      # every muscle of the gesture moves together
        level = levels[:, 0]
        if s["phase"] == "positive":
            k = len(frames)
            assert np.allclose(level, np.arange(1, k + 1) / k)
        elif s["phase"] == "apex":
            assert np.all(level == 1.0)
        else:
            assert np.all(np.diff(level) < 0) and 0 < level[-1] < level[0] < 1
    assert not truth[~labelled].any()               # everything unlabelled is neutral


def test_calibration_leds_follow_the_sway(session, actor):
    assert np.allclose(session.leds[0], actor.neutral_leds)
    drift = np.abs(session.leds - session.leds[0]).max()
    assert 0.5 < drift < 15
    stats, centroids = bright_blobs(session.frames[len(session.frames) // 2])
    assert len(stats) == 4
    for point in session.leds[len(session.frames) // 2]:
        assert np.min(np.hypot(*(centroids - point).T)) < 0.75


def test_performance_runs_several_regions_with_one_muscle_each(actor):
    performance = make_performance(seed=1, n_frames=300, actor=actor)
    truth = performance.truth
    assert truth.shape == (300, N_MUSCLES) and truth.dtype == np.float32
    assert performance.frames.shape == (300, H, W)
    assert not truth[0].any() and truth.max() <= 1.0
    regions = {}
    for m in MUSCLES:
        regions.setdefault(m.default_region, []).append(m.id)
    active_per_region = np.stack([(truth[:, ids] > 0).sum(axis=1) for ids in regions.values()], axis=1)
    assert active_per_region.max() == 1
    assert active_per_region.sum(axis=1).max() >= 3
    assert (truth > 0).any(axis=0).sum() >= 12        # most muscles get exercised
    assert np.abs(performance.leds - performance.leds[0]).max() > 3


def test_leds_lie_outside_every_default_region(actor):
    """LEDs keep their brightness when the lighting changes; inside a CR they would bias it."""
    led_mask = actor.render(np.zeros(N_MUSCLES)) > 235
    for name, mask in region_masks(actor).items():
        assert not (mask & led_mask).any(), name
