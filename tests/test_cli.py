"""`coart new/train/analyze` end to end on a short synthetic session, and every bad input of
DESIGN §5 giving one line on stderr, a non-zero exit and no traceback."""
from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from model.frames import write_video
from model.synth import make_calibration_session, make_performance

ROOT = Path(__file__).resolve().parents[1]


def coart_subprocess(*args, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, env=env or os.environ.copy(), timeout=300)


def coart(*args) -> subprocess.CompletedProcess:
    """`coart ARGS` in this process (the same main() as the console script, without paying for
    an interpreter start per call); stderr/stdout captured like a subprocess."""
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main([str(a) for a in args])
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def assert_one_line_error(out: subprocess.CompletedProcess, *needles: str) -> None:
    assert out.returncode == 2, out.stdout + out.stderr   # bad input: exit 2 (README)
    assert "Traceback" not in out.stderr, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, out.stderr
    for n in needles:
        assert n.lower() in lines[0].lower(), lines[0]


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    s = make_calibration_session(seed=0, reps=2)
    video = folder / "calib.mp4"
    write_video(video, s.frames, 30.0)
    (folder / "labels.json").write_text(json.dumps(s.labels))
    (folder / "regions.json").write_text(json.dumps(s.regions))
    perf = make_performance(seed=5, n_frames=60)
    write_video(folder / "perf.mp4", perf.frames, 30.0)
    return folder, len(s.frames)


@pytest.fixture(scope="module")
def trained(session):
    folder, _ = session
    project = folder / "actor.coart"
    out = coart("new", project, "--video", folder / "calib.mp4", "--labels", folder / "labels.json",
                "--regions", folder / "regions.json")
    assert out.returncode == 0, out.stderr
    out = coart("train", project)
    assert out.returncode == 0, out.stderr
    return project


def test_new_train_analyze_writes_one_row_per_frame(session, trained, tmp_path):
    folder, _ = session
    states = tmp_path / "states.csv"
    out = coart("analyze", trained, folder / "perf.mp4", "--out", states)
    assert out.returncode == 0, out.stderr
    rows = list(csv.reader(states.open()))
    assert rows[0][:17] == ["frame"] + [f"m{i}" for i in range(16)]
    assert len(rows) == 1 + 60
    values = np.array([[float(v) for v in r[1:17]] for r in rows[1:]])
    assert ((values >= 0) & (values <= 1)).all()
    assert values.any(), "a performance with gestures gave all-neutral states"


def test_new_refuses_to_overwrite_without_force(session, trained):
    folder, _ = session
    out = coart("new", trained, "--video", folder / "calib.mp4")
    assert_one_line_error(out, "already exists")


def test_missing_video(tmp_path):
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", tmp_path / "nope.mp4"),
                          "nope.mp4")
    assert not (tmp_path / "p.coart").exists()


def test_unreadable_video(tmp_path):
    bad = tmp_path / "garbage.mp4"
    bad.write_bytes(os.urandom(5000))
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", bad), "garbage.mp4")
    assert not (tmp_path / "p.coart").exists()


def test_leds_not_found(tmp_path):
    dark = tmp_path / "dark.mp4"
    write_video(dark, np.full((5, 240, 320), 40, np.uint8), 30.0)
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", dark), "LED")
    assert not (tmp_path / "p.coart").exists()


def test_untrained_region(session, tmp_path):
    folder, _ = session
    project = tmp_path / "untrained.coart"
    assert coart("new", project, "--video", folder / "calib.mp4", "--labels", folder / "labels.json",
                 "--regions", folder / "regions.json").returncode == 0
    assert_one_line_error(coart("analyze", project, folder / "perf.mp4", "--out", tmp_path / "s.csv"),
                          "untrained")
    assert not (tmp_path / "s.csv").exists()


