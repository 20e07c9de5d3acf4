"""The per-user cache of the Analyzer's folded projections (model.fold_cache): a second
analyzer of the same models loads them, the same bits and states; anything the fold reads
changes the key; a damaged entry or an unwritable folder only costs the fold again."""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np
import pytest

import model.analysis as analysis
from model import fold_cache
from model.bench import _load_frames
from model.demo import ensure_demo
from model.demo_project import ensure_demo_project
from model.project import Project


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("COART_CACHE_DIR", str(folder))
    return folder / fold_cache.FOLDS_FOLDER


@pytest.fixture(scope="module")
def demo():
    project = Project.open(ensure_demo_project())
    return project, _load_frames(ensure_demo().performance_video, 40, tuple(project.template.frame_size))


def _folds_counted(monkeypatch) -> list:
    calls = []
    fold = analysis._fold_descriptor
    monkeypatch.setattr(analysis, "_fold_descriptor", lambda *a: calls.append(1) or fold(*a))
    return calls


def _states(analyzer, frames):
    return [(r.state.tobytes(), [(s.muscle, s.intensity, s.distance) for s in r.regions.values()])
            for r in analyzer.analyze_source(frames)]


def test_a_second_analyzer_loads_the_folds_with_the_same_bits_and_states(demo, cache, monkeypatch):
    project, frames = demo
    calls = _folds_counted(monkeypatch)
    folded = project.analyzer()
    assert len(calls) == len(project.template.regions) and len(list(cache.glob("*.npz"))) == 1
    loaded = project.analyzer()
    assert len(calls) == len(project.template.regions)   # nothing folded again
    for a, b in zip(folded.classifier._projecting, loaded.classifier._projecting):
        assert a[0].tobytes() == b[0].tobytes() and a[1] == b[1]
    assert [(p, s) for p, _, s in folded._rectangles] == [(p, s) for p, _, s in loaded._rectangles]
    assert _states(folded, frames) == _states(loaded, frames)


def test_what_the_fold_reads_changes_the_key(demo):
    project, _ = demo
    template, models = project.template, [project.models[n] for n in project.template.names()]
    descriptor = project.analyzer().descriptor
    key = fold_cache.fold_key(models, template.regions, descriptor)
    assert key == fold_cache.fold_key(models, template.regions, descriptor)
    changed_m = models[0].M.copy()
    changed_m[0, 0] = np.nextafter(changed_m[0, 0], np.inf)
    keys = {fold_cache.fold_key([dataclasses.replace(models[0], M=changed_m), *models[1:]],
                                template.regions, descriptor)}
    moved = dataclasses.replace(template.regions[0], polygon=template.regions[0].polygon + 0.25)
    keys.add(fold_cache.fold_key(models, [moved, *template.regions[1:]], descriptor))
    for field, value in (("feather_width", descriptor.feather_width + 1), ("blur", descriptor.blur + 0.5),
                         ("laplacian_ksize", 5)):
        other = analysis.Descriptor(descriptor.normaliser.reference_leds, template,
                                    **{"laplacian_ksize": descriptor.laplacian_ksize,
                                       "blur": descriptor.blur,
                                       "feather_width": descriptor.feather_width, field: value})
        keys.add(fold_cache.fold_key(models, template.regions, other))
    assert key not in keys and len(keys) == 5


@pytest.mark.parametrize("damage", ["garbage", "other shapes", "truncated"])
def test_a_damaged_entry_is_folded_again_and_replaced(demo, cache, monkeypatch, damage):
    project, frames = demo
    expected = _states(project.analyzer(), frames)
    (entry,) = cache.glob("*.npz")
    if damage == "garbage":
        entry.write_bytes(b"PK\x03\x04 not an archive")
    elif damage == "other shapes":
        arrays = dict(np.load(entry, allow_pickle=False))
        arrays["projections"] = arrays["projections"][:-7]
        with open(entry, "wb") as f:
            np.savez(f, **arrays)
    else:
        entry.write_bytes(entry.read_bytes()[:5000])
    calls = _folds_counted(monkeypatch)
    assert _states(project.analyzer(), frames) == expected
    assert len(calls) == len(project.template.regions)
    calls.clear()
    project.analyzer()
    assert not calls   # the entry was written again


def test_an_unwritable_cache_folder_only_costs_the_fold(demo, tmp_path, monkeypatch):
    project, frames = demo
    blocked = tmp_path / "not a folder"
    blocked.write_text("a file where the cache folder would be")
    monkeypatch.setenv("COART_CACHE_DIR", str(blocked))
    calls = _folds_counted(monkeypatch)
    first, second = project.analyzer(), project.analyzer()
    assert len(calls) == 2 * len(project.template.regions)
    assert _states(first, frames) == _states(second, frames)


def test_only_the_newest_entries_are_kept(cache, monkeypatch):
    monkeypatch.setattr(fold_cache, "KEEP_ENTRIES", 3)
    folded = []
    fold = [((slice(0, 2), slice(1, 3)), np.ones((2, 4), np.float32))]

    def cached(i):
        return fold_cache.cached_folds(f"{i:040x}", [2], lambda: folded.append(i) or fold)
    for i in range(3):
        cached(i)
        os.utime(cache / f"{i:040x}.npz", ns=(i * 10 ** 9, i * 10 ** 9))   # long ago
    leftover, fresh = cache / f".{1:040x}.npz.x.tmp", cache / f".{2:040x}.npz.y.tmp"
    for temporary, age_s in ((leftover, 3600), (fresh, 1)):
        temporary.write_bytes(b"a write cut short")
        when = (time.time() - age_s) * 1e9
        os.utime(temporary, ns=(int(when), int(when)))
    cached(0)   # a hit: used again now
    cached(9)   # a new entry: the least recently used one goes, and the old leftover
    assert folded == [0, 1, 2, 9]
    assert sorted(p.stem for p in cache.glob("*.npz")) == [f"{i:040x}" for i in (0, 2, 9)]
    assert fresh.exists() and not leftover.exists()   # a write under way is left alone
