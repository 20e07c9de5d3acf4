"""Co-articulation pseudo-muscles (issue 16 §6), at model level (no Qt): combination entries in
templates, combination gestures in labels and the calibration script, training and
classification, the analysis' state vector and CSV, characters and the compositor's fallback."""
import json
import math

import numpy as np
import pytest

from model.analysis import (Analyzer, FrameResult, RegionState, combination_states,
                            read_states_csv, state_vector, write_states_csv)
from model.calibration import (calibration_script, combination_gestures, proposed_labels,
                               session_gestures)
from model.catalogue import (GESTURES, PSEUDO_BASE, combination_gesture, components, is_label_gesture,
                             muscle_id_of_name, muscle_name, parse_combination, pseudo_id)
from model.character import Character
from model.compositor import Compositor
from model.editing import copy_region, same_region
from model.errors import CharacterError, LabelError, RegionError
from model.labels import Labels, Segment, training_frames
from model.leds import detect_leds
from model.puppet import PuppetChain
from model.regions import Template, load_default_template
from model.synth import SyntheticActor, make_calibration_session
from model.training import RegionModel, train_all, train_region
from model.warp import PoseNormaliser

WIDE_SMILE = "smile+cheek_pinch"
LEFT_WIDE = pseudo_id((9, 11))     # zygomatic_left + risorius_left, in CR5


def template_with(combinations_of: dict[str, list]) -> dict:
    d = load_default_template().to_dict()
    for r in d["regions"]:
        if r["name"] in combinations_of:
            r["combinations"] = combinations_of[r["name"]]
    return d


# ---- the catalogue ---------------------------------------------------------------------------
def test_pseudo_ids_name_their_muscles():
    assert components(LEFT_WIDE) == (9, 11)
    assert muscle_name(LEFT_WIDE) == "zygomatic_left+risorius_left"
    assert parse_combination("risorius_left+zygomatic_left") == LEFT_WIDE  # order does not matter
    assert muscle_id_of_name("zygomatic_left+risorius_left") == LEFT_WIDE
    assert muscle_id_of_name("zygomatic_left") == 9
    assert combination_gesture(LEFT_WIDE) == WIDE_SMILE
    assert is_label_gesture(WIDE_SMILE) and is_label_gesture("smile")
    assert not is_label_gesture("smile+grin") and not is_label_gesture("smile+smile")
    assert components(-1) == () and components(4) == (4,)


# ---- templates -------------------------------------------------------------------------------
def test_template_with_a_combination_loads_and_round_trips():
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"]}))
    assert t.region("CR5").combinations == (LEFT_WIDE,)
    assert t.region("CR6").combinations == ()
    d = t.to_dict()
    assert d["regions"][5]["combinations"] == ["zygomatic_left+risorius_left"]
    assert "combinations" not in d["regions"][6]
    assert Template.from_dict(d).region("CR5").combinations == (LEFT_WIDE,)


def test_templates_without_combinations_are_unchanged(tmp_path):
    from model.regions import DEFAULT_TEMPLATE_PATH
    original = json.loads(DEFAULT_TEMPLATE_PATH.read_text())
    assert load_default_template().to_dict() == original   # no new key appears


@pytest.mark.parametrize("entry, words", [
    ("zygomatic_left+frontalis_left", "frontalis_left, not a muscle of CR5"),
    ("zygomatic_left+zygomatic_lft", "unknown muscle 'zygomatic_lft'"),
    ("zygomatic_left", "muscle names joined by '+'"),
    ("zygomatic_left+zygomatic_left", "names a muscle twice"),
    (9, "muscle names joined by '+'"),
])
def test_a_bad_combination_is_one_clear_message_naming_the_cr(entry, words):
    with pytest.raises(RegionError) as err:
        Template.from_dict(template_with({"CR5": [entry]}), source="t.json")
    message = str(err.value)
    assert "region CR5" in message and words in message and "\n" not in message


def test_a_combination_listed_twice_or_not_a_list_is_refused():
    with pytest.raises(RegionError, match="region CR5: combination zygomatic_left"
                                          r"\+risorius_left is listed twice"):
        Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left",
                                                  "risorius_left+zygomatic_left"]}))
    with pytest.raises(RegionError, match="region CR5: combinations must be a list"):
        Template.from_dict(template_with({"CR5": "zygomatic_left+risorius_left"}))


