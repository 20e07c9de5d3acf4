"""Characters are a sub-document of the project: saved in its transaction (all or nothing),
Krita-friendly on disk, migrated from the older plain-folder layout, never overwritten silently."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from model import storage
from model.character import MAX_LEVELS, Character, png_bytes
from model.errors import CharacterError, ProjectSaveError
from model.labels import Labels
from model.project import Project
from model.regions import Template
from tests.project_helpers import LABELS, write_tiny_session
from tests.storage_helpers import snapshot

ROOT = Path(__file__).resolve().parent.parent
MOUTH = ("CR5", "CR6")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    return write_tiny_session(tmp_path_factory.mktemp("session"))


@pytest.fixture(scope="module")
def base(session, tmp_path_factory) -> Path:
    video, regions = session
    template = Template.from_dict(regions)
    template.regions = [template.region(n) for n in MOUTH]
    path = tmp_path_factory.mktemp("base") / "p.coart"
    project = Project.create(path, video, labels=Labels.from_dict(LABELS), regions=template)
    project.train(method="pca")
    project.save()
    return path


@pytest.fixture
def path(base, tmp_path) -> Path:
    target = tmp_path / "p.coart"
    shutil.copytree(base, target)
    return target


def painted(project: Project, name: str, value: int, n_samples: int = 8) -> Character:
    character = Character.new(name, project.template, np.full((240, 320, 3), 200, np.uint8))
    states = character.states()[:n_samples]
    for k, (region, muscle, level) in enumerate(states):
        _, _, w, h = character.rects[region]
        character.set_sample(region, muscle, level, np.full((h, w, 4), (value + k) % 256, np.uint8))
    return character


def same_pixels(a: Character, b: Character) -> bool:
    return (np.array_equal(a.neutral, b.neutral) and set(a.samples) == set(b.samples)
            and all(np.array_equal(a.samples[s], b.samples[s]) for s in a.samples))


def test_characters_are_saved_with_the_project_and_reopen_identical(path):
    project = Project.open(path)
    bob = painted(project, "bob", 40)
    project.add_character(bob)
    assert project.dirty
    project.save()
    assert not project.dirty
    again = Project.open(path, strict=True)
    assert again.character_names() == ["bob"] and same_pixels(again.character("bob"), bob)


def test_on_disk_a_character_folder_opens_on_its_own_and_the_pngs_are_findable(path):
    project = Project.open(path)
    project.add_character(painted(project, "pip 2", 10))
    project.save()
    folder = path / "characters" / "pip_2"           # the name made file-safe
    pngs = sorted(p.name for p in (folder / "samples").glob("*.png"))
    import re
    assert len(pngs) == 8 and all(re.fullmatch(r"CR[56]_[a-z_]+_[1-4]\.[0-9a-f]{16}\.png", p)
                                  for p in pngs), pngs
    standalone = Character.load(folder)
    assert same_pixels(standalone, project.character("pip 2"))


def test_a_failed_save_leaves_every_character_file_as_it_was(path, monkeypatch):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1, n_samples=20))
    project.save()
    before = snapshot(path)
    bob = project.character("bob")
    for region, muscle, level in list(bob.samples)[:20]:
        _, _, w, h = bob.rects[region]
        bob.set_sample(region, muscle, level, np.full((h, w, 4), 250, np.uint8))
    written = []
    original = storage._os_write

    def failing_write(fd, data):
        written.append(len(data))
        if len(written) > 12:                      # the 13th file write fails: disk full
            raise OSError(28, "No space left on device")
        return original(fd, data)
    monkeypatch.setattr(storage, "_os_write", failing_write)
    with pytest.raises(ProjectSaveError, match="disk is full"):
        project.save()
    assert snapshot(path) == before
    assert project.dirty
    monkeypatch.undo()
    reopened = Project.open(path, strict=True).character("bob")
    assert all((img != 250).all() for img in reopened.samples.values())


def test_removing_and_renaming_are_one_save_each_and_tidy_the_folders(path):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1))
    project.save()
    project.rename_character("bob", "robert")
    project.save()
    assert (path / "characters" / "robert" / "character.json").is_file()
    assert not (path / "characters" / "bob" / "character.json").exists()
    project.remove_character("robert")
    project.save()
    assert Project.open(path).character_names() == []


def test_a_png_painted_over_outside_the_studio_is_kept_as_the_new_drawing(path):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1))
    project.save()
    sample = sorted((path / "characters" / "bob" / "samples").glob("*.png"))[0]
    img = np.asarray(Image.open(sample).convert("RGBA")).copy()
    img[...] = 123
    Image.fromarray(img, "RGBA").save(sample)         # Krita saves over the file in place
    reopened = Project.open(path, strict=True)        # not a "damaged" problem
    assert reopened.notes and "changed outside" in reopened.notes[0]
    bob = reopened.character("bob")
    assert any((s == 123).all() for s in bob.samples.values())
    reopened.save()
    again = Project.open(path, strict=True)
    assert any((s == 123).all() for s in again.character("bob").samples.values())


def test_a_character_file_that_is_garbage_is_reported_and_the_rest_loads(path):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1))
    project.save()
    sample = sorted((path / "characters" / "bob" / "samples").glob("*.png"))[0]
    sample.write_bytes(b"\x89PNG garbage")
    reopened = Project.open(path)
    assert any(str(sample) in p for p in reopened.problems)
    assert len(reopened.character("bob").samples) == 7


def test_an_old_project_with_plain_character_folders_opens_and_migrates(path):
    project = Project.open(path)
    legacy = painted(project, "anna", 5)
    legacy.save(path / "characters" / "anna")          # the older layout: a plain folder
    manifest = json.loads((path / "project.json").read_text())
    del manifest["document"]["characters"]             # written before characters were in it
    (path / "project.json").write_text(json.dumps(manifest))
    old = Project.open(path, strict=True)
    assert old.character_names() == ["anna"] and same_pixels(old.character("anna"), legacy)
    old.mark_dirty()
    old.save()
    migrated = Project.open(path, strict=True)
    assert same_pixels(migrated.character("anna"), legacy)
    assert "characters" in json.loads((path / "project.json").read_text())["document"]
    assert not (path / "characters" / "anna" / "neutral.png").exists()  # plain copy replaced


def test_a_bundled_character_is_copied_in_and_its_folder_never_written(path):
    from model.character import BUNDLED_DIR
    before = snapshot(BUNDLED_DIR / "pip")
    project = Project.open(path)
    pip = Character.load(BUNDLED_DIR / "pip")
    project.add_character(pip)
    region, muscle, level = pip.states()[0]
    _, _, w, h = pip.rects[region]
    pip.set_sample(region, muscle, level, np.zeros((h, w, 4), np.uint8))
    project.save()
    assert snapshot(BUNDLED_DIR / "pip") == before and pip.path is None


def test_adding_a_character_of_a_taken_name_is_refused_unless_replacing(path):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1))
    with pytest.raises(CharacterError, match="already has a character 'bob'"):
        project.add_character(painted(project, "bob", 2))
    old = project.add_character(painted(project, "bob", 3), replace=True)
    assert old is not None and (next(iter(old.samples.values())) == 1).all()


def run_cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_cli_populate_refuses_to_overwrite_a_painted_character_without_force(path):
    project = Project.open(path)
    project.add_character(painted(project, "pip", 9))
    project.save()
    before = snapshot(path / "characters")
    refused = run_cli("populate", path, "--character", "pip")
    assert refused.returncode == 2 and refused.stderr.count("\n") == 1
    assert "already has a character 'pip'" in refused.stderr and "--force" in refused.stderr
    assert snapshot(path / "characters") == before
    forced = run_cli("populate", path, "--character", "pip", "--force")
    assert forced.returncode == 0, forced.stderr
    replaced = Project.open(path, strict=True).character("pip")
    assert replaced.size == (320, 240) and not (replaced.neutral[..., :3] == 200).all()


def test_a_huge_levels_count_is_one_clear_error_not_a_hang(tmp_path):
    folder = tmp_path / "ch"
    folder.mkdir()
    Image.new("RGB", (32, 24)).save(folder / "neutral.png")
    (folder / "character.json").write_text(json.dumps({
        "format": "coart-character", "format_version": 1, "name": "x",
        "template": {"regions": [{"name": "CR5", "muscles": [9]}]}, "levels": 1_000_000_000,
        "neutral": "neutral.png", "rects": {"CR5": [0, 0, 4, 4]}, "samples": {}}))
    with pytest.raises(CharacterError, match=f"levels must be a whole number 1..{MAX_LEVELS}"):
        Character.load(folder)


def test_a_decompression_bomb_sample_is_refused_before_it_is_decoded(tmp_path, path):
    project = Project.open(path)
    ch = painted(project, "bob", 1, n_samples=1)
    ch.save(tmp_path / "bob")
    sample = next((tmp_path / "bob" / "samples").glob("*.png"))
    bomb = Image.new("1", (20000, 20000))             # 400 Mpixel, a few kB compressed
    bomb.save(sample, optimize=True)
    loaded = Character.load(tmp_path / "bob")
    assert not loaded.samples and "too large" in loaded.problems[0]
    shutil.copy(sample, tmp_path / "bob" / "neutral.png")
    with pytest.raises(CharacterError, match="too large"):
        Character.load(tmp_path / "bob")


def test_png_bytes_round_trip_is_exact():
    rgba = np.random.default_rng(0).integers(0, 256, (7, 9, 4), dtype=np.uint8)
    from io import BytesIO
    back = np.asarray(Image.open(BytesIO(png_bytes(rgba))).convert("RGBA"))
    assert np.array_equal(back, rgba)


# ---- a save failing after k bytes, with characters and takes -------------------------------

def _fault_trials(base_path: Path, work: Path, n_examples: int) -> int:
    from hypothesis import given, settings, strategies as st

    from model.fileio import npz_bytes
    from tests.test_storage_faults import DiskFullAfter

    folder = work / "f.coart"
    shutil.copytree(base_path, folder)
    project = Project.open(folder)
    project.add_character(painted(project, "bob", 1, n_samples=12))
    project.put_asset("takes/t.npz", npz_bytes({"x": np.arange(1000)}))
    project.save()
    template = work / "template.coart"
    shutil.copytree(folder, template)

    def edit(p: Project) -> None:
        bob = p.character("bob")
        for region, muscle, level in list(bob.samples):
            _, _, w, h = bob.rects[region]
            bob.set_sample(region, muscle, level, np.full((h, w, 4), 222, np.uint8))
        p.put_asset("takes/t.npz", npz_bytes({"x": np.arange(1000) * 2}))
    counter = DiskFullAfter(1 << 60)
    probe = Project.open(folder)
    edit(probe)
    mp = pytest.MonkeyPatch()
    mp.setattr(storage, "_os_write", counter)
    try:
        probe.save(work / "probe.coart")
    finally:
        mp.undo()
    budget = counter.written
    trials = set()

    @settings(max_examples=n_examples, deadline=None, database=None)
    @given(k=st.integers(min_value=0, max_value=budget - 1))
    def check(k):
        shutil.rmtree(folder)
        shutil.copytree(template, folder)
        before = snapshot(folder)
        p = Project.open(folder)
        edit(p)
        mp = pytest.MonkeyPatch()
        mp.setattr(storage, "_os_write", DiskFullAfter(k))
        try:
            try:
                p.save()
            except ProjectSaveError as err:
                assert "disk is full" in str(err) and "\n" not in str(err)
                assert snapshot(folder) == before
                return
        finally:
            mp.undo()
        trials.add(k)        # the budget ran out after the commit: the new save is whole
        again = Project.open(folder, strict=True)
        assert all((img == 222).all() for img in again.character("bob").samples.values())

    check()
    return len(trials)


def test_a_save_of_characters_and_takes_failing_after_k_bytes_keeps_the_old_project(path, tmp_path):
    _fault_trials(path, tmp_path, 20)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_a_thousand_saves_of_characters_and_takes_failing_after_k_bytes(path, tmp_path):
    _fault_trials(path, tmp_path, 1000)


def test_a_png_painted_over_while_the_studio_has_the_project_open_is_saved(path):
    project = Project.open(path)
    project.add_character(painted(project, "bob", 1))
    project.save()
    studio = Project.open(path)                      # bob not decoded yet
    sample = sorted((path / "characters" / "bob" / "samples").glob("*.png"))[0]
    img = np.asarray(Image.open(sample).convert("RGBA")).copy()
    img[...] = 77
    Image.fromarray(img, "RGBA").save(sample)         # painted in Krita meanwhile
    studio.extra["note"] = "edited"
    studio.mark_dirty()
    studio.save()
    again = Project.open(path, strict=True)
    assert not again.notes
    assert any((s == 77).all() for s in again.character("bob").samples.values())


def test_golden_old_project_with_a_plain_character_folder_opens_and_migrates(tmp_path):
    fixtures = Path(__file__).parent / "fixtures"
    folder = tmp_path / "old.coart"
    shutil.copytree(fixtures / "project_format_1.coart", folder)
    shutil.copytree(fixtures / "character_format_1", folder / "characters")
    old = Project.open(folder, strict=True)
    anna = old.character("anna")
    assert old.character_names() == ["anna"] and len(anna.samples) == 3 and not anna.problems
    old.mark_dirty()
    old.save()
    migrated = Project.open(folder, strict=True)
    assert same_pixels(migrated.character("anna"), anna)
    assert Character.load(folder / "characters" / "anna").samples.keys() == anna.samples.keys()
