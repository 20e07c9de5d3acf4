"""Swap sets (issue 16 §1, Character Animator's swap sets), model level: the character's
alternative sample sets per CR, stored in the project; the compositor showing a set with the
base samples under it; swap triggers, held and latched; a take with a swap trigger replaying
and rendering exactly as performed."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from model.analysis import FrameResult, RegionState
from model.behaviours import Trigger, Triggers, swaps_for_keys
from model.character import Character, SwapSet
from model.compositor import Compositor
from model.errors import CharacterError, CoartError
from model.labels import Labels
from model.project import Project
from model.puppet import PuppetChain, check_puppet_settings, take_swaps
from model.regions import Template, load_default_template
from model.takes import TakeRecorder, add_take, load_take
from tests.project_helpers import LABELS, write_tiny_session

W, H = 320, 240
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def template():
    return load_default_template()


def palpebral_regions(template) -> tuple[str, ...]:
    return tuple(r.name for r in template.regions if set(r.muscles) & {6, 7})


def fill(ch, region, value):
    _, _, w, h = ch.rects[region]
    return np.full((h, w, 4), (value, value, value, 255), np.uint8)


def painted(template) -> Character:
    """Every state of every CR painted grey 150; a swap set "surprised" over the palpebral CRs
    filling the palpebral_left level 4 only (white)."""
    ch = Character.new("eyes", template, np.full((H, W, 3), 100, np.uint8))
    for region, muscle, level in ch.states():
        ch.set_sample(region, muscle, level, fill(ch, region, 150))
    eyes = palpebral_regions(template)
    ch.add_swap_set("surprised", eyes)
    region = next(r for r in eyes if 6 in ch.region(r).muscles)
    ch.set_swap_sample("surprised", region, 6, ch.levels, fill(ch, region, 255))
    return ch


def state(**by_muscle) -> np.ndarray:
    s = np.zeros(16, np.float32)
    for k, v in by_muscle.items():
        s[int(k[1:])] = v
    return s


# ---- the character ---------------------------------------------------------------------------

def test_swap_set_edits_are_validated_with_one_clear_message(template):
    ch = painted(template)
    region = palpebral_regions(template)[0]
    with pytest.raises(CharacterError, match="already has a swap set 'surprised'"):
        ch.add_swap_set("surprised", [region])
    with pytest.raises(CharacterError, match="must cover one or more distinct CRs"):
        ch.add_swap_set("angry", ["CR99"])
    with pytest.raises(CharacterError, match="must cover one or more distinct CRs"):
        ch.add_swap_set("angry", [])
    with pytest.raises(CharacterError, match="swap set name"):
        ch.add_swap_set("../evil", [region])
    with pytest.raises(CharacterError, match="no swap set 'nope'"):
        ch.set_swap_sample("nope", region, 6, 1, fill(ch, region, 1))
    other = next(r.name for r in ch.regions if r.name not in ch.swap_set("surprised").regions)
    muscle = ch.region(other).muscles[0]
    with pytest.raises(CharacterError, match=f"does not cover region '{other}'"):
        ch.set_swap_sample("surprised", other, muscle, 1, fill(ch, other, 1))
    with pytest.raises(CharacterError, match="size"):
        ch.set_swap_sample("surprised", region, ch.region(region).muscles[0], 1,
                           np.zeros((3, 3, 4), np.uint8))
    assert issubclass(CharacterError, CoartError)


def test_rename_remove_insert_and_fallback_to_the_base_samples(template):
    ch = painted(template)
    region = next(r for r in palpebral_regions(template) if 6 in ch.region(r).muscles)
    top, low = (region, 6, ch.levels), (region, 6, 1)
    assert ch.sample_of(top, "surprised")[0, 0, 0] == 255     # the set's own
    assert ch.sample_of(low, "surprised")[0, 0, 0] == 150     # not filled: the base
    assert ch.sample_of(top, None)[0, 0, 0] == 150
    revision = ch.revision
    ch.rename_swap_set("surprised", "wide")
    assert list(ch.swap_sets) == ["wide"] and ch.revision > revision
    removed = ch.remove_swap_set("wide")
    assert isinstance(removed, SwapSet) and not ch.swap_sets
    ch.insert_swap_set(removed)
    assert ch.sample_of(top, "wide")[0, 0, 0] == 255
    assert ch.clear_swap_sample("wide", *top) is not None
    assert ch.sample_of(top, "wide")[0, 0, 0] == 150


def test_the_swap_view_edits_the_set_as_a_character(template):
    ch = painted(template)
    view = ch.swap_view("surprised")
    assert view is ch.swap_view("surprised")
    assert [r.name for r in view.regions] == list(palpebral_regions(template))
    assert all(s[0] in palpebral_regions(template) for s in view.states())
    region, muscle = view.regions[0].name, view.regions[0].muscles[0]
    view.set_sample(region, muscle, 2, fill(ch, region, 7))
    assert ch.swap_set("surprised").samples[(region, muscle, 2)][0, 0, 0] == 7
    assert (region, muscle, 2) not in ch.samples or ch.samples[(region, muscle, 2)][0, 0, 0] == 150
    assert view.neutral is ch.neutral and view.rects is ch.rects


def test_moving_a_rect_fits_the_swap_samples_and_duplicate_copies_the_sets(template):
    ch = painted(template)
    region = next(r for r in palpebral_regions(template) if 6 in ch.region(r).muscles)
    x, y, w, h = ch.rects[region]
    ch.set_rect(region, (x, y, w - 2, h - 1))
    assert ch.swap_set("surprised").samples[(region, 6, ch.levels)].shape[:2] == (h - 1, w - 2)
    copy = ch.duplicate("copy")
    assert list(copy.swap_sets) == ["surprised"]
    assert copy.swap_set("surprised").samples.keys() == ch.swap_set("surprised").samples.keys()
    assert copy.swap_set("surprised") is not ch.swap_set("surprised")


def test_a_standalone_folder_round_trips_the_swap_sets_and_old_manifests_are_unchanged(template, tmp_path):
    ch = painted(template)
    ch.save(tmp_path / "eyes")
    manifest = json.loads((tmp_path / "eyes" / "character.json").read_text())
    region = next(r for r in palpebral_regions(template) if 6 in ch.region(r).muscles)
    assert manifest["swap_sets"]["surprised"]["regions"] == list(palpebral_regions(template))
    rel = manifest["swap_sets"]["surprised"]["samples"][region]["palpebral_left"][str(ch.levels)]
    assert rel == f"swaps/surprised/{region}_palpebral_left_{ch.levels}.png"
    assert (tmp_path / "eyes" / rel).is_file()
    again = Character.load(tmp_path / "eyes")
    assert not again.problems and again.revision == 0
    assert np.array_equal(again.swap_set("surprised").samples[(region, 6, ch.levels)],
                          ch.swap_set("surprised").samples[(region, 6, ch.levels)])
    # a removed set's files go with the next save
    ch.remove_swap_set("surprised")
    ch.save()
    assert not (tmp_path / "eyes" / "swaps" / "surprised").exists()
    assert "swap_sets" not in json.loads((tmp_path / "eyes" / "character.json").read_text())
    # a character without swap sets has exactly the old manifest keys
    plain = Character.new("plain", template, np.full((H, W, 3), 100, np.uint8))
    assert set(plain.manifest()) == {"format", "format_version", "name", "template", "levels",
                                     "neutral", "rects", "samples"}


def test_a_malformed_swap_set_list_is_one_clear_error(template, tmp_path):
    ch = painted(template)
    ch.save(tmp_path / "eyes")
    path = tmp_path / "eyes" / "character.json"
    manifest = json.loads(path.read_text())
    manifest["swap_sets"] = {"bad": {"regions": "CR3"}}
    path.write_text(json.dumps(manifest))
    with pytest.raises(CharacterError, match="swap set 'bad' needs a list of regions"):
        Character.load(tmp_path / "eyes")
    manifest["swap_sets"] = {"bad": {"regions": ["CR99"]}}
    path.write_text(json.dumps(manifest))
    with pytest.raises(CharacterError, match="character.json.*must cover"):
        Character.load(tmp_path / "eyes")


# ---- in the project ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def project_path(tmp_path_factory) -> Path:
    video, regions = write_tiny_session(tmp_path_factory.mktemp("session"))
    path = tmp_path_factory.mktemp("base") / "p.coart"
    project = Project.create(path, video, labels=Labels.from_dict(LABELS),
                             regions=Template.from_dict(regions))
    project.save()
    return path


@pytest.fixture
def path(project_path, tmp_path) -> Path:
    target = tmp_path / "p.coart"
    shutil.copytree(project_path, target)
    return target


def test_swap_sets_round_trip_through_project_save_and_open(path):
    project = Project.open(path)
    ch = painted(project.template)
    project.add_character(ch)
    project.save()
    again = Project.open(path, strict=True).character("eyes")
    assert list(again.swap_sets) == ["surprised"] and not again.problems
    a, b = again.swap_set("surprised"), ch.swap_set("surprised")
    assert a.regions == b.regions and a.samples.keys() == b.samples.keys()
    assert all(np.array_equal(a.samples[s], b.samples[s]) for s in a.samples)
    # the folder's derived character.json names the stored (content-addressed) files
    folder = path / "characters" / "eyes"
    manifest = json.loads((folder / "character.json").read_text())
    for by_muscle in manifest["swap_sets"]["surprised"]["samples"].values():
        for by_level in by_muscle.values():
            for rel in by_level.values():
                assert (folder / rel).is_file()
    assert Character.load(folder).swap_set("surprised").samples.keys() == b.samples.keys()
    # an edit of one swap sample saves; a reopened project sees it
    project = Project.open(path)
    eyes = project.character("eyes")
    state = next(iter(eyes.swap_set("surprised").samples))
    eyes.set_swap_sample("surprised", *state, fill(eyes, state[0], 9))
    assert project.character_unsaved("eyes")
    project.save()
    assert Project.open(path).character("eyes").swap_set("surprised").samples[state][0, 0, 0] == 9


def test_an_old_character_without_swap_sets_loads_unchanged(path):
    project = Project.open(path)
    ch = Character.new("old", project.template, np.full((H, W, 3), 100, np.uint8))
    region, muscle, level = ch.states()[0]
    ch.set_sample(region, muscle, level, fill(ch, region, 150))
    project.add_character(ch)
    project.save()
    again = Project.open(path, strict=True).character("old")
    assert again.swap_sets == {} and not again.problems
    assert set(again.manifest()) == set(ch.manifest()) and "swap_sets" not in again.manifest()
    folder_manifest = json.loads((path / "characters" / "old" / "character.json").read_text())
    assert "swap_sets" not in folder_manifest


# ---- the compositor --------------------------------------------------------------------------

def test_a_swap_set_changes_exactly_its_crs_and_falls_back_to_the_base(template):
    ch = painted(template)
    comp = Compositor(ch)
    eye = next(r for r in palpebral_regions(template) if 6 in ch.region(r).muscles)
    # the eye closed fully (level L, filled by the set) and a smile elsewhere
    other = next(r for r in ch.regions if r.name not in palpebral_regions(template))
    s = state(m6=1.0)
    s[other.muscles[0]] = 1.0
    base = comp.composite(s)
    comp.set_swap(eye, "surprised")
    swapped = comp.composite(s)
    changed = np.any(base != swapped, axis=2)
    x, y, w, h = ch.rects[eye]
    inside = np.zeros_like(changed)
    inside[y:y + h, x:x + w] = True
    assert changed.any() and not changed[~inside].any()
    assert swapped[y + h // 2, x + w // 2, 0] == 255
    # a level the set does not fill shows the base sample
    low = state(m6=0.1)
    np.testing.assert_array_equal(comp.composite(low), Compositor(ch).composite(low))
    comp.set_swap(eye, None)
    np.testing.assert_array_equal(comp.composite(s), base)
    # per frame: CR "" = all of the set's CRs; an unknown set is ignored (another character)
    np.testing.assert_array_equal(comp.composite(s, swaps=[("", "surprised")]), swapped)
    np.testing.assert_array_equal(comp.composite(s, swaps=[("", "nope")]), base)
    assert comp.used_states(s, swaps={eye: "surprised"}) == comp.used_states(s)


def test_edits_of_a_swap_set_show_on_the_next_frame(template):
    ch = painted(template)
    comp = Compositor(ch)
    eye = next(r for r in palpebral_regions(template) if 6 in ch.region(r).muscles)
    x, y, w, h = ch.rects[eye]
    comp.set_swap(eye, "surprised")
    ch.set_swap_sample("surprised", eye, 6, 1, fill(ch, eye, 30))
    assert comp.composite(state(m6=0.1))[y + h // 2, x + w // 2, 0] == 30


# ---- triggers ----------------------------------------------------------------------------

REGIONS = [("CR3", (4, 6)), ("CR5", (9, 11, 13))]


def frame(i):
    regions = {"CR3": RegionState(-1, 0.0, 0.1), "CR5": RegionState(9, 0.5, 0.1)}
    s = np.zeros(16, np.float32)
    s[9] = 0.5
    return FrameResult(i, s, "tracked", regions)


def test_a_swap_trigger_serialises_and_old_trigger_dicts_still_load():
    t = Trigger("S", "", -1, 0.0, "latch", swap="surprised")
    assert Trigger.from_dict(t.to_dict()) == t
    old = {"key": "b", "region": "CR3", "muscle": "palpebral_left", "intensity": 1.0, "mode": "hold"}
    assert Trigger.from_dict(old).swap is None and "swap" not in Trigger.from_dict(old).to_dict()
    with pytest.raises(CoartError, match="swap set name"):
        Trigger.from_dict({"key": "S", "region": "", "swap": "a/b"})
    check_puppet_settings({"triggers": [t.to_dict(), old]})


def test_a_swap_trigger_held_or_latched_shows_the_set_and_leaves_the_state():
    triggers = Triggers([Trigger("H", "CR3", -1, 0.0, "hold", swap="surprised"),
                         Trigger("L", "", -1, 0.0, "latch", swap="angry")])
    states = {"CR3": (6, 0.4), "CR5": (-1, 0.0)}
    assert triggers.swaps() == []
    triggers.press("H")
    assert triggers.swaps() == [("CR3", "surprised")] and triggers.apply(states) == states
    triggers.release("H")
    assert triggers.swaps() == []
    triggers.press("L"); triggers.release("L")
    assert triggers.swaps() == [("", "angry")]
    triggers.press("L")
    assert triggers.swaps() == []
    chain = PuppetChain(REGIONS, {"triggers": [Trigger("H", "CR3", -1, 0.0, "hold",
                                                       swap="surprised").to_dict()]})
    chain.triggers.press("H")
    out = chain.process(frame(0))
    np.testing.assert_array_equal(out.state, frame(0).state)       # the state is untouched
    assert chain.swaps() == [("CR3", "surprised")]


def test_a_take_with_a_swap_trigger_replays_and_renders_identically(path, tmp_path):
    """Record a performance through the chain with a latched swap trigger, as the Perform page
    does (keys per frame in the take), then find the swaps again from the take alone: the
    composites of the replay equal the live ones frame by frame, and the render of the take
    (the export path) writes those same frames."""
    from model.take_export import export_take
    project = Project.open(path)
    ch = painted(project.template)
    project.add_character(ch)
    eye = next(r for r in palpebral_regions(project.template) if 6 in ch.region(r).muscles)
    settings = {"triggers": [Trigger("S", "", -1, 0.0, "latch", swap="surprised").to_dict()]}
    project.set_setting("puppet", settings)
    regions = [(r.name, tuple(r.muscles)) for r in project.template.regions]
    chain = PuppetChain(regions, settings)
    comp = Compositor(ch)
    recorder = TakeRecorder([n for n, _ in regions], 30.0, keep_frames=False)
    live = []
    for i in range(12):
        if i in (3, 8):
            chain.triggers.press("S"); chain.triggers.release("S")
        s = np.zeros(16, np.float32)
        s[6] = 1.0
        result = chain.process(FrameResult(i, s, "tracked",
                                           {n: RegionState(6 if 6 in m else -1, 1.0 if 6 in m else 0.0, 0.1)
                                            for n, m in regions}))
        live.append(comp.composite(result.state, swaps=chain.swaps()))
        recorder.append(result.state, [result.regions[n].muscle for n, _ in regions], "tracked",
                        None, tuple(t.key for t in chain.triggers.active()))
    info = add_take(project, recorder.take("swap_take"))
    project.save()
    take = load_take(Project.open(path), info.id)
    swaps = take_swaps(take, settings)
    assert [bool(s) for s in swaps] == [3 <= i < 8 for i in range(12)]
    replay = Compositor(ch)
    for i in range(len(take)):
        np.testing.assert_array_equal(replay.composite(take.states[i], swaps=swaps[i]), live[i])
    x, y, w, h = ch.rects[eye]
    assert live[5][y + h // 2, x + w // 2, 0] == 255 and live[1][y + h // 2, x + w // 2, 0] == 150
    out = tmp_path / "frames"
    export_take(project, take, ch, "png", out)
    from model.character import read_png_rgba
    written = sorted(out.glob("*.png"))
    assert len(written) == 12
    for i, f in enumerate(written):
        np.testing.assert_array_equal(read_png_rgba(f)[..., :3], live[i][..., :3])
    assert swaps_for_keys([Trigger("S", "", -1, 0.0, "latch", swap="surprised")], ()) == []
    # the command line renders the take the same way (its states, the swaps from its keys)
    project.save()
    cli_out = tmp_path / "cli_frames"
    run = subprocess.run([sys.executable, "-m", "app.cli", "render", str(path), "--character",
                          "eyes", "--take", "swap_take", "--out", str(cli_out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    written = sorted(cli_out.glob("*.png"))
    assert len(written) == 12
    for i, f in enumerate(written):
        np.testing.assert_array_equal(read_png_rgba(f)[..., :3], live[i][..., :3])
    run = subprocess.run([sys.executable, "-m", "app.cli", "render", str(path), "--character",
                          "eyes", "--take", "nope", "--out", str(tmp_path / "x")],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "no take 'nope' (takes: swap_take)" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
