"""OpenFace-2-layout CSV and JSON lines from analysis results: columns, ranges, timestamps."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from model.analysis import FrameResult, RegionState
from model.catalogue import N_MUSCLES, muscle_by_name
from model.openface import (ACTION_UNITS, AU_MUSCLES, HEADER, ExportError, OpenFaceWriter,
                            frame_confidence, openface_text, read_openface_csv, write_openface)
from tests.test_cli import coart, session, trained  # noqa: F401 (fixtures)

REQUIRED_AUS = ("AU01", "AU02", "AU04", "AU06", "AU09", "AU12", "AU15", "AU17", "AU45")


def _result(index, muscle=None, intensity=0.0, status="tracked", distance=0.2):
    state = np.zeros(N_MUSCLES, np.float32)
    regions = {"CR5": RegionState(-1, 0.0, distance), "CR8": RegionState(-1, 0.0, distance)}
    if muscle is not None:
        m = muscle_by_name(muscle).id
        state[m] = intensity
        regions["CR5"] = RegionState(m, intensity, distance)
    if status == "lost":
        regions = {n: RegionState(s.muscle, s.intensity, math.nan) for n, s in regions.items()}
    return FrameResult(index, state, status, regions)


def test_header_is_openface_2s_layout():
    assert HEADER[:5] == ("frame", "face_id", "timestamp", "confidence", "success")
    for au in REQUIRED_AUS:
        assert f"{au}_r" in HEADER and f"{au}_c" in HEADER
    intensities = [h for h in HEADER if h.endswith("_r")]
    presences = [h for h in HEADER if h.endswith("_c")]
    assert HEADER[5:] == tuple(intensities + presences)
    assert intensities == sorted(intensities)
    text = openface_text([_result(0)], 30.0)
    assert text.splitlines()[0] == ", ".join(HEADER)     # OpenFace separates with ", "


def test_every_muscle_has_an_action_unit():
    mapped = {m for muscles in AU_MUSCLES.values() for m in muscles}
    assert len(mapped) == N_MUSCLES


def test_values_ranges_timestamps_and_lost_frames(tmp_path):
    results = [_result(0), _result(1, "zygomatic_left", 0.5), _result(2, "zygomatic_right", 1.0),
               _result(3, "zygomatic_right", 1.0, status="lost"), _result(4, "mentalis", 0.25)]
    out = tmp_path / "of.csv"
    assert write_openface(out, results, 25.0) == 5
    header, rows = read_openface_csv(out)
    assert tuple(header) == HEADER
    col = {h: i for i, h in enumerate(header)}
    assert rows[:, col["frame"]].tolist() == [1, 2, 3, 4, 5]             # 1-based like OpenFace
    assert rows[:, col["timestamp"]] == pytest.approx([0.0, 0.04, 0.08, 0.12, 0.16])
    assert rows[:, col["success"]].tolist() == [1, 1, 1, 0, 1]
    assert rows[1, col["AU12_r"]] == pytest.approx(2.5) and rows[1, col["AU12_c"]] == 1.0
    assert rows[2, col["AU12_r"]] == pytest.approx(5.0)
    assert rows[0, col["AU12_c"]] == 0.0
    assert rows[3, col["AU12_r"]] == 0.0 and rows[3, col["confidence"]] == 0.0   # lost: nothing
    assert rows[4, col["AU17_r"]] == pytest.approx(1.25)
    r = [col[f"{au}_r"] for au in ACTION_UNITS]
    c = [col[f"{au}_c"] for au in ACTION_UNITS]
    assert ((rows[:, r] >= 0) & (rows[:, r] <= 5)).all()
    assert set(np.unique(rows[:, c])) <= {0.0, 1.0}
    assert ((rows[:, col["confidence"]] >= 0) & (rows[:, col["confidence"]] <= 1)).all()


def test_confidence_falls_with_distance_and_registration():
    near, far = _result(0, distance=0.1), _result(0, distance=1.0)
    assert frame_confidence(near) > frame_confidence(far) > 0
    assert frame_confidence(_result(0, distance=0.1, status="redetected")) < frame_confidence(near)
    assert frame_confidence(_result(0, status="lost")) == 0.0


def test_json_lines_carry_the_same_fields(tmp_path):
    out = tmp_path / "of.jsonl"
    write_openface(out, [_result(0), _result(1, "corrugator", 0.75)], 30.0, "json")
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(lines) == 2
    assert set(HEADER) <= set(lines[1])
    assert lines[1]["frame"] == 2 and lines[1]["AU04_r"] == pytest.approx(3.75)
    assert lines[1]["timestamp"] == pytest.approx(1 / 30, abs=1e-6)
    assert lines[1]["muscles"]["corrugator"] == pytest.approx(0.75)
    assert lines[1]["led_status"] == "tracked"


def test_bad_format_or_rate():
    import io
    with pytest.raises(ExportError, match="unknown analysis export format"):
        OpenFaceWriter(io.StringIO(), 30.0, "xml")
    with pytest.raises(ExportError, match="positive frame rate"):
        OpenFaceWriter(io.StringIO(), 0.0)


def test_analyze_format_openface_and_json(session, trained, tmp_path):
    folder, _ = session
    states, of, jl = tmp_path / "states.csv", tmp_path / "of.csv", tmp_path / "of.jsonl"
    assert coart("analyze", trained, folder / "perf.mp4", "--out", states).returncode == 0
    out = coart("analyze", trained, folder / "perf.mp4", "--out", of, "--format", "openface")
    assert out.returncode == 0, out.stderr
    out = coart("analyze", trained, folder / "perf.mp4", "--out", jl, "--format", "json")
    assert out.returncode == 0, out.stderr
    state_rows = list(csv.reader(states.open()))[1:]
    header, rows = read_openface_csv(of)
    col = {h: i for i, h in enumerate(header)}
    assert len(rows) == len(state_rows) == 60
    assert rows[:, col["timestamp"]] == pytest.approx(np.arange(60) / 30.0, abs=6e-4)
    smile = np.array([max(float(r[10]), float(r[11])) for r in state_rows])
    tracked = rows[:, col["success"]] == 1
    assert rows[tracked, col["AU12_r"]] == pytest.approx(5 * smile[tracked], abs=0.006)
    assert (rows[:, col["confidence"]] > 0).any()
    lines = jl.read_text().splitlines()
    assert len(lines) == 60 and json.loads(lines[0])["frame"] == 1
