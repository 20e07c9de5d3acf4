"""The editing rules live in the model (Project methods) and hold without Qt, for the studio's
undo commands, the scripting API and the CLI alike."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from model.editing import copy_template
from model.errors import CoartError, LedError
from model.labels import Labels, Segment
from model.project import LED_SEEDS_KEY, REPORTS_KEY, Project
from model.regions import Region, Template, load_default_template
from tests.project_helpers import LABELS, write_tiny_session

ROOT = Path(__file__).resolve().parents[1]


class Recorder:
    def __init__(self, project):
        self.seen: list[frozenset] = []
        project.events.connect(self.seen.append)

    def aspects(self) -> set[str]:
        return set().union(*self.seen) if self.seen else set()


@pytest.fixture
def project():
    """A default-template project with a "model" per CR (identity is all the rules look at),
    a report for each, and labels with a per-CR override naming CR5."""
    p = Project(load_default_template(), Labels(0, [
        Segment("smile", "positive", 10, 14, ("CR5",)), Segment("smile", "apex", 15, 18)]))
    p.models = {name: object() for name in p.template.names()}
    p.extra[REPORTS_KEY] = {name: {"accuracy": 0.9} for name in p.template.names()}
    return p


def renamed(template: Template, old: str, new: str) -> Template:
    edited = copy_template(template)
    edited.region(old).name = new
    return edited


def test_a_renamed_region_keeps_its_model_report_and_label_overrides(project):
    model = project.models["CR5"]
    others = {n: m for n, m in project.models.items() if n != "CR5"}
    dropped = project.replace_template(renamed(project.template, "CR5", "mouth_L"),
                                       {"CR5": "mouth_L"})
    assert dropped == []
    assert project.models["mouth_L"] is model and "CR5" not in project.models
    assert all(project.models[n] is m for n, m in others.items())
    assert project.extra[REPORTS_KEY]["mouth_L"] == {"accuracy": 0.9}
    assert project.labels.segments[0].regions == ("mouth_L",)


def test_a_moved_polygon_drops_only_its_own_model(project):
    edited = copy_template(project.template)
    edited.region("CR6").polygon = edited.region("CR6").polygon + 2.0
    kept = {n: m for n, m in project.models.items() if n != "CR6"}
    assert project.models_dropped_by(edited) == ["CR6"]
    assert project.replace_template(edited) == ["CR6"]
    assert project.models == kept
    assert "CR6" not in project.extra[REPORTS_KEY]


def test_changed_muscles_drop_the_model_and_an_unchanged_template_keeps_all(project):
    edited = copy_template(project.template)
    edited.region("CR5").muscles = (9, 11)
    assert project.replace_template(copy_template(project.template)) == []
    assert project.replace_template(edited) == ["CR5"]


def test_template_edit_announces_template_and_models_and_labels_only_on_rename(project):
    seen = Recorder(project)
    project.replace_template(copy_template(project.template))
    assert seen.aspects() == {"template", "models"}
    project.replace_template(renamed(project.template, "CR0", "brow"), {"CR0": "brow"})
    assert "labels" in seen.aspects()


def test_snapshot_and_restore_are_the_inverse_of_an_edit(project):
    before = project.snapshot("template", "models", "labels")
    models = dict(project.models)
    project.replace_template(renamed(project.template, "CR5", "x"), {"CR5": "x"})
    project.restore(before)
    assert project.template.names() == load_default_template().names()
    assert project.models == models and project.labels.segments[0].regions == ("CR5",)


def test_a_seed_on_the_neutral_frame_becomes_the_led_reference(project):
    seed = np.array([[100, 80], [200, 80], [100, 120], [200, 120]], float)
    project.seed_leds(7, seed)
    assert project.led_reference is None and 7 in project.led_seeds()
    project.seed_leds(0, seed + 1)
    np.testing.assert_array_equal(project.led_reference, seed + 1)
    assert sorted(project.led_seeds()) == [0, 7]


@pytest.mark.parametrize("frame, points, message", [
    (-1, np.zeros((4, 2)) + 5, "frames start at 0"),
    (3, np.zeros((3, 2)), "four finite"),
    (3, [[1, 1], [2, 2], [3, np.nan], [4, 4]], "four finite"),
    (3, [[1, 1], [2, 2], [3, 3], [400, 4]], "outside the 320x240 frame"),
    ("x", np.zeros((4, 2)), "not a frame number"),
])
def test_a_bad_seed_is_refused_with_one_message(project, frame, points, message):
    with pytest.raises(LedError, match=message):
        project.seed_leds(frame, points)
    assert LED_SEEDS_KEY not in project.extra


def test_malformed_stored_seeds_are_skipped_by_tracking_and_named_by_the_check(project):
    project.extra[LED_SEEDS_KEY] = {"4": [[1, 2]], "oops": "no", "9": [[1, 1], [2, 1], [1, 2],
                                                                         [2, 2]]}
    assert list(project.led_seeds()) == [9]
    with pytest.raises(LedError, match="stored LED seed on frame"):
        project.check_led_seeds()
    project.extra[LED_SEEDS_KEY] = "garbage"
    assert project.led_seeds() == {}
    with pytest.raises(LedError, match="led_seeds must map frames"):
        project.check_led_seeds()


def test_a_new_session_video_drops_models_reports_and_seeds(project, tmp_path):
    video = tmp_path / "new.mp4"
    video.write_bytes(b"not read here")
    project.seed_leds(3, np.array([[10, 10], [20, 10], [10, 20], [20, 20]], float))
    seen = Recorder(project)
    project.replace_session(video, Labels(5, []), np.ones((4, 2)))
    assert project.models == {} and REPORTS_KEY not in project.extra
    assert project.led_seeds() == {} and project.labels.neutral_frame == 5
    assert {"video", "labels", "leds", "models"} <= seen.aspects()


def test_replacing_models_keeps_other_crs_and_clears_damage(project):
    new = object()
    project.damaged_regions = ["CR5", "CR6"]
    project.replace_models({"CR5": new}, {"CR5": {"accuracy": 0.5}})
    assert project.models["CR5"] is new and project.damaged_regions == ["CR6"]
    assert project.extra[REPORTS_KEY]["CR5"] == {"accuracy": 0.5}
    assert project.extra[REPORTS_KEY]["CR6"] == {"accuracy": 0.9}
    with pytest.raises(CoartError, match="unknown CR"):
        project.replace_models({"CR99": new})


def test_a_setting_is_validated(project):
    project.set_setting("laplacian_ksize", 5)
    assert project.settings["laplacian_ksize"] == 5
    with pytest.raises(CoartError, match="laplacian_ksize must be an odd"):
        project.set_setting("laplacian_ksize", 4)
    with pytest.raises(CoartError, match="unknown setting"):
        project.set_setting("brightness", 1)


def test_every_edit_is_a_new_revision_and_restoring_one_makes_it_clean(project):
    assert not project.dirty
    saved = project.changes
    project.set_labels(None)
    first = project.changes
    assert project.dirty and first != saved
    project.restore_revision(saved)
    assert not project.dirty
    project.set_labels(None)
    assert project.changes not in (saved, first)   # never reused


# ---- on a real session: training service, seeds, propose -----------------------------------

@pytest.fixture(scope="module")
def session(tmp_path_factory):
    return write_tiny_session(tmp_path_factory.mktemp("session"))


@pytest.fixture
def real_project(tmp_path, session):
    video, regions = session
    return Project.create(tmp_path / "p.coart", video, labels=Labels.from_dict(LABELS),
                          regions=Template.from_dict(regions))


def test_training_reports_a_cr_that_cannot_be_trained_and_trains_the_others(real_project):
    outcome = real_project.train(method="pca", regions=["CR5", "CR0"])
    assert list(outcome.models) == ["CR5"] and "CR5" in real_project.models
    assert "no positive frames" in outcome.failures["CR0"]
    assert "CR0" not in real_project.models


def test_coart_train_trains_what_it_can_then_exits_2_naming_the_rest(real_project):
    real_project.save()
    out = run_coart("train", str(real_project.path), "--method", "pca",
                    "--region", "CR6", "--region", "CR8")
    assert out.returncode == 2, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("coart: error:") and "CR8: not trained: no positive frames" in last
    assert "Traceback" not in out.stderr
    assert "CR6" in Project.open(real_project.path).models


def strict_leds(project: Project) -> np.ndarray:
    """LED parameters no blob of the session passes (the LEDs are smaller than area_min), so
    only a hand seed registers a frame; returns the true LEDs of frame 22 for the seed."""
    from model.leds import detect_leds
    with project.training_source() as source:
        leds = detect_leds(source.read(22), project.led_params)
    params = project.led_params
    # No lowered floor for soft LEDs and no bounds learned from the reference: the paper's
    # area window alone, which these LEDs fail.
    project.set_led_params(type(params).from_dict({**params.to_dict(),
                                                   "area_min": params.area_max * 0.99,
                                                   "find_area_factor": 1.0,
                                                   "reference_level": None,
                                                   "reference_area": None}))
    return leds


def test_motion_energy_uses_a_seeded_frame(real_project):
    from model.segmentation import FACE, project_motion_energy
    leds = strict_leds(real_project)
    unseeded = project_motion_energy(real_project)[FACE]
    assert np.isnan(unseeded[22])
    real_project.seed_leds(22, leds)
    seeded = project_motion_energy(real_project)[FACE]
    assert np.isfinite(seeded[22]) and np.isnan(seeded[:22]).all()


def test_difference_images_use_a_seeded_frame(real_project):
    from model.pose_frames import PoseFrames
    leds = strict_leds(real_project)
    frames = PoseFrames(real_project)
    with pytest.raises(LedError, match="frame 22"):
        frames.warped(22)
    frames.close()
    real_project.seed_leds(22, leds)
    frames = PoseFrames(real_project)
    try:
        assert frames.warped(22).shape == (240, 320)
        view = frames.gesture_view(real_project.labels, "smile", 0, laplacian=True)
        assert "apex frame 22" in view.note and np.abs(view.difference).max() > 0
    finally:
        frames.close()


def run_coart(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def test_coart_propose_writes_labels_and_refuses_to_overwrite_silently(real_project, tmp_path):
    real_project.save()
    out = run_coart("propose", str(real_project.path))
    assert out.returncode == 2 and "already has labels" in out.stderr
    assert "Traceback" not in out.stderr
    target = tmp_path / "proposed.json"
    out = run_coart("propose", str(real_project.path), "--out", str(target))
    assert out.returncode == 0, out.stderr
    from model.segmentation import propose_labels
    proposed = Labels.load(target)
    assert proposed.segments and proposed.to_dict() == propose_labels(real_project).to_dict()
    out = run_coart("propose", str(real_project.path), "--out",
                    str(real_project.path / "labels.json"))
    assert out.returncode == 2 and "inside the project" in out.stderr


def test_coart_propose_replace_sets_the_project_labels(real_project):
    real_project.save()
    out = run_coart("propose", str(real_project.path), "--replace")
    assert out.returncode == 0, out.stderr
    labels = Project.open(real_project.path).labels
    assert labels.segments and labels.segments[0].gesture == "forehead_raise"
