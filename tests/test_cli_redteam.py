"""Regressions from the red-team sweep (tests/redteam_cli.py): each class of input that once
exited 0 or changed the project now gives exit 2, one stderr line, and leaves the disk as it was."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from model.project import Project
from tests.project_helpers import mouth_session  # noqa: F401  (fixture "session")
from tests.redteam_cli import tree_hash
from tests.test_cli import assert_one_line_error, coart


@pytest.fixture(scope="module")
def trained_project(session, tmp_path_factory):
    video, template, folder = session
    path = tmp_path_factory.mktemp("redteam") / "mouth.coart"
    project = Project.create(path, video, labels=folder / "labels.json", regions=template)
    project.train()
    project.save()
    return path


def _with_damaged_model(trained_project: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "damaged.coart"
    shutil.copytree(trained_project, copy)
    model = sorted((copy / "models").glob("*.npz"))[0]
    model.write_bytes(b"PK\x03\x04 not a model")
    return copy


@pytest.mark.parametrize("command", [["populate", "--character", "face"], ["propose", "--replace"]])
def test_a_saving_command_refuses_a_project_with_a_damaged_file(trained_project, tmp_path, command):
    # Saving over the damage used to succeed (exit 0) and rewrite the project around it.
    damaged = _with_damaged_model(trained_project, tmp_path)
    before = tree_hash(damaged)
    out = coart(command[0], damaged, *command[1:])
    assert_one_line_error(out, "damaged")
    assert tree_hash(damaged) == before


def test_a_reading_command_that_does_not_need_the_damaged_file_still_works(trained_project, tmp_path):
    damaged = _with_damaged_model(trained_project, tmp_path)
    before = tree_hash(damaged)
    out = coart("propose", damaged, "--out", tmp_path / "labels.json")
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "labels.json").is_file() and tree_hash(damaged) == before


def test_new_refuses_a_missing_parent_folder_and_a_place_inside_a_project(session, trained_project,
                                                                          tmp_path):
    video, _, _ = session
    out = coart("new", tmp_path / "no" / "such" / "p.coart", "--video", video)
    assert_one_line_error(out, "does not exist")
    assert not (tmp_path / "no").exists()
    before = tree_hash(trained_project)
    out = coart("new", trained_project / "nested.coart", "--video", video)
    assert_one_line_error(out, "inside the project")
    assert tree_hash(trained_project) == before


@pytest.mark.parametrize("seeds, needle", [("-1,-1 10,1 1,10 10,10", "outside"),
                                           ("5,5 99999,5 5,50 60,50", "outside"),
                                           ("5,5 5,5 5,5 5,5", "coincide")])
def test_new_refuses_led_seeds_off_the_frame_or_on_top_of_each_other(session, tmp_path, seeds, needle):
    video, _, _ = session
    out = coart("new", tmp_path / "p.coart", "--video", video, "--seed-leds", seeds)
    assert_one_line_error(out, needle)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("mapping", ["deep", "/dev/zero", "nan"])
def test_analyze_refuses_an_osc_map_that_is_deep_endless_or_not_finite(session, trained_project,
                                                                        tmp_path, mapping):
    # The mapping was read with a bare json.loads: a RecursionError traceback, no end on a device.
    video, _, _ = session
    if mapping == "deep":
        mapping = tmp_path / "deep.json"
        mapping.write_text("[" * 100_000 + "]" * 100_000)
    elif mapping == "nan":
        mapping = tmp_path / "nan.json"
        mapping.write_text('{"muscles": {"0": [["mouthSmileLeft", NaN]]}}')
    out = coart("analyze", trained_project, video, "--out", tmp_path / "a.csv",
                "--osc", "127.0.0.1:39539", "--osc-map", mapping)
    assert_one_line_error(out, "VMC mapping")
    assert not (tmp_path / "a.csv").exists()
