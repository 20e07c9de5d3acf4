"""The Project document: create, open, save, dirty state, training, damaged files, old formats."""
from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from model import storage
from model.errors import (LabelError, LedError, ProjectLoadError, ProjectSaveError, SourceError,
                          TrainingError)
from model.frames import write_video
from model.labels import Labels
from model.project import Project
from model.regions import Template
from tests.project_helpers import LABELS, write_tiny_session
from tests.storage_helpers import snapshot
from tests.test_storage_fuzz import _mutated_json

FIXTURES = Path(__file__).parent / "fixtures"
MOUTH = ("CR5", "CR6")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("session")
    video, regions = write_tiny_session(folder)
    return video, regions


@pytest.fixture(scope="module")
def trained(session, tmp_path_factory) -> Path:
    """A saved project whose template is the two mouth CRs, both trained (pca)."""
    video, regions = session
    template = Template.from_dict(regions)
    template.regions = [template.region(n) for n in MOUTH]
    path = tmp_path_factory.mktemp("trained") / "mouth.coart"
    project = Project.create(path, video, labels=Labels.from_dict(LABELS), regions=template)
    project.train(method="pca")
    project.save()
    return path


def fresh_copy(trained: Path, tmp_path: Path) -> Path:
    target = tmp_path / "p.coart"
    shutil.copytree(trained, target)
    return target


def test_create_copies_the_video_and_sets_the_led_reference(session, tmp_path):
    video, regions = session
    project = Project.create(tmp_path / "a.coart", video, labels=Labels.from_dict(LABELS),
                             regions=Template.from_dict(regions))
    assert not project.dirty and project.path == tmp_path / "a.coart"
    stored = tmp_path / "a.coart" / project.videos[0]
    assert project.videos[0].startswith("media/") and stored.read_bytes() == video.read_bytes()
    assert project.led_reference.shape == (4, 2)
    assert project.untrained_regions() == Template.from_dict(regions).names()
    reopened = Project.open(tmp_path / "a.coart")
    np.testing.assert_allclose(reopened.led_reference, project.led_reference)
    assert reopened.labels.to_dict() == Labels.from_dict(LABELS).to_dict()


def test_create_with_a_linked_video_keeps_its_absolute_path(session, tmp_path):
    video, regions = session
    project = Project.create(tmp_path / "a.coart", video, regions=Template.from_dict(regions),
                             copy_video=False)
    assert project.videos == [str(video.resolve())]
    assert not (tmp_path / "a.coart" / "media").exists()
    assert Project.open(tmp_path / "a.coart").video_path() == video.resolve()


def test_create_without_leds_in_the_neutral_frame_names_frame_and_video(tmp_path):
    dark = tmp_path / "dark.mp4"
    write_video(dark, np.full((5, 240, 320), 40, np.uint8), 25.0)
    with pytest.raises(LedError, match=f"LEDs not found in neutral frame 0 of {dark}"):
        Project.create(tmp_path / "a.coart", dark)
    assert not (tmp_path / "a.coart").exists()


def test_create_rejects_labels_past_the_end_of_the_video(session, tmp_path):
    video, regions = session
    labels = json.loads(json.dumps(LABELS))
    labels["segments"][2]["end"] = 400
    with pytest.raises(LabelError, match="400"):
        Project.create(tmp_path / "a.coart", video, labels=Labels.from_dict(labels),
                       regions=Template.from_dict(regions))


def test_create_refuses_an_existing_path_unless_overwriting(trained, session, tmp_path):
    path = fresh_copy(trained, tmp_path)
    video, regions = session
    with pytest.raises(ProjectSaveError, match="already exists"):
        Project.create(path, video, regions=Template.from_dict(regions))
    project = Project.create(path, video, regions=Template.from_dict(regions), overwrite=True)
    assert Project.open(path).untrained_regions() == project.template.names()


def test_round_trip_open_save_as_gives_identical_files(trained, tmp_path):
    project = Project.open(trained)
    project.save(tmp_path / "b.coart")
    original = {k: v for k, v in snapshot(trained).items() if not k.startswith("backups")}
    assert snapshot(tmp_path / "b.coart") == original
    assert project.path == tmp_path / "b.coart"


