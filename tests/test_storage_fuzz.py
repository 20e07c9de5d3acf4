"""Loader fuzz: whatever is on disk, the only exception that escapes loading is ProjectLoadError."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from model import storage
from model.errors import ProjectLoadError
from tests.storage_helpers import make_plain_project

JSON_LEAVES = st.one_of(
    st.none(), st.booleans(), st.text(max_size=30),
    st.integers(min_value=-(10 ** 30), max_value=10 ** 30),
    st.sampled_from([10 ** 400, -1, 0, 2 ** 63, "../../etc/passwd", "/abs/path", "models/",
                     "0" * 64, "models/CR0.npz", "media/../x", "models/\\x.npz", ""]),
    st.floats(allow_nan=True, allow_infinity=True),
)
JSON_VALUES = st.recursive(JSON_LEAVES, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=10), inner, max_size=4)),
    max_leaves=12)


def _paths(obj, prefix=()):
    """Every (path into the JSON tree) of ``obj``, so a mutation can target any field."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _paths(v, prefix + (i,))


def _mutated_json(manifest: dict, data) -> bytes:
    tree = json.loads(json.dumps(manifest))
    paths = list(_paths(tree))[1:]
    for _ in range(data.draw(st.integers(1, 3), label="n mutations")):
        path = data.draw(st.sampled_from(paths), label="field")
        parent = tree
        try:
            for step in path[:-1]:
                parent = parent[step]
            if data.draw(st.booleans(), label="delete") and isinstance(parent, dict):
                parent.pop(path[-1], None)
            else:
                parent[path[-1]] = data.draw(JSON_VALUES, label="value")
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this field
    text = json.dumps(tree, allow_nan=True)
    if data.draw(st.booleans(), label="huge number"):
        text = text.replace('"size": ', '"size": 1' + "9" * 5000, 1)
    return text.encode()


def manifest_variant(original: bytes, data) -> bytes:
    kind = data.draw(st.sampled_from(["truncate", "random", "flip", "json", "json", "json"]),
                     label="kind")
    if kind == "truncate":
        return original[:data.draw(st.integers(0, len(original) - 1), label="cut")]
    if kind == "random":
        return data.draw(st.binary(max_size=400), label="bytes")
    if kind == "flip":
        buf = bytearray(original)
        for _ in range(data.draw(st.integers(1, 8), label="n flips")):
            i = data.draw(st.integers(0, len(buf) - 1), label="at")
            buf[i] = data.draw(st.integers(0, 255), label="byte")
        return bytes(buf)
    return _mutated_json(json.loads(original), data)


def damage_assets(folder: Path, data) -> None:
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.name != "project.json")
    for path in files:
        action = data.draw(st.sampled_from(["keep", "keep", "delete", "truncate", "garbage"]),
                           label=f"asset {path.name}")
        if action == "delete":
            path.unlink()
        elif action == "truncate":
            path.write_bytes(path.read_bytes()[:data.draw(st.integers(0, 200), label="cut")])
        elif action == "garbage":
            path.write_bytes(data.draw(st.binary(max_size=300), label="garbage"))


def fuzz_loader(tmp_path: Path, n_examples: int) -> int:
    pristine = tmp_path / "pristine.coart"
    make_plain_project(pristine, seed=4)
    original = (pristine / "project.json").read_bytes()
    ran = []

    @settings(max_examples=n_examples, deadline=None, database=None)
    @given(data=st.data())
    def check(data):
        folder = tmp_path / "p.coart"
        shutil.rmtree(folder, ignore_errors=True)
        shutil.copytree(pristine, folder)
        if data.draw(st.booleans(), label="mutate manifest"):
            (folder / "project.json").write_bytes(manifest_variant(original, data))
        damage_assets(folder, data)
        ran.append(1)
        try:
            loaded = storage.load_project(folder)
            for key in loaded.assets:
                loaded.read_arrays(key)
        except ProjectLoadError as err:
            assert str(err)

    check()
    return len(ran)


def test_loader_fuzz_only_raises_project_load_error(tmp_path):
    assert fuzz_loader(tmp_path, 200) == 200


@pytest.mark.slow
def test_loader_fuzz_ten_thousand_cases_only_raise_project_load_error(tmp_path):
    assert fuzz_loader(tmp_path, 10_000) == 10_000
