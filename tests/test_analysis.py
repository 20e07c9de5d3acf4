"""Analyzer on a small hand-made scene (independent of the synthetic actor), states CSV."""
import math

import cv2
import numpy as np
import pytest

from model.analysis import Analyzer, Stabiliser, read_states_csv, write_states_csv
from model.errors import CancelledError, SourceError, TrainingError
from model.labels import Labels, Segment
from model.regions import Region, Template
from model.training import nearest_signatures_state, train_all
from model.warp import PoseNormaliser

W, H = 320, 240
LEDS = np.array([[100.0, 70.0], [220.0, 70.0], [100.0, 110.0], [220.0, 110.0]])
TEMPLATE = Template((W, H), [
    Region("L", (9, 11), [[90, 140], [150, 140], [150, 200], [90, 200]]),
    Region("R", (10,), [[170, 140], [230, 140], [230, 200], [170, 200]]),
])
_rng = np.random.default_rng(7)
FACE = cv2.GaussianBlur(_rng.uniform(60, 160, (H, W)).astype(np.float32), (0, 0), 1.5)
# A "muscle" is a smooth local brightness pattern: 9 a horizontal bar, 11 a vertical one, 10 a blob.
YY, XX = np.mgrid[0:H, 0:W].astype(np.float32)
EFFECTS = {
    9: 60 * np.exp(-((XX - 120) ** 2 / 300 + (YY - 160) ** 2 / 30)),
    11: 60 * np.exp(-((XX - 110) ** 2 / 30 + (YY - 175) ** 2 / 300)),
    10: 60 * np.exp(-((XX - 200) ** 2 + (YY - 170) ** 2) / 150),
}
# Four near-saturated round LEDs of radius 7 px (about 0.2 % of the image each).
LED_LAYER = cv2.GaussianBlur(sum(250.0 * (((XX - x) ** 2 + (YY - y) ** 2) <= 49) for x, y in LEDS)
                             .astype(np.float32), (0, 0), 1.0)


def render(state: dict[int, float], shift=(0.0, 0.0), gain=1.0, leds=True) -> np.ndarray:
    img = FACE.copy()
    for m, s in state.items():
        img += s * EFFECTS[m]
    img *= gain
    if leds:
        img = np.maximum(img, LED_LAYER)
    shifted = cv2.warpAffine(img, np.float32([[1, 0, shift[0]], [0, 1, shift[1]]]), (W, H),
                             borderMode=cv2.BORDER_REPLICATE)
    return np.clip(shifted, 0, 255).astype(np.uint8)


def calibration():
    """Neutral, then three takes of each gesture: 10 rising frames, 4 held, 6 falling."""
    frames, segments = [render({})] * 10, []
    for gesture, muscles in (("smile", (9, 10)), ("cheek_pinch", (11,))):
        for _ in range(3):
            start = len(frames)
            ramp = [(j + 1) / 10 for j in range(10)] + [1.0] * 4 + [1 - (j + 1) / 6 for j in range(6)]
            frames += [render({m: s for m in muscles}) for s in ramp]
            segments += [Segment(gesture, "positive", start, start + 9),
                         Segment(gesture, "apex", start + 10, start + 13),
                         Segment(gesture, "negative", start + 14, start + 19)]
            frames += [render({})] * 8
    return np.stack(frames), Labels(0, segments)


@pytest.fixture(scope="module")
def models():
    frames, labels = calibration()
    normaliser = PoseNormaliser(LEDS, (W, H), 3, roi=TEMPLATE.union_bbox())
    return train_all(frames, TEMPLATE, labels, normaliser, "ica")


