"""From the command line: a broken project is one line naming the file, non-zero, no traceback."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from app.cli import main

GOLDEN = Path(__file__).parent / "fixtures" / "project_format_1.coart"


@pytest.fixture
def project(tmp_path) -> Path:
    path = tmp_path / "p.coart"
    shutil.copytree(GOLDEN, path)
    return path


def run(capsys, *argv) -> tuple[int, list[str]]:
    code = main([str(a) for a in argv])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    return code, lines


def test_train_on_a_truncated_manifest_prints_one_line_naming_it(project, capsys):
    manifest = project / "project.json"
    manifest.write_bytes(manifest.read_bytes()[:100])
    code, lines = run(capsys, "train", project)
    assert code == 2 and len(lines) == 1
    assert str(manifest) in lines[0] and "truncated" in lines[0]
    assert "Traceback" not in lines[0]


def test_analyze_with_a_garbage_model_file_prints_one_line_naming_it(project, capsys):
    model = next((project / "models").glob("CR5.*.npz"))
    model.write_bytes(b"garbage")
    video = next((project / "media").iterdir())
    code, lines = run(capsys, "analyze", project, video, "--out", project.parent / "s.csv")
    assert code == 2 and len(lines) == 1
    assert str(model) in lines[0] and "CR5" in lines[0]


def test_train_with_a_garbage_model_file_prints_one_line_naming_it(project, capsys):
    model = next((project / "models").glob("CR5.*.npz"))
    model.write_bytes(b"garbage")
    code, lines = run(capsys, "train", project)
    assert code == 2 and len(lines) == 1
    assert str(model) in lines[0] and "Traceback" not in lines[0]
    assert model.read_bytes() == b"garbage", "a refused train must not touch the project"