def test_saving_an_unchanged_project_rewrites_nothing(trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    before = snapshot(path)
    Project.open(path).save()
    assert snapshot(path) == before


def test_dirty_flag_and_change_counter_follow_edits_and_saves(trained, tmp_path):
    project = Project.open(fresh_copy(trained, tmp_path))
    assert not project.dirty and project.changes == 0
    project.settings["laplacian_ksize"] = 5
    project.mark_dirty()
    project.mark_dirty()
    assert project.dirty and project.changes == 2
    project.save()
    assert not project.dirty
    assert Project.open(project.path).settings["laplacian_ksize"] == 5


@pytest.mark.parametrize("err_no, hook", [(errno.ENOSPC, "_os_write"), (errno.EACCES, "_os_open")])
def test_a_failed_save_is_loud_keeps_the_document_dirty_and_leaves_no_stray_files(
        trained, tmp_path, monkeypatch, err_no, hook):
    path = fresh_copy(trained, tmp_path)
    before = snapshot(path)
    project = Project.open(path)
    project.models.pop("CR6")
    project.labels.segments.pop()
    project.mark_dirty()

    def fail(*args, **kwargs):
        raise OSError(err_no, os.strerror(err_no))
    monkeypatch.setattr(storage, hook, fail)
    with pytest.raises(ProjectSaveError, match="previous version is unchanged"):
        project.save()
    assert project.dirty
    assert snapshot(path) == before
    monkeypatch.undo()
    project.save()
    assert not project.dirty and Project.open(path).untrained_regions() == ["CR6"]


def test_save_without_a_path_asks_for_one(session):
    video, regions = session
    with pytest.raises(ProjectSaveError, match="give it a path"):
        Project(Template.from_dict(regions)).save()


def test_analyzer_of_a_trained_project_analyses_frames(trained, session):
    analyzer = Project.open(trained).analyzer()
    video, _ = session
    from model.frames import open_source
    source = open_source(video)
    results = analyzer.analyze_source(source)
    source.close()
    assert len(results) == 40
    assert results[22].state[9] > 0.5 and results[0].state[9] == 0


def test_analyzer_names_the_untrained_regions(session, tmp_path):
    video, regions = session
    project = Project.create(tmp_path / "a.coart", video, labels=Labels.from_dict(LABELS),
                             regions=Template.from_dict(regions))
    project.train(method="pca", regions=["CR5"])
    assert "CR5" not in project.untrained_regions() and project.dirty
    with pytest.raises(TrainingError, match="untrained CRs: CR0, CR1, CR2, CR3, CR4, CR6"):
        project.analyzer()


def test_train_without_labels_or_with_an_unknown_region_is_a_training_error(trained, tmp_path):
    project = Project.open(fresh_copy(trained, tmp_path))
    with pytest.raises(TrainingError, match="unknown region"):
        project.train(regions=["CR42"])
    project.labels = None
    with pytest.raises(TrainingError, match="no labels"):
        project.train()


def _model_file(path: Path, region: str) -> Path:
    manifest = json.loads((path / "project.json").read_text())
    key = manifest["document"]["models"][region]
    return path / manifest["assets"][key]["path"]


def test_a_damaged_model_means_that_cr_needs_retraining_not_that_the_project_is_gone(
        trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    bad = _model_file(path, "CR6")
    bad.write_bytes(b"garbage")
    project = Project.open(path)
    assert project.damaged_regions == ["CR6"] and project.untrained_regions() == ["CR6"]
    assert str(bad) in project.problems[0]
    assert "damaged" in project.training_summary()["CR6"]
    with pytest.raises(TrainingError, match="CR6.*stored model damaged"):
        project.analyzer()
    project.train(method="pca", regions=["CR6"])
    assert project.damaged_regions == [] and project.untrained_regions() == []
    with pytest.raises(ProjectLoadError, match=f"^{bad}: damaged"):
        Project.open(path, strict=True)


def _rewrite_asset(path: Path, region: str, data: bytes) -> None:
    """Replace a model file and fix its manifest entry, so only its content is wrong."""
    manifest = json.loads((path / "project.json").read_text())
    key = manifest["document"]["models"][region]
    (path / manifest["assets"][key]["path"]).write_bytes(data)
    manifest["assets"][key].update(size=len(data), sha256=storage.sha256_bytes(data))
    (path / "project.json").write_text(json.dumps(manifest))


def test_a_model_file_holding_a_pickled_object_array_is_refused(trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    evil = tmp_path / "evil.npz"
    np.savez(evil, M=np.array([os.system, "echo owned"], dtype=object))
    _rewrite_asset(path, "CR5", evil.read_bytes())
    project = Project.open(path)
    assert project.damaged_regions == ["CR5"] and "pickled object array" in project.problems[0]


def test_a_model_file_with_wrong_shapes_is_flagged(trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    from model.fileio import npz_bytes
    _rewrite_asset(path, "CR5", npz_bytes({"method": np.array("pca"), "M": np.zeros((2, 3))}))
    project = Project.open(path)
    assert project.damaged_regions == ["CR5"] and "retrain region CR5" in project.problems[0]


def test_a_damaged_video_is_flagged_and_named_by_training_source(trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    media = next((path / "media").iterdir())
    media.write_bytes(b"not a video any more")
    project = Project.open(path)
    assert any(str(media) in p for p in project.problems)
    with pytest.raises(SourceError, match="session video media/session.mp4 is damaged"):
        project.training_source()
    project.mark_dirty()
    project.save()  # the rest of the work can still be saved
    assert "lost in an earlier session" in Project.open(path).problems[0]


@pytest.mark.parametrize("content", [b"", b'{"format": "coart-project", "format_ver', b"\x00" * 9])
def test_a_truncated_or_garbage_manifest_is_one_load_error(trained, tmp_path, content):
    path = fresh_copy(trained, tmp_path)
    (path / "project.json").write_bytes(content)
    with pytest.raises(ProjectLoadError, match=str(path / "project.json")):
        Project.open(path)


def test_a_storage_project_that_is_not_a_studio_project_is_refused(tmp_path):
    storage.save_project(tmp_path / "p.coart", {"kind": "something else"}, {})
    with pytest.raises(ProjectLoadError, match="not a CoArt Studio project document"):
        Project.open(tmp_path / "p.coart")


def test_character_folders_travel_with_save_as(trained, tmp_path):
    path = fresh_copy(trained, tmp_path)
    bob = path / "characters" / "bob"
    (bob / "samples").mkdir(parents=True)
    (bob / "character.json").write_text("{}")
    (bob / "samples" / "CR5_x_1.png").write_bytes(b"png")
    project = Project.open(path)
    project.mark_dirty()
    project.save()
    assert (bob / "samples" / "CR5_x_1.png").read_bytes() == b"png"  # left alone by the save
    project.save(tmp_path / "copy.coart")
    assert (tmp_path / "copy.coart" / "characters" / "bob" / "samples" / "CR5_x_1.png").is_file()
    assert project.characters() == []                  # unreadable: not a character of it


def test_takes_stored_by_other_modules_round_trip(trained, tmp_path):
    project = Project.open(fresh_copy(trained, tmp_path))
    project.put_asset("takes/take1.npz", b"take bytes")
    project.extra["takes"] = [{"name": "take 1", "asset": "takes/take1.npz"}]
    project.save()
    reopened = Project.open(project.path)
    assert reopened.read_asset("takes/take1.npz") == b"take bytes"
    assert reopened.extra["takes"][0]["name"] == "take 1"


def test_golden_project_format_1_fixture_loads():
    project = Project.open(FIXTURES / "project_format_1.coart")
    assert project.problems == [] and project.untrained_regions() == ["CR6"]
    assert project.template.names() == ["CR5", "CR6"]
    assert project.labels.segments[0].gesture == "smile"
    stored = {"laplacian_ksize": 3, "method": "ica", "stabilisation": True, "feather_width": 10}
    assert {k: project.settings[k] for k in stored} == stored  # later settings take defaults
    model = project.models["CR5"]
    assert model.method == "pca" and model.muscle.dtype == np.int16
    assert (model.laplacian_ksize, model.blur, model.feather_width) == (3, 0.0, 0.0)  # as trained
    assert project.video_path().is_file()


# ------------------------------------------------------------------- document-level fuzz

def fuzz_project_document(trained: Path, tmp_path: Path, n_examples: int) -> int:
    loaded = storage.load_project(trained)
    assets = {k: loaded.file_asset(k) for k in loaded.assets}
    base = tmp_path / "base.coart"
    storage.save_project(base, loaded.document, assets)
    ran = []

    @settings(max_examples=n_examples, deadline=None, database=None)
    @given(data=st.data())
    def check(data):
        folder = tmp_path / "p.coart"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(base, folder)
        manifest = json.loads((folder / "project.json").read_bytes())
        try:
            mutated = json.loads(_mutated_json({"document": manifest["document"]}, data))
        except ValueError:  # the 5000-digit "size" variant; raw manifests are storage's fuzz
            assume(False)
        manifest["document"] = mutated.get("document", {})
        (folder / "project.json").write_text(json.dumps(manifest))
        ran.append(1)
        try:
            Project.open(folder)
        except ProjectLoadError as err:
            assert str(folder / "project.json") in str(err)

    check()
    return len(ran)


def test_project_document_fuzz_only_raises_project_load_error(trained, tmp_path):
    assert fuzz_project_document(trained, tmp_path, 150) == 150


@pytest.mark.slow
def test_project_document_fuzz_many_cases_only_raise_project_load_error(trained, tmp_path):
    assert fuzz_project_document(trained, tmp_path, 3000) == 3000
