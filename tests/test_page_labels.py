"""Labels page, driven as a user would: drags and keys on the timeline, the override and problem
lists, the proposal buttons; assertions on project.labels and on the shown frame."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QUndoStack

from app.pages.labels import LabelsPage
from model.segmentation import FACE, find_problems, propose_segments, start_phase
from model.catalogue import GESTURES
from model.labels import Labels, Segment
from tests.regions_labels_helpers import make_project
from widgets.timeline import ROW_HEIGHT

pytestmark = pytest.mark.gui
LEFT = Qt.MouseButton.LeftButton


def build_page(qtbot, project) -> LabelsPage:
    page = LabelsPage()
    stack = QUndoStack(page)
    stack.indexChanged.connect(page.refresh)   # what the window does
    page.resize(1100, 760)
    qtbot.addWidget(page)
    page.show()
    qtbot.waitExposed(page)
    page.set_project(project, stack)
    qtbot.waitUntil(page.has_energy, timeout=15000)
    return page


@pytest.fixture
def project(tmp_path):
    return make_project(tmp_path)


@pytest.fixture
def page(qtbot, project):
    return build_page(qtbot, project)


def at(page, frame_x, y) -> QPoint:
    tl = page.timeline
    return tl.mapFromScene(tl.vb.mapViewToScene(QPointF(frame_x, y)))


def row_y(page, gesture):
    return -(page.timeline.rows().index(gesture) + 0.5) * ROW_HEIGHT


def drag(qtbot, page, x0, x1, y, steps=6):
    viewport = page.timeline.viewport()
    qtbot.mousePress(viewport, LEFT, pos=at(page, x0, y))
    for x in np.linspace(x0, x1, steps + 1)[1:]:
        qtbot.mouseMove(viewport, at(page, x, y))
    qtbot.mouseRelease(viewport, LEFT, pos=at(page, x1, y))


def index_of(labels, gesture, phase):
    return next(i for i, s in enumerate(labels.segments)
                if s.gesture == gesture and s.phase == phase)


def test_drag_a_segment_edge_changes_the_label_in_one_undo_step(qtbot, page, project):
    before = project.labels.to_dict()
    i = index_of(project.labels, "smile", "negative")
    end = project.labels.segments[i].end
    drag(qtbot, page, end + 0.5, end + 4.2, row_y(page, "smile"))
    assert project.labels.segments[i].end == end + 4
    assert page.undo_stack.count() == 1
    after = project.labels.to_dict()
    page.undo_stack.undo()
    assert project.labels.to_dict() == before
    assert page.timeline.segments()[i].end == end
    page.undo_stack.redo()
    assert project.labels.to_dict() == after


def test_keys_step_start_phases_and_set_edges(qtbot, tmp_path):
    page = build_page(qtbot, make_project(tmp_path, labelled=False))
    assert page.needs() == "no labels"
    tl = page.timeline
    tl.setFocus()
    page.gesture_combo.setCurrentText("snarl")
    tl.set_playhead(100)
    qtbot.keyClick(tl, Qt.Key.Key_P)
    labels = page.project.labels
    assert [s.to_dict() for s in labels.segments] == [
        {"gesture": "snarl", "phase": "positive", "start": 100, "end": 109}]
    for _ in range(6):
        qtbot.keyClick(tl, Qt.Key.Key_Right)
    assert tl.playhead() == 106
    qtbot.keyClick(tl, Qt.Key.Key_A)            # splits the positive: the apex starts here
    spans = [(s.phase, s.start, s.end) for s in page.project.labels.segments]
    assert spans == [("positive", 100, 105), ("apex", 106, 109)]
    qtbot.keyClick(tl, Qt.Key.Key_Right, Qt.KeyboardModifier.ShiftModifier)   # 10 frames
    qtbot.keyClick(tl, Qt.Key.Key_BracketRight)   # the selected apex ends at the playhead
    assert page.project.labels.segments[1].end == 116
    qtbot.keyClick(tl, Qt.Key.Key_Left)
    qtbot.keyClick(tl, Qt.Key.Key_Left)
    qtbot.keyClick(tl, Qt.Key.Key_BracketLeft)    # and starts at 114
    assert (page.project.labels.segments[1].start, page.project.labels.segments[1].end) == (114, 116)
    assert page.undo_stack.count() == 4
    page.undo_stack.undo()
    assert page.project.labels.segments[1].start == 106
    while page.undo_stack.canUndo():
        page.undo_stack.undo()
    assert page.project.labels is None and page.needs() == "no labels"
    while page.undo_stack.canRedo():
        page.undo_stack.redo()
    assert [(s.phase, s.start, s.end) for s in page.project.labels.segments] == [
        ("positive", 100, 105), ("apex", 114, 116)]


def test_delete_key_removes_the_selected_segment(qtbot, page, project):
    n = len(project.labels.segments)
    i = index_of(project.labels, "frown", "apex")
    segment = project.labels.segments[i]
    qtbot.mouseClick(page.timeline.viewport(), LEFT,
                     pos=at(page, (segment.start + segment.end) / 2, row_y(page, "frown")))
    assert page.timeline.selected_index() == i and "frown apex" in page.segment_label.text()
    qtbot.keyClick(page.timeline, Qt.Key.Key_Delete)
    assert len(project.labels.segments) == n - 1
    assert any("gap" in p.message for p in page._problems)   # positive .. negative now
    page.undo_stack.undo()
    assert project.labels.segments[i] == segment


def test_per_cr_override_applies_to_the_whole_take(qtbot, page, project):
    i = index_of(project.labels, "smile", "apex")
    page.timeline.set_selected_index(i)
    assert [page.region_list.item(k).checkState() == Qt.CheckState.Checked
            for k in range(page.region_list.count())].count(True) == 2   # CR5 and CR6
    qtbot.mouseClick(page.all_regions_check, LEFT)
    take = [s for s in project.labels.segments if s.gesture == "smile"]
    assert all(s.regions == ("CR5", "CR6") for s in take)
    cr6 = page.region_list.findItems("CR6", Qt.MatchFlag.MatchExactly)[0]
    rect = page.region_list.visualItemRect(cr6)
    qtbot.mouseClick(page.region_list.viewport(), LEFT,
                     pos=QPoint(rect.left() + 10, rect.center().y()))
    take = [s for s in project.labels.segments if s.gesture == "smile"]
    assert all(s.regions == ("CR5",) for s in take) and len(take) == 3
    assert page.needs() is None
    page.undo_stack.undo()
    page.undo_stack.undo()
    assert all(s.regions is None for s in project.labels.segments)


def test_problems_are_listed_and_clicking_one_jumps_to_it(qtbot, page, project):
    i = index_of(project.labels, "eye_blink", "positive")
    end = project.labels.segments[i].end
    drag(qtbot, page, end + 0.3, end + 3.2, row_y(page, "eye_blink"))   # into the apex
    assert page.needs() == "1 problem"
    item = page.problem_list.item(0)
    assert "overlaps" in item.text() and "eye_blink" in item.text()
    page.timeline.set_playhead(0)
    qtbot.mouseClick(page.problem_list.viewport(), LEFT,
                     pos=page.problem_list.visualItemRect(item).center())
    problem = page._problems[0]
    assert page.timeline.playhead() == problem.frame == project.labels.segments[i + 1].start
    assert page.timeline.selected_index() == problem.segment == i + 1
    assert "eye_blink apex" in page.segment_label.text()
    page.undo_stack.undo()
    assert page.needs() is None and page.problem_list.item(0).text() == "No problems"


def test_propose_then_accept_is_one_command_close_to_the_truth(qtbot, page, project):
    truth = project.labels.to_dict()
    qtbot.mouseClick(page.propose_button, LEFT)
    assert page.accept_button.isVisible() and project.labels.to_dict() == truth   # a draft
    assert page.undo_stack.count() == 0
    qtbot.mouseClick(page.accept_button, LEFT)
    proposed = project.labels.segments
    assert page.undo_stack.count() == 1 and not page.accept_button.isVisible()
    assert [(s.gesture, s.phase) for s in proposed] == \
        [(s["gesture"], s["phase"]) for s in truth["segments"]]
    takes_true = np.array([[s["start"], s["end"]] for s in truth["segments"]])
    takes_found = np.array([[s.start, s.end] for s in proposed])
    starts = takes_found[0::3, 0] - takes_true[0::3, 0]
    ends = takes_found[2::3, 1] - takes_true[2::3, 1]
    assert np.abs(starts).max() <= 6 and np.abs(ends).max() <= 6
    page.undo_stack.undo()
    assert project.labels.to_dict() == truth


def test_edits_of_a_proposal_stay_in_the_draft_until_discarded(qtbot, page, project):
    truth = project.labels.to_dict()
    qtbot.mouseClick(page.propose_button, LEFT)
    first = page.timeline.segments()[0]
    drag(qtbot, page, first.start - 0.5, first.start - 3.2, row_y(page, first.gesture))
    assert page.timeline.segments()[0].start == first.start - 3
    assert page.undo_stack.count() == 0 and project.labels.to_dict() == truth
    qtbot.mouseClick(page.discard_button, LEFT)
    assert [s.start for s in page.timeline.segments()] == [s["start"] for s in truth["segments"]]


def test_energy_curve_and_thumbnail_follow_the_video(qtbot, page, project):
    curve = page.timeline.energyCurve.yData
    assert len(curve) == 357 and np.isfinite(curve).all()
    smile = [s for s in project.labels.segments if s.gesture == "smile"]
    inside = curve[smile[1].start:smile[1].end + 1].mean()
    neutral = curve[smile[0].start - 8:smile[0].start - 2].mean()
    assert inside > neutral
    page.scope_combo.setCurrentText("CR5")
    cr5 = page.timeline.energyCurve.yData
    assert cr5[smile[1].start:smile[1].end + 1].mean() > 2 * cr5[:10].mean()
    page.timeline.setFocus()
    page.timeline.set_playhead(40)
    qtbot.keyClick(page.timeline, Qt.Key.Key_Right)
    qtbot.waitUntil(lambda: np.array_equal(page.thumbnail.image(), page._source.read(41)))
    assert "frame 41 of 357" in page.frame_label.text()


def test_neutral_button_sets_the_neutral_frame_and_recomputes_energy(qtbot, page, project):
    page.timeline.set_playhead(5)
    qtbot.mouseClick(page.neutral_button, LEFT)
    assert project.labels.neutral_frame == 5
    assert page.energy_bar.isVisible()           # a new neutral frame: new energy
    qtbot.waitUntil(page.has_energy, timeout=15000)
    page.undo_stack.undo()
    assert project.labels.neutral_frame == 0 and page.has_energy()   # cached


def test_start_phase_bounds_a_new_phase_by_the_next_segment():
    segments = [Segment("smile", "positive", 20, 25)]
    assert start_phase(segments, "smile", "negative", 15, 100) == 1
    assert (segments[1].start, segments[1].end) == (15, 19)
    assert start_phase(segments, "smile", "apex", 20, 100) == 0 and segments[0].phase == "apex"


def test_find_problems_reports_missing_gestures_and_past_the_end(project):
    labels = Labels(0, [Segment("smile", "positive", 10, 400)])
    problems = find_problems(labels, 357, project.template)
    messages = [p.message for p in problems]
    assert any("past the last frame 356" in m for m in messages)
    assert sum("has no take" in m for m in messages) == len(GESTURES) - 1
    assert problems[0].segment == 0 and problems[0].frame == 10


def test_propose_finds_nothing_in_a_still_video():
    flat = {FACE: np.full(200, 3.0), "CR0": np.full(200, 2.0)}
    assert propose_segments(flat) == []
