"""Links are never followed (save, load, clean-up); damaged assets are repaired by a save;
`coart new` is all-or-nothing."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from model import storage
from model.character import Character
from model.errors import ProjectLoadError, ProjectSaveError
from model.labels import Labels
from model.project import Project
from tests.project_helpers import LABELS, MOUTH, mouth_session  # noqa: F401  (fixture "session")
from tests.storage_helpers import snapshot

ROOT = Path(__file__).resolve().parent.parent




@pytest.fixture(scope="module")
def base(session, tmp_path_factory) -> Path:
    video, template, _ = session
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


def cli(*args, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


def _outside_folder(tmp_path: Path) -> Path:
    outside = tmp_path / "outside"
    (outside / "deep").mkdir(parents=True)
    (outside / "keep.png").write_bytes(b"the artist's file")
    (outside / "deep" / "also.npz").write_bytes(b"another")
    return outside


@pytest.mark.parametrize("sub", ["takes", "media", "models", "backups", "characters"])
def test_a_symlinked_asset_folder_is_refused_and_nothing_outside_is_touched(path, tmp_path, sub):
    outside = _outside_folder(tmp_path)
    before = snapshot(outside)
    target = path / sub
    if target.exists():
        for child in target.iterdir():
            shutil.move(str(child), outside / child.name)
        target.rmdir()
        before = snapshot(outside)
    target.symlink_to(outside, target_is_directory=True)
    project = Project.open(path)
    project.mark_dirty()
    project.extra["touch"] = 1
    with pytest.raises(ProjectSaveError) as info:
        project.save()
    assert "symbolic link" in str(info.value) and "\n" not in str(info.value)
    assert snapshot(outside) == before


def test_populate_into_a_character_whose_samples_folder_is_a_link_deletes_nothing(path, tmp_path):
    project = Project.open(path)
    project.add_character(Character.new("pip", project.template,
                                        np.full((240, 320, 3), 9, np.uint8)))
    project.save()
    outside = _outside_folder(tmp_path)
    before = snapshot(outside)
    samples = path / "characters" / "pip" / "samples"
    shutil.rmtree(samples, ignore_errors=True)
    samples.symlink_to(outside, target_is_directory=True)
    result = cli("populate", path, "--character", "pip", "--force")
    errors = [line for line in result.stderr.splitlines() if line.startswith("coart: error")]
    assert result.returncode == 2 and len(errors) == 1 and "symbolic link" in errors[0]
    assert result.stderr.rstrip("\n").splitlines()[-1] == errors[0]
    assert snapshot(outside) == before


def test_the_cleanup_never_follows_a_link_even_if_one_appears_after_the_check(path, tmp_path):
    outside = _outside_folder(tmp_path)
    before = snapshot(outside)
    (path / "takes").mkdir(exist_ok=True)
    (path / "takes" / "link").symlink_to(outside, target_is_directory=True)
    storage._remove_unreferenced(path)               # the second line of defence on its own
    assert snapshot(outside) == before and (path / "takes" / "link").is_symlink()


def test_loading_through_a_linked_folder_reports_the_asset_damaged(path, tmp_path):
    models = path / "models"
    moved = tmp_path / "models-elsewhere"
    shutil.move(str(models), moved)
    models.symlink_to(moved, target_is_directory=True)
    project = Project.open(path)
    assert sorted(project.damaged_regions) == list(MOUTH)
    assert all("symbolic link" in p for p in project.problems)
    with pytest.raises(ProjectLoadError, match="symbolic link"):
        Project.open(path, strict=True)


def _flip_a_byte(file: Path) -> None:
    data = bytearray(file.read_bytes())
    data[len(data) // 2] ^= 0xFF
    file.write_bytes(bytes(data))


def test_retrain_damaged_repairs_a_model_whose_retrained_content_has_the_same_name(path):
    model_file = next((path / "models").glob("CR5.*.npz"))
    _flip_a_byte(model_file)
    with pytest.raises(ProjectLoadError):
        Project.open(path, strict=True)
    for _ in range(2):                               # and again: it is not a one-off
        result = cli("train", path, "--retrain-damaged", "--region", "CR5", "--method", "pca")
        assert result.returncode == 0, result.stderr
        repaired = Project.open(path, strict=True)
        assert not repaired.problems and "CR5" in repaired.models


def test_relinking_an_intact_video_repairs_the_project(path, session):
    video = next((path / "media").glob("session.*"))
    _flip_a_byte(video)
    project = Project.open(path)
    assert project.problems
    project.set_session_video(session[0])            # the same, intact video
    project.save()
    assert not Project.open(path, strict=True).problems


def test_any_save_rewrites_a_referenced_asset_that_no_longer_verifies(path):
    project = Project.open(path)                     # opened while intact
    _flip_a_byte(next((path / "models").glob("CR6.*.npz")))
    project.mark_dirty()
    project.extra["x"] = 1
    project.save()
    assert not Project.open(path, strict=True).problems


# ---- coart new, all or nothing -------------------------------------------------------------

def test_an_interrupted_create_leaves_nothing_that_blocks_a_rerun(session, tmp_path, monkeypatch):
    video, template, _ = session
    target = tmp_path / "new.coart"
    original = storage._os_write
    calls = []

    def dying_write(fd, data):
        calls.append(1)
        if len(calls) == 1:
            raise KeyboardInterrupt                   # killed in the middle of the save
        return original(fd, data)
    monkeypatch.setattr(storage, "_os_write", dying_write)
    with pytest.raises(KeyboardInterrupt):
        Project.create(target, video, labels=Labels.from_dict(LABELS), regions=template)
    monkeypatch.undo()
    assert not target.exists()
    assert [p.name for p in tmp_path.iterdir()] == []    # the hidden build folder went too
    Project.create(target, video, labels=Labels.from_dict(LABELS), regions=template)
    assert Project.open(target, strict=True).labels is not None


def test_a_hidden_build_left_by_a_killed_create_is_removed_by_the_next(session, tmp_path):
    video, template, _ = session
    stale = tmp_path / ".new.coart.new-deadbeef"
    (stale / "media").mkdir(parents=True)
    Project.create(tmp_path / "new.coart", video, labels=Labels.from_dict(LABELS),
                   regions=template)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.coart"]


def test_new_force_replaces_the_leftover_of_an_older_interrupted_create(session, tmp_path):
    video, _, folder = session
    target = tmp_path / "p.coart"
    (target / "media").mkdir(parents=True)           # what an older, interrupted `new` left
    (target / "media" / ".session.mp4.1234.tmp").write_bytes(b"half")
    assert cli("new", target, "--video", video).returncode == 2
    result = cli("new", target, "--video", video, "--labels", folder / "labels.json",
                 "--regions", folder / "regions.json", "--force")
    assert result.returncode == 0, result.stderr
    assert Project.open(target, strict=True).labels is not None


def test_new_force_refuses_a_folder_that_is_not_a_project(session, tmp_path):
    video, _, _ = session
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.txt").write_text("precious")
    result = cli("new", target, "--video", video, "--force")
    assert result.returncode == 2 and "not a CoArt project" in result.stderr
    assert (target / "thesis.txt").read_text() == "precious"
