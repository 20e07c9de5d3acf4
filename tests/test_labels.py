"""labels.json parsing, validation messages, takes and training-frame selection."""
import json

import numpy as np
import pytest

from model.errors import LabelError
from model.labels import Labels, Segment, training_frames
from model.regions import load_default_template

TEMPLATE = load_default_template()


def smile_take(start, rise=10, hold=5, fall=8, regions=None):
    return [Segment("smile", "positive", start, start + rise - 1, regions),
            Segment("smile", "apex", start + rise, start + rise + hold - 1, regions),
            Segment("smile", "negative", start + rise + hold, start + rise + hold + fall - 1, regions)]


def test_round_trip_and_regions_override(tmp_path):
    labels = Labels(0, smile_take(20) + smile_take(60, regions=("CR5",)))
    labels.save(tmp_path / "labels.json")
    again = Labels.load(tmp_path / "labels.json")
    assert again == labels
    raw = json.loads((tmp_path / "labels.json").read_text())
    assert "regions" not in raw["segments"][0] and raw["segments"][3]["regions"] == ["CR5"]
    cr5, cr6 = TEMPLATE.region("CR5"), TEMPLATE.region("CR6")
    assert len(again.segments_for(cr5, TEMPLATE)) == 6
    assert len(again.segments_for(cr6, TEMPLATE)) == 3


@pytest.mark.parametrize("text, message", [
    ("[1, 2", "labels.json: not valid JSON"),
    ('{"neutral_frame": "0", "segments": []}', "neutral_frame must be an integer"),
    ('{"segments": {}}', "segments must be a list"),
    ('{"segments": [{"gesture": "smile", "phase": "apex", "start": 1.5, "end": 3}]}',
     r"segment 0 \(smile apex\): start must be an integer frame"),
    ('{"segments": [{"gesture": "smile", "phase": "apex", "start": 1, "end": 3, "regions": "CR5"}]}',
     "regions must be a list of CR names"),
])
def test_malformed_files_name_the_file(tmp_path, text, message):
    p = tmp_path / "labels.json"
    p.write_text(text)
    with pytest.raises(LabelError, match=message):
        Labels.load(p)


def test_missing_file_is_a_label_error(tmp_path):
    with pytest.raises(LabelError, match="nope.json: cannot read"):
        Labels.load(tmp_path / "nope.json")


def test_validation_names_each_segment():
    segments = smile_take(20) + [
        Segment("grin", "positive", 50, 60),                       # 3
        Segment("smile", "hold", 70, 72),                          # 4
        Segment("frown", "positive", 90, 80),                      # 5
        Segment("frown", "positive", 2490, 2600),                  # 6
        Segment("frown", "positive", -3, 4),                       # 7
        Segment("smile", "positive", 25, 40),                      # 8 overlaps 0 and 1
        Segment("snarl", "positive", 300, 310, regions=("CR99",)),  # 9
        Segment("eye_blink", "apex", 400, 405),                    # 10
        Segment("eye_blink", "positive", 406, 410),                # 11
    ]
    problems = Labels(3000, segments).validate(2500, TEMPLATE)
    expected = [
        "neutral_frame 3000 is outside the video (frames 0-2499)",
        "segment 3 (grin positive 50-60): unknown gesture 'grin'",
        "segment 4 (smile hold 70-72): unknown phase 'hold'",
        "segment 5 (frown positive 90-80): starts after it ends",
        "segment 6 (frown positive 2490-2600): ends at frame 2600, past the last frame 2499",
        "segment 7 (frown positive -3-4): starts at a negative frame -3",
        "segment 8 (smile positive 25-40): overlaps segment 0 (smile positive 20-29) in CR5, CR6",
        "segment 9 (snarl positive 300-310 [CR99]): regions names unknown CR 'CR99'",
        "segment 10 (eye_blink apex 400-405): apex comes before the positive of the same take, "
        "segment 11 (eye_blink positive 406-410)",
    ]
    for e in expected:
        assert any(p.startswith(e) for p in problems), (e, problems)
    with pytest.raises(LabelError, match=r"^labels: neutral_frame 3000 .*\(and \d+ more\)$"):
        Labels(3000, segments).check(2500, TEMPLATE)


def test_one_sided_labels_of_one_gesture_may_overlap_in_time():
    labels = Labels(0, smile_take(20, regions=("CR5",)) + smile_take(23, regions=("CR6",)))
    assert labels.validate(200, TEMPLATE) == []


def test_training_frames_positive_ramp_neutral_and_takes():
    labels = Labels(0, smile_take(20) + smile_take(100) + [Segment("frown", "positive", 60, 64)])
    cr5 = TEMPLATE.region("CR5")
    frames, muscle, intensity, take = training_frames(labels, cr5, TEMPLATE, n_frames=200,
                                                      phases=("positive",))
    smile = muscle == 9
    assert frames[smile].tolist() == list(range(20, 30)) + list(range(100, 110))
    assert np.allclose(intensity[smile][:10], np.arange(1, 11) / 10)
    frown = muscle == 13
    assert frames[frown].tolist() == list(range(60, 65)) and intensity[frown][-1] == 1.0
    neutral = muscle == -1
    assert 0 in frames[neutral] and np.all(intensity[neutral] == 0)
    busy = [(20 - 2, 42 + 2), (60 - 2, 64 + 2), (100 - 2, 122 + 2)]
    for f in frames[neutral]:
        assert not any(a <= f <= b for a, b in busy), f
    assert sorted(set(take[~neutral].tolist())) == [0, 1, 2]  # takes numbered in time order
    assert take[frames == 199][0] == 2 and take[frames == 0][0] == 0  # nearest take
    with_apex = training_frames(labels, cr5, TEMPLATE, n_frames=200, phases=("positive", "apex"))
    assert (with_apex[1] == 9).sum() == 30 and with_apex[2][with_apex[1] == 9].max() == 1.0