def test_each_region_is_classified_independently(models):
    analyzer = Analyzer(LEDS, TEMPLATE, models, stabilise=None)
    result = analyzer.analyze_frame(render({9: 0.8, 10: 0.8}, shift=(4, -3), gain=1.2), index=5)
    assert result.index == 5 and result.led_status != "lost"
    assert result.regions["L"].muscle == 9 and result.regions["R"].muscle == 10
    assert result.state[9] == pytest.approx(0.8, abs=0.15) and result.state[10] == pytest.approx(0.8, abs=0.15)
    assert np.count_nonzero(result.state) == 2 and result.state.dtype == np.float32
    pinch = analyzer.analyze_frame(render({11: 1.0}, shift=(3, -2)))
    assert pinch.regions["L"].muscle == 11 and pinch.regions["R"].muscle == -1
    assert analyzer.last_normalised.shape == (H, W)


def test_lost_leds_hold_the_previous_state_and_are_flagged(models):
    analyzer = Analyzer(LEDS, TEMPLATE, models, stabilise=None)
    first = analyzer.analyze_frame(render({11: 1.0}), 0)
    lost = analyzer.analyze_frame(render({}, leds=False), 1)
    assert lost.led_status == "lost"
    assert lost.regions["L"].muscle == first.regions["L"].muscle == 11
    assert np.array_equal(lost.state, first.state) and math.isnan(lost.regions["L"].distance)


def test_hysteresis_ignores_a_one_frame_flip(models):
    sequence = [render({9: 1.0})] * 3 + [render({11: 1.0})] + [render({9: 1.0})] * 3
    plain = Analyzer(LEDS, TEMPLATE, models, stabilise=None).analyze_source(np.stack(sequence))
    held = Analyzer(LEDS, TEMPLATE, models, stabilise=Stabiliser(hold_frames=2, margin=2.0))
    steady = held.analyze_source(np.stack(sequence))
    assert [r.regions["L"].muscle for r in plain] == [9, 9, 9, 11, 9, 9, 9]
    assert [r.regions["L"].muscle for r in steady] == [9] * 7


def test_untrained_or_changed_regions_are_refused(models):
    with pytest.raises(TrainingError, match="untrained CR: R"):
        Analyzer(LEDS, TEMPLATE, {"L": models["L"]})
    moved = Template((W, H), [TEMPLATE.regions[0],
                              Region("R", (10,), [[171, 140], [230, 140], [230, 200], [171, 200]])])
    with pytest.raises(TrainingError, match="region R: its polygon changed"):
        Analyzer(LEDS, moved, models)
    with pytest.raises(SourceError, match="frame 3 is 160x120"):
        Analyzer(LEDS, TEMPLATE, models).analyze_frame(np.zeros((120, 160), np.uint8), 3)


def test_states_csv_round_trip(models, tmp_path):
    analyzer = Analyzer(LEDS, TEMPLATE, models)
    results = analyzer.analyze_source(np.stack([render({9: 0.6}), render({}, leds=False)]))
    path = tmp_path / "states.csv"
    write_states_csv(path, results, TEMPLATE)
    lines = path.read_text().splitlines()
    assert lines[0] == ("frame," + ",".join(f"m{i}" for i in range(16))
                        + ",L_state,R_state,L_distance,R_distance,led_status")
    assert lines[1].split(",")[17].startswith("zygomatic_left@") and lines[2].endswith(",lost")
    frames, states = read_states_csv(path)
    assert frames.tolist() == [0, 1] and states.shape == (2, 16)
    assert np.allclose(states, np.stack([r.state for r in results]), atol=1e-4)


