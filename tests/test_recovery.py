"""Autosave/recovery copies: per-user folder, never the project; offered after a crash."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from model import recovery
from model.labels import Labels
from model.project import Project
from model.regions import Template
from tests.project_helpers import LABELS, write_tiny_session
from tests.storage_helpers import snapshot

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def data_home(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("COART_DATA_DIR", str(tmp_path / "data"))
    return tmp_path / "data"


@pytest.fixture(scope="module")
def saved_project(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("recovery-session")
    video, regions = write_tiny_session(folder)
    path = folder / "anna.coart"
    Project.create(path, video, labels=Labels.from_dict(LABELS), regions=Template.from_dict(regions))
    return path


@pytest.fixture
def project_path(saved_project, tmp_path) -> Path:
    path = tmp_path / "anna.coart"
    shutil.copytree(saved_project, path)
    return path


def edit(project: Project) -> None:
    project.labels.segments.pop()
    project.settings["laplacian_ksize"] = 5
    project.mark_dirty()


def test_recovery_folder_is_per_user_and_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("COART_DATA_DIR")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert recovery.recovery_dir() == tmp_path / "xdg" / "coart-studio" / "recovery"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert recovery.recovery_dir() == (tmp_path / "home" / ".local" / "share" / "coart-studio"
                                       / "recovery")


def test_autosave_writes_the_recovery_copy_and_not_the_project(project_path, data_home):
    before = snapshot(project_path)
    project = Project.open(project_path)
    edit(project)
    copy = recovery.write_recovery(project)
    assert snapshot(project_path) == before
    assert data_home in copy.parents and project.dirty
    recovered = Project.open(copy)
    assert len(recovered.labels.segments) == 2 and recovered.settings["laplacian_ksize"] == 5


def test_repeated_autosaves_do_not_copy_the_video_again(project_path):
    project = Project.open(project_path)
    edit(project)
    copy = recovery.write_recovery(project)
    media = next((copy / "media").iterdir())
    inode = media.stat().st_ino
    project.mark_dirty()
    recovery.write_recovery(project)
    assert next((copy / "media").iterdir()).stat().st_ino == inode


CRASHING_EDITOR = textwrap.dedent("""
    import os, sys
    from model.project import Project
    from model import recovery
    project = Project.open(sys.argv[1])
    project.labels.segments.pop()
    project.mark_dirty()
    recovery.write_recovery(project)
    os.kill(os.getpid(), 9)   # the studio dies with unsaved work
""")


def crash_while_editing(project_path: Path) -> None:
    out = subprocess.run([sys.executable, "-c", CRASHING_EDITOR, str(project_path)], cwd=ROOT,
                         env=dict(os.environ), capture_output=True, text=True)
    assert out.returncode == -9, out.stderr


def test_recovery_is_offered_after_a_crash_and_accepting_restores_the_work(project_path):
    before = snapshot(project_path)
    crash_while_editing(project_path)
    assert snapshot(project_path) == before
    found = recovery.find_recovery(project_path)
    assert found is not None and found.kind == "autosave"
    assert found.project_path == project_path.resolve()
    project = recovery.load_recovery(found)
    assert project.dirty and project.path == project_path.resolve()
    assert len(project.labels.segments) == 2
    project.save()
    recovery.discard(project)
    assert recovery.find_recovery(project_path) is None
    reopened = Project.open(project_path)
    assert len(reopened.labels.segments) == 2 and reopened.problems == []


def test_declining_recovery_discards_the_copy_and_keeps_the_project(project_path):
    before = snapshot(project_path)
    crash_while_editing(project_path)
    found = recovery.find_recovery(project_path)
    recovery.discard_found(found)
    assert recovery.find_recovery(project_path) is None
    assert not found.folder.exists()
    assert snapshot(project_path) == before


def test_a_copy_older_than_the_saved_project_is_not_offered(project_path):
    project = Project.open(project_path)
    edit(project)
    recovery.write_recovery(project)
    time.sleep(0.02)
    project.save()  # saved after the autosave (a GUI would also discard the copy)
    assert recovery.find_recovery(project_path) is None


def test_a_failed_autosave_is_a_recovery_error_and_the_project_is_untouched(project_path,
                                                                             data_home):
    data_home.parent.mkdir(parents=True, exist_ok=True)
    data_home.write_text("a file where the data folder should be")
    before = snapshot(project_path)
    project = Project.open(project_path)
    edit(project)
    with pytest.raises(recovery.RecoveryError, match="recovery copy not written"):
        recovery.write_recovery(project)
    assert project.dirty and snapshot(project_path) == before


def test_emergency_copy_is_found_and_marked(project_path):
    project = Project.open(project_path)
    edit(project)
    copy = recovery.write_emergency(project)
    found = recovery.find_recovery(project_path)
    assert found.kind == "emergency" and found.copy_path == copy
    assert [c.kind for c in recovery.list_recoveries()] == ["emergency"]


def test_a_half_written_slot_is_not_offered(project_path):
    project = Project.open(project_path)
    edit(project)
    copy = recovery.write_recovery(project)
    (copy.parent / recovery.ORIGIN_FILE).write_text("{truncated")
    assert recovery.find_recovery(project_path) is None
    assert recovery.list_recoveries() == []
