"""Video reconstruction on the demo: populate from the calibration video, render the demo
performance from its true states, compare with the pose-normalised input inside the CRs."""
import numpy as np
import pytest
from PIL import Image

from model.character import load_character
from model.demo import ensure_demo
from model.errors import CharacterError
from model.frames import open_source
from model.leds import LedTracker
from model.populate import populate_character
from model.project import Project
from model.render import render_take
from model.warp import PoseNormaliser

CONSTANT_LIGHT_FRAMES = 150   # the first frames of the demo performance, before its light changes


@pytest.fixture(scope="module")
def demo_project(tmp_path_factory):
    demo = ensure_demo()
    folder = tmp_path_factory.mktemp("populate") / "demo.coart"
    project = Project.create(folder, demo.train_video, labels=demo.labels_json, regions=demo.regions_json)
    return demo, project


@pytest.fixture(scope="module")
def actor(demo_project):
    return populate_character(demo_project[1], "actor")


def test_populated_character_is_complete_and_saved(demo_project, actor):
    _, project = demo_project
    assert len(actor.samples) == 64 and actor.problems == []
    assert "actor" in project.characters()
    loaded = load_character("actor", project)
    assert loaded.size == (320, 240) and loaded.fits(project.template) == []
    x, y, w, h = loaded.rects["CR5"]
    mask = project.template.region("CR5").mask((320, 240))[y:y + h, x:x + w]
    np.testing.assert_array_equal(loaded.samples[("CR5", 9, 4)][:, :, 3] > 0, mask)


def test_samples_come_from_the_moving_face(actor):
    # A full smile sample differs from the neutral drawing in its CR; level 1 barely does.
    x, y, w, h = actor.rects["CR5"]
    neutral = actor.neutral[y:y + h, x:x + w, 0].astype(float)
    diff = [np.abs(actor.samples[("CR5", 9, k)][:, :, 0] - neutral).mean() for k in (1, 4)]
    assert diff[1] > 1.5 * diff[0] and diff[1] > 1.0


def test_reconstruction_is_close_to_the_normalised_input(demo_project, actor, tmp_path):
    demo, project = demo_project
    truth = np.load(demo.performance_truth_npy)
    result = render_take(project, "actor", tmp_path / "frames", states=truth[:CONSTANT_LIGHT_FRAMES])
    assert result.frames == CONSTANT_LIGHT_FRAMES and result.size == (320, 240)
    tracker = LedTracker(project.led_params)
    warp = PoseNormaliser(project.led_reference, (320, 240))
    source = open_source(demo.performance_video)
    reconstruction, neutral_baseline = [], []
    for i, img in zip(range(CONSTANT_LIGHT_FRAMES), source):
        leds = tracker.update(img).points
        if leds is None:
            continue
        normalised = warp.warp(img, leds)
        out = np.asarray(Image.open(tmp_path / "frames" / f"frame_{i:05d}.png"))[:, :, 0].astype(np.float32)
        for r in project.template.regions:
            if truth[i, list(r.muscles)].max() > 0.25:
                m = r.mask((320, 240))
                reconstruction.append(np.abs(out - normalised)[m].mean())
                neutral_baseline.append(np.abs(actor.neutral[:, :, 0] - normalised)[m].mean())
    source.close()
    # Measured over frames 0-299: 1.95 gray levels mean abs error inside the active CRs'
    # masks, against 3.27 for the neutral drawing alone (1063 active CR-frames).
    assert len(reconstruction) > 100
    assert np.mean(reconstruction) < 3.0
    assert np.mean(reconstruction) < 0.75 * np.mean(neutral_baseline)


def test_populate_needs_a_saved_project_and_a_plain_name(demo_project):
    _, project = demo_project
    with pytest.raises(CharacterError, match="plain folder name"):
        populate_character(project, "../evil")
