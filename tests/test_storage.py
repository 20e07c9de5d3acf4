"""The generic project folder: layout, round trips, backups, damaged assets, formats."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from model import storage
from model.errors import ProjectLoadError, ProjectSaveError
from tests.storage_helpers import make_plain_project, plain_assets, plain_document, snapshot

FIXTURES = Path(__file__).parent / "fixtures"


@pytest.fixture
def video(tmp_path) -> Path:
    path = tmp_path / "session.mp4"
    path.write_bytes(np.random.default_rng(7).bytes(300_000))
    return path


def test_save_writes_manifest_and_content_addressed_assets(tmp_path):
    result = make_plain_project(tmp_path / "p.coart")
    manifest = json.loads((tmp_path / "p.coart" / "project.json").read_text())
    assert manifest["format"] == "coart-project"
    assert manifest["format_version"] == storage.FORMAT_VERSION
    for key, ref in result.assets.items():
        entry = manifest["assets"][key]
        data = (tmp_path / "p.coart" / entry["path"]).read_bytes()
        assert entry["size"] == len(data) and entry["sha256"] == storage.sha256_bytes(data)
        assert entry["sha256"][:16] in entry["path"]


def test_round_trip_save_load_save_gives_identical_files(tmp_path, video):
    first = tmp_path / "a.coart"
    make_plain_project(first, seed=3, video=video)
    loaded = storage.load_project(first)
    assets = {k: (loaded.file_asset(k) if k.startswith("media/") else loaded.read_bytes(k))
              for k in loaded.assets}
    second = tmp_path / "b.coart"
    storage.save_project(second, loaded.document, assets)
    assert snapshot(first) == snapshot(second)
    again = storage.save_project(first, loaded.document, assets)
    assert not again.changed


def test_unchanged_large_media_is_not_rewritten(tmp_path, video):
    folder = tmp_path / "p.coart"
    make_plain_project(folder, seed=0, video=video)
    media = next((folder / "media").iterdir())
    before = media.stat().st_mtime_ns, media.stat().st_ino
    loaded = storage.load_project(folder)
    assets = plain_assets(1)
    assets["media/session.mp4"] = loaded.file_asset("media/session.mp4")
    storage.save_project(folder, plain_document(1), assets)
    assert (media.stat().st_mtime_ns, media.stat().st_ino) == before


def test_backups_keep_the_last_three_manifests_and_their_assets(tmp_path):
    folder = tmp_path / "p.coart"
    for seed in range(6):
        make_plain_project(folder, seed=seed)
    backups = storage.list_backups(folder)
    assert len(backups) == 3
    seeds = [json.loads(b.read_text())["document"]["seed"] for b in backups]
    assert seeds == [4, 3, 2]
    for backup in backups:  # every backup still has its assets: it can be restored
        for entry in json.loads(backup.read_text())["assets"].values():
            assert (folder / entry["path"]).is_file()
    referenced = {e["path"] for b in [folder / "project.json", *backups]
                  for e in json.loads(b.read_text())["assets"].values()}
    on_disk = {p.relative_to(folder).as_posix() for p in (folder / "models").iterdir()}
    assert on_disk == referenced  # older, unreferenced assets were removed


def test_damaged_asset_is_flagged_and_the_rest_loads(tmp_path):
    folder = tmp_path / "p.coart"
    result = make_plain_project(folder)
    bad = folder / result.assets["models/CR1.npz"].path
    bad.write_bytes(b"garbage")
    loaded = storage.load_project(folder)
    assert loaded.damaged == {"models/CR1.npz"}
    assert len(loaded.problems) == 1 and str(bad) in loaded.problems[0]
    assert "damaged" in loaded.problems[0]
    assert set(loaded.assets) == {"models/CR0.npz"}
    assert loaded.read_arrays("models/CR0.npz")["muscle"].tolist() == [0, 1, 2, 3, 4]


def test_missing_asset_is_flagged(tmp_path):
    folder = tmp_path / "p.coart"
    result = make_plain_project(folder)
    (folder / result.assets["models/CR0.npz"].path).unlink()
    loaded = storage.load_project(folder)
    assert loaded.damaged == {"models/CR0.npz"} and "missing" in loaded.problems[0]


@pytest.mark.parametrize("content, expected", [
    (b"", "corrupt or truncated"),
    (b'{"format": "coart-project", "format_vers', "corrupt or truncated"),
    (b"\xff\xfe\x00garbage", "not UTF-8"),
    (b'{"format": "blender", "format_version": 1}', "not a CoArt project manifest"),
    (b"[1, 2, 3]", "not a CoArt project manifest"),
    (b'{"format": "coart-project", "format_version": 99, "document": {}, "assets": {}}',
     "newer CoArt Studio"),
    (b'{"format": "coart-project", "format_version": "1", "document": {}, "assets": {}}',
     "format_version"),
    (b'{"format": "coart-project", "format_version": 1, "document": [], "assets": {}}',
     "document"),
    (b'{"format": "coart-project", "format_version": 1, "document": {}, "assets": '
     b'{"models/a.npz": {"path": "../../etc/passwd", "size": 1, "sha256": "' + b"0" * 64 + b'"}}}',
     "outside the project"),
])
def test_bad_manifest_gives_one_clear_error_and_changes_nothing(tmp_path, content, expected):
    folder = tmp_path / "p.coart"
    make_plain_project(folder)
    (folder / "project.json").write_bytes(content)
    before = snapshot(folder)
    with pytest.raises(ProjectLoadError) as info:
        storage.load_project(folder)
    assert expected in str(info.value) and str(folder / "project.json") in str(info.value)
    assert snapshot(folder) == before


def test_folder_without_manifest_is_not_a_project(tmp_path):
    with pytest.raises(ProjectLoadError, match="not a CoArt project"):
        storage.load_project(tmp_path)


def test_symlinked_asset_leading_outside_is_refused(tmp_path):
    folder = tmp_path / "p.coart"
    result = make_plain_project(folder)
    asset = folder / result.assets["models/CR0.npz"].path
    outside = tmp_path / "outside.npz"
    shutil.move(asset, outside)
    asset.symlink_to(outside)
    loaded = storage.load_project(folder)
    assert "models/CR0.npz" in loaded.damaged and "symbolic link" in loaded.problems[0]


def test_pickled_object_array_in_npz_is_rejected(tmp_path):
    evil = tmp_path / "evil.npz"
    np.savez(evil, x=np.array([{"a": 1}, None], dtype=object))
    folder = tmp_path / "p.coart"
    storage.save_project(folder, {}, {"models/CR0.npz": evil.read_bytes()})
    loaded = storage.load_project(folder)
    with pytest.raises(ProjectLoadError, match="pickled object array"):
        loaded.read_arrays("models/CR0.npz")


def test_pickled_object_array_in_npy_is_rejected(tmp_path):
    evil = tmp_path / "evil.npy"
    np.save(evil, np.array([print, 1], dtype=object), allow_pickle=True)
    folder = tmp_path / "p.coart"
    storage.save_project(folder, {}, {"models/CR0.npy": evil.read_bytes()})
    with pytest.raises(ProjectLoadError, match="pickled object array"):
        storage.load_project(folder).read_arrays("models/CR0.npy")


def test_garbage_model_file_is_a_load_error_naming_it(tmp_path):
    folder = tmp_path / "p.coart"
    storage.save_project(folder, {}, {"models/CR0.npz": b"PK\x03\x04 not really a zip"})
    loaded = storage.load_project(folder)
    with pytest.raises(ProjectLoadError, match=r"CR0\..*\.npz: not a valid \.npz"):
        loaded.read_arrays("models/CR0.npz")


def test_saving_over_a_foreign_folder_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ProjectSaveError, match="not a CoArt project"):
        make_plain_project(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_unsafe_asset_names_are_refused_on_save(tmp_path):
    with pytest.raises(ProjectSaveError, match="not a safe relative name"):
        storage.save_project(tmp_path / "p.coart", {}, {"models/../../x.npz": b"x"})


def test_document_that_is_not_json_is_refused_on_save(tmp_path):
    with pytest.raises(ProjectSaveError, match="JSON"):
        storage.save_project(tmp_path / "p.coart", {"x": float("nan")}, {})
    assert not (tmp_path / "p.coart").exists()


def test_golden_format_1_fixture_loads():
    loaded = storage.load_project(FIXTURES / "storage_format_1.coart")
    assert loaded.loaded_version == 1 and loaded.problems == []
    assert loaded.document == {"name": "take 11", "seed": 11, "settings": {"laplacian_ksize": 3},
                               "labels": {"neutral_frame": 0, "segments": []}}
    arrays = loaded.read_arrays("models/CR0.npz")
    assert arrays["muscle"].dtype == np.int16 and arrays["M"].shape == (3, 50)


def test_migrations_run_step_by_step_in_memory(tmp_path, monkeypatch):
    folder = tmp_path / "p.coart"
    make_plain_project(folder, seed=2)
    on_disk = snapshot(folder)
    steps = []

    def rename_seed(manifest):
        steps.append(manifest["format_version"])
        manifest["document"]["seed_v2"] = manifest["document"].pop("seed")
        return manifest

    def add_flag(manifest):
        steps.append(manifest["format_version"])
        manifest["document"]["migrated"] = True
        return manifest

    monkeypatch.setattr(storage, "FORMAT_VERSION", 3)
    monkeypatch.setattr(storage, "MIGRATIONS", {1: rename_seed, 2: add_flag})
    loaded = storage.load_project(folder)
    assert steps == [1, 2] and loaded.loaded_version == 1
    assert loaded.document["seed_v2"] == 2 and loaded.document["migrated"] is True
    assert snapshot(folder) == on_disk  # loading never rewrites the old format


def test_a_failing_migration_is_a_load_error(tmp_path, monkeypatch):
    folder = tmp_path / "p.coart"
    make_plain_project(folder)
    monkeypatch.setattr(storage, "FORMAT_VERSION", 2)
    monkeypatch.setattr(storage, "MIGRATIONS", {1: lambda m: m["no such field"]})
    with pytest.raises(ProjectLoadError, match="cannot upgrade from project format 1"):
        storage.load_project(folder)


def test_read_back_failure_restores_the_previous_manifest(tmp_path, monkeypatch):
    folder = tmp_path / "p.coart"
    make_plain_project(folder, seed=0)
    before = snapshot(folder)
    monkeypatch.setattr(storage, "verify_folder", lambda f: ["models/x: damaged"])
    with pytest.raises(ProjectSaveError, match="read-back verification failed"):
        make_plain_project(folder, seed=1)
    assert snapshot(folder) == before


def test_saving_an_unchanged_document_repairs_a_missing_asset(tmp_path):
    folder = tmp_path / "p.coart"
    result = make_plain_project(folder, seed=0)
    asset = folder / result.assets["models/CR1.npz"].path
    asset.unlink()
    again = make_plain_project(folder, seed=0)
    assert not again.changed and asset.is_file()
    assert storage.load_project(folder).problems == []