def test_template_edits_keep_or_compare_combinations():
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"]}))
    region = t.region("CR5")
    assert copy_region(region).combinations == (LEFT_WIDE,)
    assert t.renamed("CR5", "mouth").region("mouth").combinations == (LEFT_WIDE,)
    plain = copy_region(region)
    plain.combinations = ()
    assert not same_region(region, plain)


# ---- labels and the calibration script -------------------------------------------------------
def combination_labels() -> Labels:
    return Labels(0, [Segment("smile", "positive", 10, 14), Segment("smile", "apex", 15, 18),
                      Segment(WIDE_SMILE, "positive", 30, 34), Segment(WIDE_SMILE, "apex", 35, 38),
                      Segment(WIDE_SMILE, "negative", 39, 42),
                      Segment("eye_blink", "positive", 60, 64)])


def test_labels_with_a_combination_gesture():
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"],
                                          "CR6": ["zygomatic_right+risorius_right"]}))
    labels = Labels.from_dict(combination_labels().to_dict())
    assert labels.validate(100, t) == []
    assert labels.scope(labels.segments[2], t) == {"CR5", "CR6"}
    frames, muscle, intensity, take = training_frames(labels, t.region("CR5"), t, n_frames=100)
    pseudo = muscle == PSEUDO_BASE   # CR5's first (only) combination
    assert set(frames[pseudo]) == set(range(30, 43))
    assert set(frames[muscle == 9]) == set(range(10, 19))
    # the wide smile is no neutral of the eyes: it is a neighbour's gesture there
    eye_frames, eye_muscle, _, _ = training_frames(labels, t.region("CR3"), t, n_frames=100)
    assert set(eye_frames[eye_muscle == -1]) & set(range(30, 43))


def test_without_the_combination_its_frames_are_no_neutral_of_its_crs():
    t = load_default_template()
    labels = combination_labels()
    assert labels.validate(100, t) == []
    frames, muscle, _, _ = training_frames(labels, t.region("CR5"), t, n_frames=100)
    assert not set(frames) & set(range(30, 43))   # neither a state nor neutral


def test_an_unknown_combination_gesture_is_named():
    labels = Labels(0, [Segment("smile+grin", "apex", 3, 5)])
    with pytest.raises(LabelError, match=r"segment 0 \(smile\+grin apex 3-5\): unknown gesture"):
        labels.check(10, load_default_template())


def test_calibration_script_includes_the_combination():
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"]}))
    gestures = ("smile",) + combination_gestures(t)
    assert gestures == ("smile", WIDE_SMILE)
    script = calibration_script(10, reps=2, gestures=gestures)
    wide = [p for p in script if p.gesture == WIDE_SMILE]
    assert wide[0].headline() == "Smile and pull your mouth corners sideways — 1 of 2"
    assert session_gestures(t)[-2:] == ("chin_crinkle", WIDE_SMILE)
    assert session_gestures(load_default_template()) == GESTURES
    labels = proposed_labels(script, 10_000)
    assert {s.gesture for s in labels.segments} == {"smile", WIDE_SMILE}
    assert labels.validate(10_000, t) == []


# ---- training on vectors ---------------------------------------------------------------------
def vector_data(seed=0):
    """Pixel vectors: a face plus each muscle's pattern times its intensity (a combination: both
    patterns), noise; three takes of each class."""
    rng = np.random.default_rng(seed)
    n_pix = 400
    face = rng.normal(0, 1, n_pix)
    pattern = {9: rng.normal(0, 1, n_pix), 11: rng.normal(0, 1, n_pix)}
    rows, labels, levels, takes = [], [], [], []
    for take in range(3):
        for label, muscles in ((9, [9]), (11, [11]), (PSEUDO_BASE, [9, 11])):
            for level in np.linspace(0.2, 1.0, 8):
                rows.append(face + level * sum(pattern[m] for m in muscles)
                            + rng.normal(0, 0.05, n_pix))
                labels.append(label), levels.append(level), takes.append(take)
        for _ in range(10):
            rows.append(face + rng.normal(0, 0.05, n_pix))
            labels.append(-1), levels.append(0.0), takes.append(take)
    return (np.array(rows, np.float32), np.array(labels), np.array(levels), np.array(takes),
            face, pattern)


