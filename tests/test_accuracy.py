"""End to end on the synthetic actor: train on the calibration session, analyse a held-out
performance (another seed, head sway, a lighting change part way, stronger camera noise).

Accuracy counts, for every CR, the frames where the CR is active (some muscle of it is non-zero
in the truth): correct when the predicted muscle is the true one. MAE is over active muscles,
a muscle predicted absent counting as intensity 0. Neutral false positives: the share of CR-frames
truly neutral (no muscle of the CR non-zero) where some muscle is predicted.
"""
import numpy as np
import pytest

from model.analysis import Analyzer
from model.labels import Labels
from model.leds import detect_leds
from model.regions import Template
from model.synth import make_calibration_session, make_performance
from model.training import train_all
from model.warp import PoseNormaliser


CLEAR = 0.25  # tests/bench_realface.py's ACTIVE: a CR this far on is clearly active


def score(results, truth, template, active_above=0.0):
    """(accuracy over CR-frames whose true intensity > active_above, intensity MAE over active
    muscles, neutral false positives)."""
    hits = total = false_positives = neutral_total = 0
    for region in template.regions:
        muscles = np.array(region.muscles)
        t = truth[:, muscles]
        active = t.max(axis=1) > active_above
        true_muscle = muscles[t.argmax(axis=1)]
        predicted = np.array([r.regions[region.name].muscle for r in results])
        hits += int((predicted[active] == true_muscle[active]).sum())
        total += int(active.sum())
        neutral = t.max(axis=1) == 0
        false_positives += int((predicted[neutral] >= 0).sum())
        neutral_total += int(neutral.sum())
    states = np.stack([r.state for r in results])
    active_muscles = truth > active_above
    return (hits / total, float(np.abs(states[active_muscles] - truth[active_muscles]).mean()),
            false_positives / neutral_total)


@pytest.fixture(scope="module")
def trained():
    session = make_calibration_session(seed=0)
    template = Template.from_dict(session.regions)
    labels = Labels.from_dict(session.labels)
    labels.check(len(session.frames), template)
    reference = detect_leds(session.frames[labels.neutral_frame])
    normaliser = PoseNormaliser(reference, template.frame_size, 3)
    models = train_all(session.frames, template, labels, normaliser, "ica")
    return reference, template, models


def test_held_out_performance_is_recognised(trained):
    reference, template, models = trained
    performance = make_performance(seed=1, head_motion=True, lighting_change=True, noise_sigma=2.0)
    results = Analyzer(reference, template, models).analyze_source(performance.frames)
    assert len(results) == len(performance.frames)
    assert all(np.count_nonzero(r.state[list(reg.muscles)]) <= 1
               for r in results for reg in template.regions)
    accuracy, mae, neutral_fp = score(results, performance.truth, template)
    clear_accuracy, clear_mae, _ = score(results, performance.truth, template, CLEAR)
    print(f"held-out performance: active-CR accuracy {accuracy:.3f}, intensity MAE {mae:.3f}, "
          f"neutral false positives {neutral_fp:.3f}; above {CLEAR}: accuracy "
          f"{clear_accuracy:.3f}, MAE {clear_mae:.3f}")
    # The training intensities are read from the face, not from this generator's exact
    # time-linear labels (model.training.face_intensities): the faintest onset frames (true
    # intensity <= 0.1) fall to neutral more often, clearly active frames stay recognised.
    assert accuracy >= 0.9
    assert clear_accuracy >= 0.99
    assert mae <= 0.05
    assert neutral_fp <= 0.01
