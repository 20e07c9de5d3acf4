"""Issue 14, the rule behind the Capture page's choice of registration (no Qt): changing the
method changes what every frame's pose is, so the trained models go; undo (restore of the
snapshot) brings method, reference and models back; a method that cannot register the neutral
frame refuses with one clear error and changes nothing."""
from __future__ import annotations

import numpy as np
import pytest

from model.errors import CoartError
from model.frames import write_video
from model.markerless import EXTRA_KEY, MarkerlessRegistrar, NoFaceError
from model.project import Project
from model.registration import LedRegistrar, method_reference, registrar_for, track_video
from tests.registration_choice_helpers import face_project, face_with_glasses_session


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return face_with_glasses_session(tmp_path_factory.mktemp("face"))


@pytest.fixture
def project(tmp_path, files):
    return face_project(tmp_path, files)


def test_markerless_drops_the_models_and_registers_to_the_face(project):
    leds = project.led_reference.copy()
    assert project.models and isinstance(registrar_for(project), LedRegistrar)
    before = project.changes
    dropped = project.set_registration("markerless")
    assert dropped == sorted(project.template.names())
    assert project.models == {} and project.damaged_regions == []
    assert "reports" not in project.extra and "trained_on" not in project.extra
    assert project.settings["registration"] == "markerless" and project.changes > before
    assert not np.allclose(project.led_reference, leds)          # the face's reference points
    assert project.extra[EXTRA_KEY]["neutral_frame"] == 0
    assert isinstance(registrar_for(project), MarkerlessRegistrar)
    track = track_video(project)
    assert track.lost() == 0 and np.abs(track.points[0] - project.led_reference).max() < 0.05


def test_restoring_the_snapshot_undoes_the_change(project):
    models, leds = dict(project.models), project.led_reference.copy()
    before = project.snapshot("settings", "leds", "models")
    project.set_registration("markerless")
    project.restore(before)
    assert project.settings["registration"] == "leds"
    assert project.models == models and np.array_equal(project.led_reference, leds)
    assert isinstance(registrar_for(project), LedRegistrar)


def test_back_to_leds_takes_the_reference_from_the_neutral_frame(project):
    leds = project.led_reference.copy()
    project.set_registration("markerless")
    project.set_registration("leds")
    assert project.settings["registration"] == "leds"
    np.testing.assert_allclose(project.led_reference, leds, atol=0.5)


def test_back_to_leds_honours_the_seed_on_the_neutral_frame(project):
    seed = project.led_reference + 0.7     # clicks near the LEDs snap onto them
    project.seed_leds(0, seed)
    project.set_registration("markerless")
    assert project.led_seeds()[0] is not None                  # seeds stay for the LED method
    reference = method_reference(project, "leds")
    np.testing.assert_allclose(reference.points, seed - 0.7, atol=0.5)


def test_choosing_the_method_in_use_changes_nothing(project):
    before, models = project.changes, dict(project.models)
    assert project.set_registration("leds") == []
    assert project.changes == before and project.models == models


def test_an_unknown_method_is_refused(project):
    with pytest.raises(CoartError, match="unknown registration 'glasses'"):
        project.set_registration("glasses")
    assert project.settings["registration"] == "leds" and project.models


def test_a_reference_of_another_method_is_refused(project):
    reference = method_reference(project, "leds")
    with pytest.raises(CoartError, match="leds reference"):
        project.set_registration("markerless", reference)


def test_no_face_on_the_neutral_frame_refuses_and_keeps_everything(tmp_path):
    video = tmp_path / "leds_only.mp4"
    frames = np.full((4, 240, 320), 30, np.uint8)
    for x, y in ((90, 80), (230, 80), (90, 110), (230, 110)):
        frames[:, y - 2:y + 3, x - 2:x + 3] = 255
    write_video(video, frames, 25.0)
    project = Project.create(tmp_path / "p.coart", video)
    before, reference = project.changes, project.led_reference.copy()
    with pytest.raises(NoFaceError, match="neutral frame 0"):
        project.set_registration("markerless")
    assert project.changes == before and project.settings["registration"] == "leds"
    assert np.array_equal(project.led_reference, reference)


def test_the_method_is_saved_with_the_project(project):
    project.set_registration("markerless")
    project.save()
    reopened = Project.open(project.path)
    assert reopened.settings["registration"] == "markerless"
    assert isinstance(registrar_for(reopened), MarkerlessRegistrar)


def test_the_generic_setting_path_obeys_the_same_rule(project):
    # A script changing the setting directly must not keep models trained on the other method.
    project.set_setting("registration", "markerless")
    assert project.settings["registration"] == "markerless" and project.models == {}
    assert isinstance(registrar_for(project), MarkerlessRegistrar)