def test_a_trained_pseudo_muscle_is_its_own_class():
    X, muscle, intensity, take, face, pattern = vector_data()
    model = train_region("CR5", X, muscle, intensity, take, "pca", combinations=(LEFT_WIDE,),
                         pixel_index=np.arange(X.shape[1]), from_face=False)
    both = face + 0.8 * (pattern[9] + pattern[11])
    label, level, _ = model.classify(both)
    assert label == PSEUDO_BASE and model.state_id(label) == LEFT_WIDE
    assert abs(level - 0.8) < 0.15
    assert model.classify(face + 0.8 * pattern[9])[0] == 9
    # stored and loaded with its combinations; an old file (no key) has none
    arrays = model.to_arrays()
    assert RegionModel.from_arrays(arrays).combinations == (LEFT_WIDE,)
    with pytest.raises(Exception, match="muscle ids outside"):
        RegionModel.from_arrays({k: v for k, v in arrays.items() if k != "combinations"})


def test_cross_validation_names_the_pseudo_muscle():
    from model.training import TrainingData, cross_validate
    X, muscle, intensity, take, *_ = vector_data()
    data = TrainingData("CR5", np.arange(len(X)), X, muscle.astype(np.int16),
                        intensity.astype(np.float32), take.astype(np.int16), np.arange(X.shape[1]),
                        combinations=(LEFT_WIDE,))
    report = cross_validate(data, "pca")
    assert report["states"] == ["neutral", "zygomatic_left", "risorius_left",
                                "zygomatic_left+risorius_left"]
    assert report["accuracy"] > 0.9


# ---- analysis results ------------------------------------------------------------------------
def pseudo_result() -> FrameResult:
    regions = {"CR5": RegionState(9, 0.6, 0.1, LEFT_WIDE), "CR3": RegionState(6, 0.3, 0.2)}
    return FrameResult(0, state_vector(regions.values()), "tracked", regions)


def test_the_state_vector_gets_every_component_muscle():
    r = pseudo_result()
    assert r.state.shape == (16,)
    assert r.state[9] == pytest.approx(0.6) and r.state[11] == pytest.approx(0.6)
    assert r.state[6] == pytest.approx(0.3) and np.count_nonzero(r.state) == 3
    assert r.regions["CR5"].name() == "zygomatic_left+risorius_left@0.60"
    assert r.regions["CR5"].muscles == (9, 11)


def test_combination_states_turn_model_labels_into_pseudo_muscles():
    class Model:
        combinations = (LEFT_WIDE,)
        state_id = RegionModel.state_id
    states = combination_states({"CR5": RegionState(PSEUDO_BASE, 0.5, 0.1),
                                 "CR6": RegionState(10, 0.4, 0.1)}, {"CR5": Model()})
    assert states["CR5"] == RegionState(9, 0.5, 0.1, LEFT_WIDE)
    assert states["CR6"] == RegionState(10, 0.4, 0.1)


def test_states_csv_names_the_pseudo_muscle_and_keeps_its_columns(tmp_path):
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"]}))
    path = tmp_path / "states.csv"
    write_states_csv(path, [pseudo_result()], t)
    header, row = path.read_text().splitlines()
    assert header.split(",")[:17] == ["frame", *(f"m{i}" for i in range(16))]
    cells = dict(zip(header.split(","), row.split(",")))
    assert cells["CR5_state"] == "zygomatic_left+risorius_left@0.60"
    assert cells["m9"] == cells["m11"] == "0.6000"
    frames, states = read_states_csv(path)
    assert states[0, 9] == states[0, 11] == pytest.approx(0.6)


def test_the_puppet_chain_keeps_the_combination():
    regions = [(r.name, r.muscles) for r in load_default_template().regions]
    out = PuppetChain(regions, {}).process(pseudo_result())
    assert out.regions["CR5"].combination == LEFT_WIDE
    assert out.state[9] == out.state[11] == pytest.approx(0.6)


