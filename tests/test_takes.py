"""Recorded takes in a project: record, add, list, load, delete/restore, save and reopen, export."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from model.analysis import read_states_csv
from model.errors import CoartError
from model.labels import Labels
from model.project import Project
from model.regions import Template
from model.takes import (LED_STATUSES, Take, TakeError, TakeRecorder, add_take, delete_take,
                         list_takes, load_take, restore_take, write_take_csv, write_take_json)
from tests.project_helpers import LABELS, write_tiny_session

N = 12


@pytest.fixture(scope="module")
def saved_project(tmp_path_factory):
    folder = tmp_path_factory.mktemp("takes")
    video, regions = write_tiny_session(folder)
    project = Project.create(folder / "p.coart", video, labels=Labels.from_dict(LABELS),
                             regions=Template.from_dict(regions))
    return folder / "p.coart"


@pytest.fixture()
def project(saved_project):
    return Project.open(saved_project)


def recorded(template_names, n=N, keep_frames=True, seed=0) -> Take:
    rng = np.random.default_rng(seed)
    rec = TakeRecorder(template_names, fps=25.0, keep_frames=keep_frames)
    for i in range(n):
        state = np.zeros(16, np.float32)
        muscles = []
        for r, _ in enumerate(template_names):
            m = int(rng.integers(-1, 16))
            muscles.append(m)
            if m >= 0:
                state[m] = rng.uniform(0.1, 1.0)
        frame = rng.integers(0, 256, (24, 32), dtype=np.uint8) if keep_frames else None
        rec.append(state, muscles, LED_STATUSES[i % 4], frame)
    return rec.take("take_A")


def test_add_list_load_round_trip_through_save(project, tmp_path):
    take = recorded(project.template.names())
    info = add_take(project, take)
    assert project.dirty
    assert [t.id for t in list_takes(project)] == [info.id]
    assert info.frames == N and info.has_frames and info.fps == 25.0
    project.save(tmp_path / "copy.coart")
    again = load_take(Project.open(tmp_path / "copy.coart"), info.id)
    assert again.name == "take_A" and again.regions == take.regions
    np.testing.assert_array_equal(again.states, take.states)
    np.testing.assert_array_equal(again.region_muscles, take.region_muscles)
    np.testing.assert_array_equal(again.led_status, take.led_status)
    np.testing.assert_array_equal(again.frames, take.frames)


def test_take_without_frames(project):
    info = add_take(project, recorded(project.template.names(), keep_frames=False))
    assert not info.has_frames
    assert load_take(project, info.id).frames is None


def test_delete_then_restore_is_exact(project):
    names = project.template.names()
    first = add_take(project, recorded(names, seed=1))
    second = add_take(project, recorded(names, seed=2))
    position = delete_take(project, first.id)
    assert position == 0 and [t.id for t in list_takes(project)] == [second.id]
    with pytest.raises(TakeError, match=first.id):
        load_take(project, first.id)
    restore_take(project, first, position)
    assert [t.id for t in list_takes(project)] == [first.id, second.id]
    np.testing.assert_array_equal(load_take(project, first.id).states,
                                  recorded(names, seed=1).states)


def test_export_csv_and_json(project, tmp_path):
    take = recorded(project.template.names())
    write_take_csv(take, tmp_path / "s.csv", project.template)
    frames, states = read_states_csv(tmp_path / "s.csv")
    np.testing.assert_array_equal(frames, np.arange(N))
    np.testing.assert_allclose(states, take.states, atol=1e-4)
    write_take_json(take, tmp_path / "s.json")
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["kind"] == "coart-take" and len(doc["frames"]) == N
    first = doc["frames"][0]
    assert first["led_status"] == "tracked"
    np.testing.assert_allclose(first["state"], take.states[0], atol=1e-4)
    for region, m in zip(take.regions, take.region_muscles[0]):
        assert first["regions"][region] == ("neutral" if m < 0 else doc["muscles"][m])


def test_bad_takes_are_clear_errors(project):
    names = project.template.names()
    with pytest.raises(TakeError, match="nothing was recorded"):
        TakeRecorder(names, 30.0).take("empty")
    with pytest.raises(TakeError, match=r"states must be finite intensities"):
        Take("bad", np.full((2, 16), 2.0), names, np.zeros((2, len(names))), np.zeros(2), 30.0)
    with pytest.raises(TakeError, match="region_muscles"):
        Take("bad", np.zeros((2, 16)), names, np.zeros((3, len(names))), np.zeros(2), 30.0)
    with pytest.raises(TakeError, match="no take with id"):
        delete_take(project, "nope")


def test_damaged_record_or_asset_names_the_take(project):
    info = add_take(project, recorded(project.template.names()))
    project.put_asset(info.asset, b"not an npz")
    with pytest.raises(CoartError, match="take 'take_A'"):
        load_take(project, info.id)
    project.extra["takes"][0]["frames"] = "many"
    with pytest.raises(CoartError, match=r"extra.takes\[0\]: malformed take record"):
        list_takes(project)


def test_a_deleted_take_leaves_the_saved_project_and_undo_brings_it_back(saved_project, tmp_path):
    shutil.copytree(saved_project, tmp_path / "p.coart")
    project = Project.open(tmp_path / "p.coart")
    take = recorded(project.template.names())
    info = add_take(project, take)
    project.save()
    assert list((project.path / "takes").glob("*")), "the take's arrays are saved with the project"

    index = delete_take(project, info.id)
    project.save()
    manifest = json.loads((project.path / "project.json").read_text())
    assert not [a for a in manifest["assets"] if a.startswith("takes/")], \
        "a deleted take is no longer part of the project (its file lives on only for the backups)"

    restore_take(project, info, index)
    project.save()
    assert list((project.path / "takes").glob("*"))
    assert np.array_equal(load_take(Project.open(project.path), info.id).states, take.states)



def test_recorded_triggers_are_stored_and_loaded_back(project, tmp_path):
    names = project.template.names()
    rec = TakeRecorder(names, fps=25.0, keep_frames=False)
    held = [(), ("B",), ("B", "S"), ("S",), ()]
    for on in held:
        rec.append(np.zeros(16, np.float32), [-1] * len(names), "tracked", None, on)
    take = rec.take("take_T")
    assert take.trigger_keys == ("B", "S")
    assert [take.triggers_at(i) for i in range(len(held))] == held
    info = add_take(project, take)
    project.save(tmp_path / "t.coart")
    again = load_take(Project.open(tmp_path / "t.coart"), info.id)
    assert again.trigger_keys == ("B", "S")
    assert [again.triggers_at(i) for i in range(len(held))] == held
    plain = recorded(names, keep_frames=False)
    assert plain.triggers is None and plain.triggers_at(0) == ()
    with pytest.raises(TakeError, match="triggers"):
        Take("bad", take.states, take.regions, take.region_muscles, take.led_status, 25.0,
             None, np.zeros((2, 2), np.uint8), ("B", "S"))


def test_every_registration_status_has_a_take_code_and_old_codes_keep_their_meaning():
    from model.registration import STATUSES
    assert set(LED_STATUSES) == set(STATUSES)
    assert LED_STATUSES[:4] == ("tracked", "redetected", "seeded", "lost")   # takes already saved
