"""A recovery copy holds the characters being painted, not only what was last saved: an artist's
unsaved strokes survive a crash."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from app.pages.character_commands import library_for
from model import recovery
from model.character import Character, load_character
from model.labels import Labels
from model.project import Project
from model.regions import Template
from tests.project_helpers import LABELS, write_tiny_session
from tests.storage_helpers import snapshot


@pytest.fixture
def project(tmp_path, monkeypatch) -> Project:
    monkeypatch.setenv("COART_DATA_DIR", str(tmp_path / "data"))
    video, regions = write_tiny_session(tmp_path)
    return Project.create(tmp_path / "anna.coart", video, labels=Labels.from_dict(LABELS),
                          regions=Template.from_dict(regions))


def _painted_character(project: Project, name: str, value: int) -> Character:
    neutral = np.full((240, 320, 3), 200, np.uint8)
    character = Character.new(name, project.template, neutral)
    region = project.template.regions[0]
    x, y, w, h = character.rects[region.name]
    character.set_sample(region.name, region.muscles[0], 2, np.full((h, w, 4), value, np.uint8))
    return character


def test_unsaved_character_edits_are_in_the_recovery_copy_and_not_in_the_project(project):
    library = library_for(project)
    library.add(_painted_character(project, "bob", 77))
    project.mark_dirty()
    before = snapshot(project.path)

    copy = recovery.write_recovery(project)

    assert snapshot(project.path) == before, "autosave must not touch the project"
    recovered = load_character(copy / "characters" / "bob")
    region = project.template.regions[0]
    assert (recovered.samples[(region.name, region.muscles[0], 2)] == 77).all()
    assert library.get("bob").path is None, "the copy must not become the character's folder"


def test_a_renamed_character_is_renamed_in_the_recovery_copy(project):
    library = library_for(project)
    library.add(_painted_character(project, "bob", 10))
    project.save()
    library.rename("bob", "robert")

    copy = recovery.write_recovery(project)

    assert (copy / "characters" / "robert" / "character.json").is_file()
    assert not (copy / "characters" / "bob").exists()
    assert (project.path / "characters" / "bob").is_dir(), "the saved folder stays until a save"
    shutil.rmtree(copy)


def test_recovering_brings_back_the_unsaved_character(project):
    library_for(project).add(_painted_character(project, "bob", 55))
    recovery.write_recovery(project)
    found = recovery.find_recovery(project.path)
    recovered = recovery.load_recovery(found)
    assert recovered.character_names() == ["bob"] and recovered.dirty
    recovered.save()                               # based on the project as it was: allowed
    again = Project.open(project.path)
    region = project.template.regions[0]
    assert (again.character("bob").samples[(region.name, region.muscles[0], 2)] == 55).all()