# ---- characters and the compositor -----------------------------------------------------------
def colour(ch, region, rgb):
    _, _, w, h = ch.rects[region]
    img = np.zeros((h, w, 4), np.uint8)
    img[..., :3], img[..., 3] = rgb, 255
    return img


@pytest.fixture()
def character():
    t = Template.from_dict(template_with({"CR5": ["zygomatic_left+risorius_left"]}))
    ch = Character.new("pseudo", t, np.full((240, 320, 3), 128, np.uint8), levels=2)
    for k in (1, 2):
        ch.set_sample("CR5", 9, k, colour(ch, "CR5", (255, 0, 0)))
        ch.set_sample("CR5", 11, k, colour(ch, "CR5", (0, 255, 0)))
    ch.set_sample("CR5", LEFT_WIDE, 2, colour(ch, "CR5", (0, 0, 255)))
    return ch


def centre_of(ch, image, region):
    x, y, w, h = ch.rects[region]
    return tuple(int(v) for v in image[y + h // 2, x + w // 2, :3])


def test_the_character_grid_has_the_pseudo_muscle_states(character):
    assert ("CR5", LEFT_WIDE, 1) in character.states("CR5")
    assert len(character.states("CR5")) == 4 * 2   # three muscles and one combination
    assert character.fill_count("CR5") == (5, 8)


def test_compositor_uses_the_combination_sample(character):
    comp = Compositor(character)
    state = np.zeros(16, np.float32)
    state[[9, 11]] = 0.3   # level 1: the nearest filled level of the combination is 2
    assert centre_of(character, comp.composite(state), "CR5") == (0, 0, 255)
    assert comp.used_states(state) == [("CR5", LEFT_WIDE, 2)]


def test_compositor_falls_back_to_the_stronger_single_muscle(character):
    character.clear_sample("CR5", LEFT_WIDE, 2)
    comp = Compositor(character)
    state = np.zeros(16, np.float32)
    state[9], state[11] = 0.4, 0.9
    assert centre_of(character, comp.composite(state), "CR5") == (0, 255, 0)
    state[9], state[11] = 0.9, 0.4
    assert centre_of(character, comp.composite(state), "CR5") == (255, 0, 0)


def test_a_single_muscle_still_shows_its_own_sample(character):
    comp = Compositor(character)
    state = np.zeros(16, np.float32)
    state[11] = 0.9
    assert centre_of(character, comp.composite(state), "CR5") == (0, 255, 0)


def test_a_character_with_pseudo_samples_saves_and_loads(character, tmp_path):
    character.save(tmp_path / "pseudo")
    assert (tmp_path / "pseudo" / "samples" / "CR5_zygomatic_left-risorius_left_2.png").is_file()
    manifest = json.loads((tmp_path / "pseudo" / "character.json").read_text())
    assert manifest["template"]["regions"][5]["combinations"] == ["zygomatic_left+risorius_left"]
    loaded = Character.load(tmp_path / "pseudo")
    assert loaded.problems == []
    assert loaded.region("CR5").combinations == (LEFT_WIDE,)
    assert loaded.has_sample("CR5", LEFT_WIDE, 2)
    with pytest.raises(CharacterError, match="does not act in region 'CR6'"):
        loaded.set_sample("CR6", LEFT_WIDE, 1, colour(loaded, "CR6", (1, 2, 3)))


# ---- end to end on the synthetic actor -------------------------------------------------------
@pytest.fixture(scope="module")
def trained_with_combination():
    session = make_calibration_session(seed=0, reps=2, combinations=(WIDE_SMILE,))
    template = Template.from_dict(session.regions)
    labels = Labels.from_dict(session.labels)
    labels.check(len(session.frames), template)
    reference = detect_leds(session.frames[labels.neutral_frame])
    models = train_all(session.frames, template, labels,
                       PoseNormaliser(reference, template.frame_size, 3), "ica")
    return reference, template, models


def test_pseudo_muscle_is_recognised_on_combination_frames_and_reaches_the_compositor(
        trained_with_combination):
    reference, template, models = trained_with_combination
    assert template.region("CR5").combinations == (LEFT_WIDE,)
    assert models["CR5"].combinations == (LEFT_WIDE,)
    actor = SyntheticActor(0)
    truth = np.zeros((5, 16), np.float32)
    truth[1:, [9, 11]] = np.array([0.5, 0.7, 0.9, 1.0])[:, None]   # the left wide smile
    frames = np.stack([actor.render(s, rng=np.random.default_rng(i), noise_sigma=1.0)
                       for i, s in enumerate(truth)])
    results = Analyzer(reference, template, models).analyze_source(frames)
    assert results[0].regions["CR5"].muscle == -1
    for r, t in zip(results[1:], truth[1:]):
        assert r.regions["CR5"].combination == LEFT_WIDE
        assert r.state[9] == r.state[11] and abs(r.state[9] - t[9]) < 0.2
        assert r.regions["CR6"].muscle == -1
    ch = Character.new("c", template, np.full((240, 320, 3), 128, np.uint8), levels=2)
    for k in (1, 2):
        ch.set_sample("CR5", LEFT_WIDE, k, colour(ch, "CR5", (0, 0, 255)))
    comp = Compositor(ch)
    assert comp.used_states(results[-1].state) == [("CR5", LEFT_WIDE, 2)]
    assert not math.isnan(results[-1].regions["CR5"].distance)


# ---- a project ---------------------------------------------------------------------------------
def test_a_project_trains_saves_and_reopens_its_pseudo_muscles(tmp_path):
    from model.frames import write_video
    from model.project import Project
    ramp = np.concatenate([np.arange(1, 11) / 10, np.ones(5), np.arange(9, -1, -1) / 10])
    states = np.zeros((80, 16), np.float32)
    states[10:35, [9, 10]] = ramp[:, None]
    states[45:70, [9, 10, 11, 12]] = ramp[:, None]
    actor = SyntheticActor(seed=0)
    video = tmp_path / "calib.mp4"
    write_video(video, np.stack([actor.render(s) for s in states]), 25.0)
    segments = []
    for gesture, start in (("smile", 10), (WIDE_SMILE, 45)):
        for phase, a, b in (("positive", 0, 9), ("apex", 10, 14), ("negative", 15, 24)):
            segments.append({"gesture": gesture, "phase": phase, "start": start + a,
                             "end": start + b})
    regions = template_with({"CR5": ["zygomatic_left+risorius_left"],
                             "CR6": ["zygomatic_right+risorius_right"]})
    regions["regions"] = [r for r in regions["regions"] if r["name"] in ("CR5", "CR6")]
    project = Project.create(tmp_path / "p.coart", video, labels=Labels.from_dict(
        {"neutral_frame": 0, "segments": segments}), regions=Template.from_dict(regions))
    outcome = project.train("pca")
    assert outcome.failures == {}
    ch = Character.new("wide", project.template, np.full((240, 320, 3), 128, np.uint8), levels=2)
    ch.set_sample("CR5", LEFT_WIDE, 2, colour(ch, "CR5", (0, 0, 255)))
    project.add_character(ch)
    project.save()
    reopened = Project.open(tmp_path / "p.coart", lock=False)
    assert reopened.template.region("CR5").combinations == (LEFT_WIDE,)
    assert reopened.models["CR6"].combinations == (pseudo_id((10, 12)),)
    assert reopened.stale_regions() == {}
    assert reopened.character("wide").has_sample("CR5", LEFT_WIDE, 2)
    assert reopened.character("wide").region("CR5").combinations == (LEFT_WIDE,)
    frame = actor.render(states[57])
    result = reopened.analyzer().analyze_source(np.stack([actor.render(states[0]), frame]))[1]
    assert result.regions["CR5"].combination == LEFT_WIDE
    assert result.state[11] > 0 and result.state[12] > 0


def test_state_preview_and_contact_sheet_show_the_pseudo_muscle(character):
    from model.character_editing import state_preview
    from model.render import contact_sheet
    preview = state_preview(character, ("CR5", LEFT_WIDE, 2))
    assert centre_of(character, preview, "CR5") == (0, 0, 255)
    sheet = contact_sheet(character, scale=0.25)
    # the neutral row, three muscles and a combination for CR5, three for each other CR
    rows = 1 + sum(len(r.slots) for r in character.regions)
    assert sheet.shape[0] == rows * round(240 * 0.25)