def _labels_with(folder: Path, tmp_path: Path, **change) -> Path:
    labels = json.loads((folder / "labels.json").read_text())
    labels["segments"][0].update(change)
    path = tmp_path / "labels_bad.json"
    path.write_text(json.dumps(labels))
    return path


def test_labels_naming_an_unknown_gesture(session, tmp_path):
    folder, _ = session
    bad = _labels_with(folder, tmp_path, gesture="yawn")
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", folder / "calib.mp4",
                                "--labels", bad), "yawn")


def test_labels_past_the_end(session, tmp_path):
    folder, n = session
    bad = _labels_with(folder, tmp_path, end=n + 50)
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", folder / "calib.mp4",
                                "--labels", bad), str(n + 50))


def test_polygon_outside_the_frame(session, tmp_path):
    folder, _ = session
    regions = json.loads((folder / "regions.json").read_text())
    regions["regions"][0]["polygon"][0] = [400, 20]
    bad = tmp_path / "regions_bad.json"
    bad.write_text(json.dumps(regions))
    assert_one_line_error(coart("new", tmp_path / "p.coart", "--video", folder / "calib.mp4",
                                "--regions", bad), regions["regions"][0]["name"])


def test_corrupt_project_from_the_console_script(tmp_path):
    project = tmp_path / "broken.coart"
    project.mkdir()
    (project / "project.json").write_text('{"format": "coart-pro')
    before = (project / "project.json").read_bytes()
    assert_one_line_error(coart_subprocess("train", project), "project.json")
    assert (project / "project.json").read_bytes() == before


def test_demo_without_display_points_to_headless_commands():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    out = coart_subprocess("--demo", env=env)
    assert out.returncode != 0
    assert "no display" in out.stderr.lower()
    assert "coart bench" in out.stderr and "make test" in out.stderr
    assert "Traceback" not in out.stderr


def test_train_validate_prints_cross_validated_accuracy_per_cr(session, trained):
    out = coart("train", trained, "--validate", "--region", "CR5")
    assert out.returncode == 0, out.stderr
    line = next(ln for ln in out.stderr.splitlines() if ln.startswith("CR5:"))
    assert "cross-validated accuracy" in line
    accuracy = float(line.split("cross-validated accuracy ")[1].split(",")[0])
    assert 0.5 < accuracy <= 1.0


# ---- registration (issue 9): --seed-leds, coart track ------------------------------------------

@pytest.fixture(scope="module")
def hidden_led_session(tmp_path_factory):
    """The synthetic actor's calibration with the top-right LED hidden on its first 4 frames
    (the neutral frame among them), and a performance whose LEDs are all off on frames 20-39."""
    folder = tmp_path_factory.mktemp("seeds")
    s = make_calibration_session(seed=0, reps=2)
    leds = s.leds[0]
    frames = s.frames.copy()
    for i in range(4):
        frames[i] = _cover(frames[i], s.leds[i][[1]])
    write_video(folder / "calib.mp4", frames, 30.0)
    (folder / "labels.json").write_text(json.dumps(s.labels))
    (folder / "regions.json").write_text(json.dumps(s.regions))
    perf = make_performance(seed=5, n_frames=60)
    dark = perf.frames.copy()
    for i in range(20, 40):
        dark[i] = _cover(dark[i], perf.leds[i])
    write_video(folder / "perf.mp4", dark, 30.0)
    return folder, leds


def _cover(img: np.ndarray, points: np.ndarray) -> np.ndarray:
    """`img` with the LEDs at `points` painted over by the skin around them."""
    import cv2
    out = img.copy()
    for x, y in np.asarray(points, float).reshape(-1, 2):
        x, y = int(round(x)), int(round(y))
        ring = img[max(y - 18, 0):y + 19, max(x - 18, 0):x + 19]
        cv2.circle(out, (x, y), 14, int(np.percentile(ring, 20)), -1)
    return out


