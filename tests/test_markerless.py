"""Markerless registration (model/markerless.py) on the photographed face of tests/realface.py,
rendered without the LED glasses: pose recovery on rigid points, expressions that must not move
it, occlusion -> lost -> re-acquisition, projects and the CLI."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from app.cli import main as coart_main
from model.catalogue import GESTURES, N_MUSCLES, muscles_of_gesture
from model.errors import ProjectLoadError
from model.frames import write_video
from model.markerless import (EXTRA_KEY, FaceReference, MarkerlessRegistrar, NoFaceError,
                              lighting_invariant, markerless_registrar)
from model.project import Project
from model.regions import Template
from model.registration import registrar_for, track_frames
from model.synth import HeadPose
from tests.realface import FaceRig, Light


@pytest.fixture(scope="module")
def rig():
    return FaceRig(glasses=False)


@pytest.fixture(scope="module")
def reference(rig):
    return FaceReference.from_neutral(rig.render(np.zeros(N_MUSCLES)), Template.from_dict(rig.regions()))


def true_points(points: np.ndarray, pose: HeadPose) -> np.ndarray:
    """Where neutral-frame points are in a frame of the rig at `pose`."""
    A = FaceRig._pose_matrix(pose)
    return points @ A[:, :2].T + A[:, 2]


def rigid_points(rig, reference) -> np.ndarray:
    """Checkpoints on rigid parts: the face box's corners and the hair line / face outline
    points the registrar tracks."""
    return np.concatenate([reference.points, reference.features.astype(np.float64)])


def mapped(registration, reference, points):
    """`points` of the neutral frame mapped into the frame by a registration's four points
    (the registration's similarity, recovered from them)."""
    A, _ = cv2.estimateAffinePartial2D(reference.points.astype(np.float32),
                                       registration.points.astype(np.float32), method=cv2.LMEDS)
    return points @ A[:, :2].T + A[:, 2]


def test_a_rotating_translating_head_is_registered_to_the_neutral_frame_within_half_a_pixel(rig, reference):
    rng = np.random.default_rng(3)
    registrar = MarkerlessRegistrar(reference)
    checkpoints = rigid_points(rig, reference)
    n = 60
    t = np.arange(n) / n
    poses = [HeadPose(4.0 * np.sin(2 * np.pi * s), 6.0 * np.sin(2 * np.pi * s + 1),
                      -4.0 * np.sin(4 * np.pi * s), 1.0 + 0.03 * np.sin(2 * np.pi * s + 2)) for s in t]
    worst = 0.0
    for i, pose in enumerate(poses):
        # a light that dims and turns to one side as the head moves, and camera noise
        light = Light(1.0 - 0.25 * t[i], 0.2 * t[i], -0.08 * t[i])
        r = registrar.update(rig.render(np.zeros(N_MUSCLES), pose, light, rng, 2.5))
        assert r.status in ("tracked", "redetected") and r.points is not None, i
        assert 0.0 < r.confidence <= 1.0
        worst = max(worst, np.abs(mapped(r, reference, checkpoints) - true_points(checkpoints, pose)).max())
    assert worst < 0.5, worst


def test_registration_is_to_the_neutral_frame_not_chained(rig, reference):
    """Away and back: the neutral pose is registered as exactly as the first frame (no drift)."""
    registrar = MarkerlessRegistrar(reference)
    neutral = rig.render(np.zeros(N_MUSCLES))
    first = registrar.update(neutral)
    for k in range(1, 40):
        registrar.update(rig.render(np.zeros(N_MUSCLES), HeadPose(0.1 * k, 0.15 * k, 0.1 * k, 1.0)))
    back = registrar.update(neutral)
    assert np.abs(first.points - reference.points).max() < 0.05
    assert np.abs(back.points - reference.points).max() < 0.05


@pytest.mark.parametrize("gesture", GESTURES)
def test_an_expression_does_not_move_the_registration(rig, reference, gesture):
    state = np.zeros(N_MUSCLES)
    state[list(muscles_of_gesture(gesture))] = 1.0
    pose = HeadPose(2.0, 3.0, -2.0, 1.02)
    registrar = MarkerlessRegistrar(reference)
    calm = registrar.update(rig.render(np.zeros(N_MUSCLES), pose))
    moved = registrar.update(rig.render(state, pose))
    assert moved.status == "tracked"
    assert np.abs(moved.points - calm.points).max() < 0.2, gesture
    assert np.abs(moved.points - true_points(reference.points, pose)).max() < 0.3, gesture


def test_a_covered_face_is_lost_and_the_next_visible_frame_reacquires(rig, reference):
    registrar = MarkerlessRegistrar(reference)
    pose = HeadPose(1.5, 2.0, 1.0, 1.0)
    assert registrar.update(rig.render(np.zeros(N_MUSCLES), pose)).status in ("tracked", "redetected")
    frame = rig.render(np.zeros(N_MUSCLES), pose)
    x, y, w, h = reference.face
    covered = frame.copy()
    covered[max(y - 60, 0):y + h + 40, max(x - 40, 0):x + w + 40] = 96   # a flat card
    textured = frame.copy()
    noise = np.random.default_rng(0).integers(0, 256, textured.shape).astype(np.uint8)
    textured[:, :] = cv2.GaussianBlur(noise, (0, 0), 2.0)                # a textured cloth
    for blocked in (covered, textured):
        r = registrar.update(blocked)
        assert r.status == "lost" and r.points is None and r.confidence == 0.0
    later = HeadPose(2.5, 4.0, 2.0, 1.01)   # the head moved while it was hidden
    r = registrar.update(rig.render(np.zeros(N_MUSCLES), later))
    assert r.status == "redetected"
    assert np.abs(r.points - true_points(reference.points, later)).max() < 0.3
    assert registrar.update(rig.render(np.zeros(N_MUSCLES), later)).status == "tracked"


def test_after_a_long_absence_the_face_is_found_again_far_from_where_it_was(rig, reference):
    registrar = MarkerlessRegistrar(reference)
    registrar.update(rig.render(np.zeros(N_MUSCLES)))
    blank = np.full((240, 320), 110, np.uint8)
    for _ in range(7):
        assert registrar.update(blank).status == "lost"
    far = HeadPose(-3.0, 25.0, 12.0, 0.95)
    statuses = [registrar.update(rig.render(np.zeros(N_MUSCLES), far)) for _ in range(6)]
    found = [r for r in statuses if r.points is not None]
    assert found, [r.status for r in statuses]
    assert np.abs(found[-1].points - true_points(reference.points, far)).max() < 0.5


def test_lighting_invariant_image_ignores_a_smooth_gain(rig):
    face = rig.render(np.zeros(N_MUSCLES))
    dimmed = rig.render(np.zeros(N_MUSCLES), lighting=Light(0.7, 0.2, -0.1))
    a = lighting_invariant(face).astype(float)
    b = lighting_invariant(dimmed).astype(float)
    raw = np.abs(face.astype(float) - dimmed.astype(float))[40:200, 60:260].mean()
    assert np.abs(a - b)[40:200, 60:260].mean() < 0.1 * raw


def test_no_face_in_the_neutral_frame_is_a_clear_error():
    blank = np.full((240, 320), 120, np.uint8)
    with pytest.raises(NoFaceError, match="no face found in the neutral frame"):
        FaceReference.from_neutral(blank)


# ----------------------------------------------------------------------------- projects and CLI

@pytest.fixture(scope="module")
def session_files(rig, tmp_path_factory):
    folder = tmp_path_factory.mktemp("markerless")
    rng = np.random.default_rng(5)
    poses = [HeadPose(0.1 * i, 0.2 * i, -0.1 * i, 1.0) for i in range(20)]
    frames = np.stack([rig.render(np.zeros(N_MUSCLES), p, Light(), rng, 1.5) for p in poses])
    write_video(folder / "calib.mp4", frames, 30.0)
    (folder / "regions.json").write_text(json.dumps(rig.regions()), encoding="utf-8")
    write_video(folder / "blank.mp4", np.full((5, 240, 320), 100, np.uint8), 30.0)
    return folder, poses


def test_a_markerless_project_keeps_its_method_and_registers_its_video(session_files, tmp_path):
    folder, poses = session_files
    project = Project.create(tmp_path / "p.coart", folder / "calib.mp4",
                             regions=folder / "regions.json", registration="markerless")
    assert project.settings["registration"] == "markerless"
    assert project.extra[EXTRA_KEY]["neutral_frame"] == 0
    reopened = Project.open(tmp_path / "p.coart")
    assert reopened.settings["registration"] == "markerless"
    registrar = registrar_for(reopened)
    assert isinstance(registrar, MarkerlessRegistrar) and registrar.method == "markerless"
    source = reopened.training_source()
    try:
        track = track_frames(registrar, iter(source), count=len(source))
    finally:
        source.close()
    assert track.lost() == 0 and track.statuses[1:] == ["tracked"] * (len(track) - 1)
    assert np.abs(track.points[0] - reopened.led_reference).max() < 0.05
    for i, pose in enumerate(poses):
        assert np.abs(track.points[i] - true_points(reopened.led_reference, pose)).max() < 0.5, i
    # the same reference whoever builds it (the GUI, training, analysis)
    assert np.allclose(markerless_registrar(reopened).reference.features, registrar.reference.features)


def test_a_project_with_an_unknown_registration_does_not_open(session_files, tmp_path):
    folder, _ = session_files
    Project.create(tmp_path / "p.coart", folder / "calib.mp4", regions=folder / "regions.json",
                   registration="markerless")
    manifest = tmp_path / "p.coart" / "project.json"
    doc = json.loads(manifest.read_text(encoding="utf-8"))
    doc["document"]["settings"]["registration"] = "telepathy"
    manifest.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ProjectLoadError, match="registration must be one of leds, markerless"):
        Project.open(tmp_path / "p.coart")


