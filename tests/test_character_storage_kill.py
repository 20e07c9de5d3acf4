"""SIGKILL at random moments: during saves that change characters and takes (all or nothing:
every sample and the take agree with the manifest), and during `coart new` (the target is
absent or a whole project; a rerun always works and leaves nothing beside it)."""
from __future__ import annotations

import multiprocessing as mp
import os
import random
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from model.character import Character
from model.fileio import load_npz
from model.labels import Labels
from model.project import Project
from tests.project_helpers import LABELS, mouth_session  # noqa: F401  (fixture "session")

ROOT = Path(__file__).resolve().parent.parent




# ---- saves with characters and takes -------------------------------------------------------

FORK = mp.get_context("fork")   # children start at once (no interpreter start-up to wait for)


def _save_loop(folder: str, seed: int, ready) -> None:
    """Child: change every sample of bob and the take, save, forever (until killed)."""
    from model.fileio import npz_bytes
    project = Project.open(folder)
    bob = project.character("bob")
    ready.set()
    while True:
        seed += 1
        for region, muscle, level in bob.states():
            _, _, w, h = bob.rects[region]
            bob.set_sample(region, muscle, level, np.full((h, w, 4), seed % 256, np.uint8))
        project.put_asset("takes/t.npz", npz_bytes({"x": np.full(50_000, seed, np.int32)}))
        project.extra["seed"] = seed
        project.save()


def run_save_kills(n_trials: int, session, work: Path) -> tuple[int, int]:
    video, template, _ = session
    folder = work / "p.coart"
    project = Project.create(folder, video, labels=Labels.from_dict(LABELS), regions=template)
    project.add_character(Character.new("bob", template, np.full((240, 320, 3), 1, np.uint8)))
    started = time.perf_counter()
    project.save()
    window = 4 * (time.perf_counter() - started) + 0.05
    rng = random.Random(99)
    loaded = advanced = 0
    previous = None
    for trial in range(n_trials):
        ready = FORK.Event()
        child = FORK.Process(target=_save_loop, args=(str(folder), trial * 1000, ready))
        child.start()
        assert ready.wait(60)
        time.sleep(rng.uniform(0.0, window))
        os.kill(child.pid, signal.SIGKILL)
        child.join()
        opened = Project.open(folder, strict=True)     # never raises
        seed = opened.extra.get("seed")
        bob = opened.character("bob")
        if seed is not None:
            assert all((img == seed % 256).all() for img in bob.samples.values()), trial
            assert int(load_npz(opened.read_asset("takes/t.npz"))["x"][0]) == seed
        else:
            assert not bob.samples
        loaded += 1
        advanced += seed != previous
        previous = seed
    return loaded, advanced


def test_saves_of_characters_and_takes_killed_at_random_are_all_or_nothing(session, tmp_path):
    loaded, advanced = run_save_kills(3, session, tmp_path)
    assert loaded == 3


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_two_hundred_killed_saves_of_characters_and_takes(session, tmp_path):
    loaded, advanced = run_save_kills(200, session, tmp_path)
    assert loaded == 200 and advanced >= 20
    print(f"200 kills during character/take saves: all loaded, {advanced} had advanced")


# ---- coart new -----------------------------------------------------------------------------

def _new_args(session, target: Path) -> list[str]:
    video, _, folder = session
    return ["new", str(target), "--video", str(video), "--labels", str(folder / "labels.json"),
            "--regions", str(folder / "regions.json")]


def _run_cli(argv: list[str]) -> None:
    """Child: `coart ...` as the entry point runs it (stderr quiet), exit with its status."""
    from app.cli import main
    sys.stderr = open(os.devnull, "w")
    os._exit(main(argv))


def _cli_in_child(argv: list[str]):
    child = FORK.Process(target=_run_cli, args=(argv,))
    child.start()
    return child


def run_new_kills(n_trials: int, session, work: Path) -> dict[str, int]:
    work.mkdir(exist_ok=True)
    target = work / "new.coart"
    args = _new_args(session, target)
    inputs = {p: p.read_bytes() for p in session[2].iterdir() if p.is_file()}
    durations = []
    for _ in range(3):                 # the fastest of three runs: kills land inside a run
        shutil.rmtree(target, ignore_errors=True)
        started = time.perf_counter()
        child = _cli_in_child(args)
        child.join()
        assert child.exitcode == 0
        durations.append(time.perf_counter() - started)
    duration = min(durations)
    rng = random.Random(7)
    seen = {"absent": 0, "complete": 0, "build left": 0}
    for _ in range(n_trials):
        shutil.rmtree(target, ignore_errors=True)
        child = _cli_in_child(args)
        time.sleep(rng.uniform(0.0, duration))
        os.kill(child.pid, signal.SIGKILL)
        child.join()
        others = sorted(p.name for p in work.iterdir() if p.name != target.name)
        assert all(o.startswith(".new.coart.new-") for o in others), others
        seen["build left"] += bool(others)
        if target.exists():
            Project.open(target, strict=True)          # whole, or not there at all
            seen["complete"] += 1
            continue
        seen["absent"] += 1
        rerun = _cli_in_child(args)
        rerun.join()
        assert rerun.exitcode == 0
        assert sorted(p.name for p in work.iterdir()) == [target.name]
        Project.open(target, strict=True)
    assert {p: p.read_bytes() for p in session[2].iterdir() if p.is_file()} == inputs
    return seen


def test_coart_new_killed_at_random_never_blocks_a_rerun(session, tmp_path):
    seen = run_new_kills(2, session, tmp_path / "work")
    assert seen["absent"] + seen["complete"] == 2


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_two_hundred_kills_during_coart_new(session, tmp_path):
    seen = run_new_kills(200, session, tmp_path / "work")
    print(f"200 kills during coart new: {seen}")
    assert seen["absent"] >= 60 and seen["build left"] >= 10