def test_new_without_seeds_names_the_nearest_frame_and_the_option(hidden_led_session, tmp_path):
    folder, _ = hidden_led_session
    out = coart("new", tmp_path / "p.coart", "--video", folder / "calib.mp4",
                "--labels", folder / "labels.json")
    assert_one_line_error(out, "neutral frame 0", "found in frame 4", "--seed-leds")
    assert not (tmp_path / "p.coart").exists()


def test_new_with_seed_leds_creates_the_project_and_track_reports_every_frame(hidden_led_session,
                                                                            tmp_path):
    from model.project import Project
    folder, leds = hidden_led_session
    project = tmp_path / "p.coart"
    clicks = " ".join(f"{x + 1.5:.1f},{y - 1.0:.1f}" for x, y in leds)
    out = coart("new", project, "--video", folder / "calib.mp4", "--labels", folder / "labels.json",
                "--regions", folder / "regions.json", "--seed-leds", clicks)
    assert out.returncode == 0, out.stderr
    opened = Project.open(project)
    np.testing.assert_allclose(opened.led_reference[[0, 2, 3]], leds[[0, 2, 3]], atol=0.5)
    assert list(opened.led_seeds()) == [0]
    status = tmp_path / "status.csv"
    out = coart("track", project, folder / "calib.mp4", "--out", status)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(status.open()))
    assert list(rows[0]) == ["frame", "status", "confidence"] + [f"{a}{k}" for k in range(4) for a in "xy"]
    assert [r["status"] for r in rows[:4]] == ["lost"] * 4       # the hidden LED
    assert rows[0]["x0"] == "" and all(r["status"] != "lost" for r in rows[4:])
    perf_status = tmp_path / "perf_status.csv"
    assert coart("track", project, folder / "perf.mp4", "--out", perf_status).returncode == 0
    statuses = [r["status"] for r in csv.DictReader(perf_status.open())]
    assert [i for i, s in enumerate(statuses) if s == "lost"] == list(range(20, 40))


def test_bad_seed_leds_and_a_track_output_inside_the_project(hidden_led_session, trained, tmp_path):
    folder, _ = hidden_led_session
    out = coart("new", tmp_path / "p.coart", "--video", folder / "calib.mp4", "--seed-leds", "1,2 3,4")
    assert_one_line_error(out, "four x,y")
    assert not (tmp_path / "p.coart").exists()
    out = coart("track", trained, folder / "perf.mp4", "--out", trained / "status.csv")
    assert_one_line_error(out, "inside the project")
def test_cli_method_choices_are_the_engines():
    from app.cli import build_parser
    from model.training import METHODS
    train = build_parser()._subparsers._group_actions[0].choices["train"]
    method = next(a for a in train._actions if a.dest == "method")
    assert tuple(method.choices) == METHODS


def test_analyze_smooth_applies_the_projects_puppet_settings(session, trained, tmp_path):
    import shutil
    from model.catalogue import MUSCLES
    from model.project import Project
    folder, _ = session
    project_path = tmp_path / "puppet.coart"
    shutil.copytree(trained, project_path)
    project = Project.open(project_path, lock=True)
    step = [[0, 0], [0.01, 1], [1, 1]]              # any active muscle goes to 1
    project.set_setting("puppet", {"curves": {m.name: step for m in MUSCLES}})
    project.save()
    project.close()
    plain, smooth = tmp_path / "plain.csv", tmp_path / "smooth.csv"
    assert coart("analyze", project_path, folder / "perf.mp4", "--out", plain).returncode == 0
    out = coart("analyze", project_path, folder / "perf.mp4", "--out", smooth, "--smooth")
    assert out.returncode == 0, out.stderr

    def values(path):
        rows = list(csv.reader(path.open()))[1:]
        return np.array([[float(v) for v in r[1:17]] for r in rows])
    a, b = values(plain), values(smooth)
    assert (a > 0.02).any() and not np.array_equal(a, b)
    np.testing.assert_allclose(b[a > 0.02], 1.0, atol=1e-3)
    assert ((a == 0) == (b == 0)).all()