def test_every_labelled_phase_is_trained_on_with_bracketed_intensities():
    """Rise from 0 to 1.0 at its last frame, apex 1.0, fall from 1.0 to 0 just past its end; a
    fall with no apex before it still starts from 1.0."""
    lone_fall = [Segment("frown", "negative", 160, 163)]
    labels = Labels(0, smile_take(20, rise=4, hold=3, fall=4) + lone_fall)
    frames, muscle, intensity, take = training_frames(labels, TEMPLATE.region("CR5"), TEMPLATE,
                                                      n_frames=200)
    smile = muscle == 9
    assert frames[smile].tolist() == list(range(20, 31))
    assert np.allclose(intensity[smile], [0.25, 0.5, 0.75, 1, 1, 1, 1, 0.8, 0.6, 0.4, 0.2])
    frown = muscle == 13
    assert frames[frown].tolist() == [160, 161, 162, 163]
    assert np.allclose(intensity[frown], [0.8, 0.6, 0.4, 0.2]) and take[frown][0] != take[smile][0]


def test_neutral_budgets_grow_with_the_faint_samples():
    """Falls add faint samples near neutral as rises do: the neutral frames grow with them, so
    the neutral share of the vote stays what it was with positive frames alone."""
    labels = Labels(0, [s for start in range(20, 2000, 40) for s in smile_take(start, 8, 4, 8)])
    region = TEMPLATE.region("CR5")
    rise = training_frames(labels, region, TEMPLATE, n_frames=2100, phases=("positive",), neutral_max=100)
    every = training_frames(labels, region, TEMPLATE, n_frames=2100, neutral_max=100)
    assert (rise[1] == -1).sum() == 100
    faint = lambda f: ((f[1] >= 0) & (f[2] < 0.5)).sum()
    assert (faint(rise), faint(every)) == (50 * 3, 50 * (3 + 4))   # 1/8..3/8; 4/9..1/9
    assert (every[1] == -1).sum() == round(100 * 7 / 3)


def test_override_restricts_training_to_the_named_side():
    labels = Labels(0, smile_take(20, regions=("CR6",)))
    assert not (training_frames(labels, TEMPLATE.region("CR5"), TEMPLATE, n_frames=80)[1] >= 0).any()
    assert (training_frames(labels, TEMPLATE.region("CR6"), TEMPLATE, n_frames=80)[1] == 10).sum() == 23


def test_other_crs_gestures_give_balanced_neutral_frames_with_take_ids():
    # CR5 trains on smile; a snarl (CR7 only) and a CR6-only frown are neutral for CR5.
    snarl = [Segment("snarl", "positive", 60, 69), Segment("snarl", "apex", 70, 79)]
    frown = [Segment("frown", "positive", 150, 159, ("CR6",)), Segment("frown", "apex", 160, 169, ("CR6",))]
    labels = Labels(0, smile_take(20) + smile_take(100) + snarl + frown)
    frames, muscle, intensity, take = training_frames(labels, TEMPLATE.region("CR5"), TEMPLATE,
                                                      n_frames=200, neutral_max=0, foreign_ratio=0.5,
                                                      phases=("positive",))
    foreign = frames[(muscle == -1) & (frames > 0)]
    assert len(foreign) == (muscle == 9).sum() // 2
    spill = list(range(65, 80)) + list(range(155, 170))  # apex and the rise's second half
    assert set(foreign.tolist()) <= set(spill) and foreign.min() < 100 < foreign.max()
    assert np.all(intensity[muscle == -1] == 0)
    assert set(take[np.isin(frames, foreign)].tolist()) == {0, 1}  # nearest own take
    # The CR6-only frown is CR6's own: never one of its neutral frames.
    cr6 = training_frames(labels, TEMPLATE.region("CR6"), TEMPLATE, n_frames=200, neutral_max=0)
    assert not np.isin(cr6[0][cr6[1] == -1], np.arange(148, 172)).any()


def test_foreign_frames_overlapping_own_segments_stay_out():
    # One-sided smiles overlapping in time: CR5's own take masks the CR6-only take for CR5.
    labels = Labels(0, smile_take(20, regions=("CR5",)) + smile_take(23, hold=30, regions=("CR6",)))
    frames, muscle, *_ = training_frames(labels, TEMPLATE.region("CR5"), TEMPLATE, n_frames=100,
                                         neutral_max=0, foreign_ratio=10.0, phases=("positive",))
    foreign = frames[(muscle == -1) & (frames > 0)]
    # The CR6 apex past CR5's take and the first half of its fall.
    assert foreign.tolist() == list(range(42 + 2 + 1, 67))
    assert training_frames(labels, TEMPLATE.region("CR5"), TEMPLATE, n_frames=100, neutral_max=0,
                           foreign_ratio=0.0)[0].tolist()[-1] == 0  # ratio 0: quiet frames only
