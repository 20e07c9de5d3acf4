"""Issue 13 item 3: *Propose segments* gives each take to the gesture whose CRs move in it, not
to the next gesture in calibration order, and Problems lists takes whose motion is another
gesture's and gestures with another number of takes."""
from __future__ import annotations

import numpy as np
import pytest

from model.catalogue import GESTURES
from model.frames import write_video
from model.labels import Labels, Segment
from model.project import Project
from model.regions import Template
from model.segmentation import (FACE, count_problems, find_problems, motion_energy,
                                propose_segments)
from model.registration import registrar_for
from model.synth import make_calibration_session

REPS = 2
MISSING = ("eye_squint", 0)   # the first take of the third gesture was not recorded


@pytest.fixture(scope="module")
def session_without_a_take(tmp_path_factory):
    """A REPS-take calibration session with one take cut out: (project, true takes)."""
    session = make_calibration_session(seed=3, reps=REPS)
    labels = Labels.from_dict(session.labels)
    takes = labels.takes(labels.segments)
    per_gesture: dict[str, list] = {}
    for take in takes:
        per_gesture.setdefault(take[0].gesture, []).append(take)
    cut = per_gesture[MISSING[0]][MISSING[1]]
    a, b = cut[0].start, cut[-1].end
    keep = np.r_[0:a, b + 1:len(session.frames)]
    truth = []
    for take in takes:
        if take is cut:
            continue
        shift = 0 if take[0].start < a else b - a + 1
        truth.append((take[0].gesture, take[0].start - shift, take[-1].end - shift))
    folder = tmp_path_factory.mktemp("missing-take")
    video = folder / "calib.mp4"
    write_video(video, session.frames[keep], 30.0)
    project = Project.create(folder / "p.coart", video, regions=Template.from_dict(session.regions))
    source = project.training_source()
    try:
        energies = motion_energy(source, project.template, project.led_reference,
                                 registrar_for(project), 0,
                                 int(project.settings["laplacian_ksize"]))
    finally:
        source.close()
    return project, energies, truth


def take_gestures(segments: list[Segment]) -> list[tuple[str, int]]:
    return [(s.gesture, s.start) for s in segments if s.phase == "positive"]


def test_a_missing_take_does_not_shift_the_gestures_after_it(session_without_a_take):
    project, energies, truth = session_without_a_take
    proposed = take_gestures(propose_segments(energies, template=project.template))
    assert len(proposed) == len(truth)
    wrong = [(g, start, want) for (g, start), (want, a, b) in zip(proposed, truth) if g != want]
    assert wrong == []
    # The order-only rule (no template) gives every take after the gap the previous gesture's
    # name: the failure this replaces.
    by_order = take_gestures(propose_segments(energies, reps=REPS))
    assert sum(g != want for (g, _), (want, _, _) in zip(by_order, truth)) >= 4


def test_problems_list_the_short_gesture_and_takes_that_move_like_another(session_without_a_take):
    project, energies, truth = session_without_a_take
    n_frames = len(energies[FACE])
    order_labels = Labels(0, propose_segments(energies, reps=REPS))   # the old, wrong proposal
    messages = [p.message for p in find_problems(order_labels, n_frames, project.template,
                                                 energies=energies, takes_per_gesture=REPS)]
    assert any(" moves " in m and " like " in m for m in messages), messages
    assert any("has 1 take, not 2" in m for m in messages), messages
    good = Labels(0, propose_segments(energies, template=project.template))
    messages = [p.message for p in find_problems(good, n_frames, project.template,
                                                 energies=energies, takes_per_gesture=REPS)]
    assert [m for m in messages if " moves " in m] == []
    assert messages == [f"gesture {MISSING[0]} has 1 take, not {REPS}"]


def test_count_problems_compare_with_the_most_common_count():
    segments = []
    for k, gesture in enumerate(GESTURES[:3]):
        for take in range(3 if gesture != GESTURES[1] else 2):
            start = 100 * k + 30 * take
            segments.append(Segment(gesture, "positive", start, start + 5))
            segments.append(Segment(gesture, "apex", start + 6, start + 9))
            segments.append(Segment(gesture, "negative", start + 10, start + 14))
    problems = count_problems(Labels(0, segments))
    assert [p.message for p in problems] == [f"gesture {GESTURES[1]} has 2 takes, not 3"]
    assert problems[0].frame == 100
