"""Saves that fail or are killed part-way never harm the previous project."""
from __future__ import annotations

import errno
import os
import random
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from model import storage
from model.errors import ProjectSaveError
from tests.storage_helpers import make_plain_project, plain_document, snapshot

ROOT = Path(__file__).resolve().parents[1]


class DiskFullAfter:
    """An os.write stand-in that accepts ``budget`` bytes in total, then fails with ENOSPC."""

    def __init__(self, budget: int):
        self.budget = budget
        self.written = 0

    def __call__(self, fd, data):
        room = self.budget - self.written
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = os.write(fd, bytes(data[:room]))
        self.written += n
        return n


@pytest.fixture(scope="module")
def base_project(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("base") / "p.coart"
    make_plain_project(folder, seed=0)
    make_plain_project(folder, seed=1)  # so there is a backup too
    return folder


@pytest.fixture(scope="module")
def save_size(base_project, tmp_path_factory) -> int:
    """Bytes a save of seed 2 over base_project writes before its manifest is in place (the
    backup of the old manifest is written after the commit)."""
    folder = tmp_path_factory.mktemp("size") / "p.coart"
    shutil.copytree(base_project, folder)
    old_manifest_size = (folder / "project.json").stat().st_size
    counter = DiskFullAfter(1 << 60)
    mp = pytest.MonkeyPatch()
    mp.setattr(storage, "_os_write", counter)
    try:
        make_plain_project(folder, seed=2)
    finally:
        mp.undo()
    assert counter.written > old_manifest_size > 100
    return counter.written - old_manifest_size


def check_failing_saves(base_project: Path, save_size: int, work: Path, n_examples: int) -> int:
    trials = []

    @settings(max_examples=n_examples, deadline=None, database=None)
    @given(k=st.integers(min_value=0, max_value=save_size - 1))
    def check(k):
        folder = work / "p.coart"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(base_project, folder)
        before = snapshot(folder)
        mp = pytest.MonkeyPatch()
        mp.setattr(storage, "_os_write", DiskFullAfter(k))
        try:
            with pytest.raises(ProjectSaveError, match="disk is full"):
                make_plain_project(folder, seed=2)
        finally:
            mp.undo()
        assert snapshot(folder) == before
        loaded = storage.load_project(folder)
        assert loaded.document == plain_document(1) and loaded.problems == []
        trials.append(k)

    check()
    return len(set(trials))


def test_a_save_failing_after_k_bytes_leaves_the_old_project_identical(
        base_project, save_size, tmp_path):
    assert check_failing_saves(base_project, save_size, tmp_path, 150) >= 100


@pytest.mark.slow
def test_many_saves_failing_after_k_bytes_leave_the_old_project_identical(
        base_project, save_size, tmp_path):
    assert check_failing_saves(base_project, save_size, tmp_path, 3000) >= 2000


def test_a_failure_after_the_commit_keeps_the_new_save_and_warns(base_project, save_size,
                                                                    tmp_path, monkeypatch):
    folder = tmp_path / "p.coart"
    shutil.copytree(base_project, folder)
    monkeypatch.setattr(storage, "_os_write", DiskFullAfter(save_size + 10))
    result = make_plain_project(folder, seed=2)
    assert result.changed and "could not keep a backup" in result.warnings[0]
    assert storage.load_project(folder).document == plain_document(2)
    assert not [p for p in folder.rglob(".*.tmp")]


def _fail_open_with(err_no: int):
    def opener(path, flags, mode=0o777):
        raise OSError(err_no, os.strerror(err_no), str(path))
    return opener


@pytest.mark.parametrize("hook, err_no, message", [
    ("_os_write", errno.ENOSPC, "disk is full"),
    ("_os_open", errno.EACCES, "permission denied"),
    ("_os_open", errno.EROFS, "permission denied"),
])
def test_io_errors_during_save_are_loud_and_leave_no_stray_files(
        base_project, tmp_path, monkeypatch, hook, err_no, message):
    folder = tmp_path / "p.coart"
    shutil.copytree(base_project, folder)
    before = snapshot(folder)
    if hook == "_os_write":
        monkeypatch.setattr(storage, "_os_write", DiskFullAfter(0))
    else:
        monkeypatch.setattr(storage, "_os_open", _fail_open_with(err_no))
    with pytest.raises(ProjectSaveError) as info:
        make_plain_project(folder, seed=5)
    assert message in str(info.value) and "previous version is unchanged" in str(info.value)
    assert snapshot(folder) == before


def test_a_failed_first_save_leaves_nothing_behind(tmp_path, monkeypatch):
    monkeypatch.setattr(storage, "_os_write", DiskFullAfter(500))
    with pytest.raises(ProjectSaveError):
        make_plain_project(tmp_path / "new" / "p.coart")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores file permissions")
def test_read_only_project_folder_is_a_clean_save_error(base_project, tmp_path):
    folder = tmp_path / "p.coart"
    shutil.copytree(base_project, folder)
    before = snapshot(folder)
    for d in [folder, *[p for p in folder.rglob("*") if p.is_dir()]]:
        d.chmod(0o555)
    try:
        with pytest.raises(ProjectSaveError, match="permission denied"):
            make_plain_project(folder, seed=5)
    finally:
        for d in [folder, *[p for p in folder.rglob("*") if p.is_dir()]]:
            d.chmod(0o755)
    assert snapshot(folder) == before


# ------------------------------------------------------------------------ SIGKILL trials

SAVER = textwrap.dedent("""
    import sys
    from pathlib import Path
    from tests.storage_helpers import plain_assets, plain_document
    from model import storage
    from model.fileio import npz_bytes
    import numpy as np
    folder = Path(sys.argv[1])
    seed = int(sys.argv[2])
    print("ready", flush=True)
    while True:
        seed += 1
        assets = plain_assets(seed)
        assets["models/big.npz"] = npz_bytes({"x": np.full(200_000, seed, np.int32)})
        storage.save_project(folder, plain_document(seed), assets)
        print("saved", flush=True)
""")


def run_kill_trials(n_trials: int, tmp_path: Path) -> tuple[int, int]:
    """(trials whose project loaded, trials in which the child had completed a save)."""
    rng = random.Random(1234)
    folder = tmp_path / "p.coart"
    started = time.perf_counter()
    make_plain_project(folder, seed=0)
    # kill within about three saves' time, measured here so a loaded machine still hits saves
    window = 3 * (time.perf_counter() - started) + 0.01
    loadable = advanced = 0
    previous_seed = 0
    for trial in range(n_trials):
        child = subprocess.Popen([sys.executable, "-c", SAVER, str(folder), str(trial * 1000)],
                                 cwd=ROOT, stdout=subprocess.PIPE, text=True)
        assert child.stdout.readline().strip() == "ready"
        # One save completed first (however loaded the machine), then a kill at a random
        # moment of the saves that follow, mid-write or between them.
        assert child.stdout.readline().strip() == "saved"
        time.sleep(rng.uniform(0.0, window))
        child.send_signal(signal.SIGKILL)
        child.wait()
        child.stdout.close()
        loaded = storage.load_project(folder)  # must never raise
        assert loaded.problems == [], loaded.problems
        seed = loaded.document["seed"]
        assert loaded.document == plain_document(seed)
        if "models/big.npz" in loaded.assets:
            assert int(loaded.read_arrays("models/big.npz")["x"][0]) == seed
        loadable += 1
        advanced += seed != previous_seed
        previous_seed = seed
    return loadable, advanced


def test_a_save_killed_at_random_moments_never_leaves_an_unloadable_project(tmp_path):
    loadable, advanced = run_kill_trials(10, tmp_path)
    assert loadable == 10 and advanced == 10  # every trial's kill landed among real saves


@pytest.mark.slow
def test_two_hundred_saves_killed_at_random_moments_all_load(tmp_path):
    loadable, advanced = run_kill_trials(200, tmp_path)
    assert loadable == 200 and advanced == 200