@pytest.mark.parametrize("text, message", [
    ("a,b\n1,2\n", "not a states CSV"),
    ("frame," + ",".join(f"m{i}" for i in range(16)) + "\n1,x\n", "row 2 is malformed"),
    ("frame," + ",".join(f"m{i}" for i in range(16)) + "\n1" + ",2" * 16 + "\n", "row 2 needs 16"),
])
def test_bad_states_csv_names_the_file(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(SourceError, match=f"bad.csv: {message}"):
        read_states_csv(path)


def test_train_all_reports_progress_honours_cancel_and_names_untrainable_regions():
    frames, labels = calibration()
    normaliser = PoseNormaliser(LEDS, (W, H), 3)
    seen = []
    train_all(frames, TEMPLATE, labels, normaliser, "pca", regions=["R"],
              progress=lambda f, text: seen.append((f, text)))
    assert seen[-1] == (1.0, "trained") and any(t == "training R" for _, t in seen)
    assert all(0.0 <= f <= 1.0 for f, _ in seen)
    with pytest.raises(CancelledError):
        train_all(frames, TEMPLATE, labels, normaliser, cancel=lambda: True)
    smile_only = Labels(0, [s for s in labels.segments if s.gesture == "smile"])
    only_l = Template((W, H), [Region("L", (11,), TEMPLATE.regions[0].polygon)])
    with pytest.raises(TrainingError, match="region L: no positive frames"):
        train_all(frames, only_l, smile_only, normaliser)


def test_analysis_refuses_a_different_laplacian_than_training(models):
    with pytest.raises(TrainingError, match="region L: trained with Laplacian 3.*analysing with Laplacian 5"):
        Analyzer(LEDS, TEMPLATE, models, laplacian_ksize=5)


def test_folded_per_frame_path_matches_the_training_descriptor(models):
    """The Analyzer folds blur and feather into M; it must classify exactly like the model does
    on the descriptor that training computes."""
    analyzer = Analyzer(LEDS, TEMPLATE, models, stabilise=None)
    img = render({9: 0.7, 10: 0.4}, shift=(2.5, -1.5), gain=0.9)
    result = analyzer.analyze_frame(img)
    descriptor = analyzer.descriptor
    _, box = descriptor.compute(img, analyzer.tracker.last_points)
    for region in TEMPLATE.regions:
        model = models[region.name]
        x = box.ravel()[descriptor.box_index(model.pixel_index)] * descriptor.pixel_weights(region)
        muscle, intensity, distance = model.classify(x)
        state = result.regions[region.name]
        # The folded projection rounds differently; the weighted intensity follows it closely.
        assert state.muscle == muscle and state.intensity == pytest.approx(intensity, abs=1e-4)
        assert state.distance == pytest.approx(distance, abs=2e-3)


def test_nearest_signatures_vote_neutral_and_average_the_intensity():
    """Row 0: the nearest is muscle 9 at 0.1 but three of the five nearest are neutral -> neutral.
    Row 1: the nearest is muscle 9; its intensity is the 1/(1 - similarity) weighted mean of the
    muscle-9 signatures among the five nearest (not the far one at 1.0, not muscle 11's).
    Row 2: fewer signatures than neighbours, padding (-inf, label -2) never counts."""
    muscle = np.array([[-1, -1, -1, 9, 9, 9, 11],
                       [-1, -1, 9, 9, 9, 11, 9],
                       [-1, 9, -2, -2, -2, -2, -2]], np.int16)
    intensity = np.array([[0, 0, 0, 0.1, 0.5, 0.6, 0.5],
                          [0, 0, 0.4, 0.6, 0.2, 0.8, 1.0],
                          [0, 0.3, 0, 0, 0, 0, 0]], np.float32)
    similarity = np.array([[0.97, 0.96, 0.95, 0.98, 0.5, 0.4, 0.94],
                           [0.5, 0.4, 0.99, 0.98, 0.96, 0.97, 0.1],
                           [0.2, 0.9, -np.inf, -np.inf, -np.inf, -np.inf, -np.inf]], np.float32)
    state_muscle, state_intensity, best = nearest_signatures_state(similarity, muscle, intensity)
    assert state_muscle.tolist() == [-1, 9, 9]
    weight = 1 / (1 - np.array([0.99, 0.98, 0.96]))
    expected = float(weight @ np.array([0.4, 0.6, 0.2]) / weight.sum())
    assert state_intensity[0] == 0
    assert state_intensity[1] == pytest.approx(expected, abs=1e-4)
    assert state_intensity[2] == pytest.approx(0.3)
    assert best == pytest.approx([0.98, 0.99, 0.9])


@pytest.mark.parametrize("ksize", [1, 3, 5])
def test_folded_laplacian_is_exact_where_the_frame_clips_the_box(ksize):
    """The fold reflects like OpenCV's Laplacian where the box has no margin (frame edges)."""
    from model.analysis import _fold_laplacian
    normaliser = PoseNormaliser(LEDS, (W, H), ksize, roi=(250, 190, 320, 240))  # clipped right, bottom
    rng = np.random.default_rng(ksize)
    rectangle = (slice(20, 50), slice(40, 70))  # of the roi, reaching its right and bottom edges
    projection = rng.standard_normal((3, 30 * 30)).astype(np.float32)
    warped = rng.uniform(0, 255, (normaliser.box[3] - normaliser.box[1],
                                  normaliser.box[2] - normaliser.box[0])).astype(np.float32)
    (rows, cols), folded = _fold_laplacian(rectangle, projection, normaliser)
    laplacian = normaliser.laplacian(warped)[normaliser.roi_in_box][rectangle]
    want = projection @ laplacian.ravel()
    np.testing.assert_allclose(folded @ warped[rows, cols].ravel(), want, rtol=1e-5, atol=1e-5 * np.abs(want).max())


def test_pixels_models_gather_and_classify_like_the_training_descriptor():
    """"pixels" models cannot fold (their identity is implicit): the Analyzer gathers and weights
    their pixels and compares them one CR at a time, like model.classify does."""
    frames, labels = calibration()
    normaliser = PoseNormaliser(LEDS, (W, H), 3, roi=TEMPLATE.union_bbox())
    models = train_all(frames, TEMPLATE, labels, normaliser, "pixels")
    analyzer = Analyzer(LEDS, TEMPLATE, models, stabilise=None)
    img = render({11: 0.8}, shift=(-2.0, 1.5))
    result = analyzer.analyze_frame(img)
    _, box = analyzer.descriptor.compute(img, analyzer.tracker.last_points)
    for region in TEMPLATE.regions:
        model = models[region.name]
        x = box.ravel()[analyzer.descriptor.box_index(model.pixel_index)] * analyzer.descriptor.pixel_weights(region)
        muscle, intensity, distance = model.classify(x)
        state = result.regions[region.name]
        assert state.muscle == muscle and state.intensity == pytest.approx(intensity, abs=1e-4)
        assert state.distance == pytest.approx(distance, abs=1e-4)
    assert result.regions["L"].muscle == 11 and analyzer.last_normalised.shape == (H, W)


def test_neutral_median_drops_a_one_frame_false_positive_and_delays_onsets_by_one():
    from model.analysis import NeutralMedian, RegionState
    median = NeutralMedian(2)
    # CR 0: neutral, a one-frame blip, neutral, then an onset held; CR 1: steadily active.
    cr0 = [(-1, 0.0), (9, 0.3), (-1, 0.0), (11, 0.4), (11, 0.6), (11, 0.8)]
    out = [median([RegionState(m, i, 0.1), RegionState(10, 0.5, 0.2)]) for m, i in cr0]
    assert [s[0].muscle for s in out] == [-1, -1, -1, -1, 11, 11]
    assert out[5][0].intensity == pytest.approx(0.6) and out[5][0].distance == 0.1
    assert [s[1].muscle for s in out] == [-1, 10, 10, 10, 10, 10]
    median.reset()
    assert median([RegionState(9, 0.5, 0.1), RegionState(-1, 0.0, 0.1)])[0].muscle == -1


def test_the_neutral_median_setting_reaches_the_analyzer(models):
    sequence = np.stack([render({})] * 2 + [render({9: 1.0})] * 3)
    plain = Analyzer(LEDS, TEMPLATE, models, stabilise=None).analyze_source(sequence)
    filtered = Analyzer(LEDS, TEMPLATE, models, stabilise=None, neutral_median=True).analyze_source(sequence)
    assert [r.regions["L"].muscle for r in plain] == [-1, -1, 9, 9, 9]
    assert [r.regions["L"].muscle for r in filtered] == [-1, -1, -1, 9, 9]