def test_cli_new_markerless_without_a_face_is_one_line_and_exit_2(session_files, tmp_path, capsys):
    folder, _ = session_files
    code = coart_main(["new", str(tmp_path / "p.coart"), "--video", str(folder / "blank.mp4"),
                       "--registration", "markerless"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert "no face found in neutral frame 0 of" in err and "blank.mp4" in err
    assert not (tmp_path / "p.coart").exists()


def test_cli_new_markerless_creates_the_project(session_files, tmp_path, capsys):
    folder, _ = session_files
    code = coart_main(["new", str(tmp_path / "p.coart"), "--video", str(folder / "calib.mp4"),
                       "--regions", str(folder / "regions.json"), "--registration", "markerless"])
    assert code == 0, capsys.readouterr().err
    assert Project.open(tmp_path / "p.coart").settings["registration"] == "markerless"


def test_new_project_in_the_studio_offers_markerless_registration(qtbot, session_files, tmp_path):
    from app.window import Dialogs, MainWindow
    from model.settings import AppSettings

    folder, _ = session_files
    target = tmp_path / "studio.coart"

    class Answers(Dialogs):
        asked_registration = 0

        def open_file(self, parent, title, file_filter):
            return folder / "calib.mp4"

        def choose_registration(self, parent):
            self.asked_registration += 1
            return "markerless"

        def save_project_path(self, parent, start):
            return target

        def ask_save_changes(self, parent, name):
            return "discard"

        def show_error(self, parent, title, message):
            raise AssertionError(f"{title}: {message}")

    win = MainWindow(AppSettings(), dialogs=Answers())
    qtbot.addWidget(win)
    win.new_project()
    qtbot.waitUntil(lambda: win.project is not None, timeout=20000)
    assert win.dialogs.asked_registration == 1
    assert win.project.settings["registration"] == "markerless"
    assert Project.open(target).settings["registration"] == "markerless"


@pytest.mark.timeout(180)
def test_cli_markerless_new_train_analyze_recognises_a_performance_without_glasses(rig, tmp_path):
    """Training and analysis register through the project's registrar: the glasses-free face
    through `coart new --registration markerless`, `train`, `analyze`, scored like the LEDs."""
    from model.analysis import read_states_csv
    from tests.bench_realface import coart, lost_frames, score
    from tests.realface import calibration, performance, write_bench_files

    calib = calibration(rig, seed=0, reps=3)
    perf = performance(rig, seed=1, n_frames=240)
    files = write_bench_files(tmp_path, rig, calib, perf)
    project, out = tmp_path / "face.coart", tmp_path / "states.csv"
    coart("new", project, "--video", files["TRAIN.mp4"], "--labels", files["labels.json"],
          "--regions", files["regions.json"], "--registration", "markerless")
    coart("train", project)
    coart("analyze", project, files["PERF.mp4"], "--out", out)
    _, states = read_states_csv(out)
    figures = score(states, perf.truth, lost_frames(out))
    assert figures["lost"] == 0
    assert figures["accuracy"] >= 0.95 and figures["mae"] <= 0.08, figures
