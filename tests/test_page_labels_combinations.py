"""Labels page with a combination (pseudo-muscle) in the template: its gesture is in the choice
and has a timeline row, P/A/N label a take of it that holds for the CR listing it, and the
problems list knows a combination without a take and a take of a combination no CR lists."""
from __future__ import annotations

import pytest
from PySide6.QtCore import Qt

from model.catalogue import pseudo_id
from model.editing import copy_template
from tests.regions_labels_helpers import make_project
from tests.test_page_labels import build_page

pytestmark = pytest.mark.gui
WIDE_SMILE = "smile+cheek_pinch"


def with_wide_smile(project):
    edited = copy_template(project.template)
    edited.region("CR5").combinations = (pseudo_id((9, 11)),)
    project.replace_template(edited)
    return project


@pytest.fixture
def page(qtbot, tmp_path):
    return build_page(qtbot, with_wide_smile(make_project(tmp_path)))


def free_frame(labels) -> int:
    return max(s.end for s in labels.segments) - 60


def test_the_combination_gesture_is_listed_and_labelled_with_keys(qtbot, page):
    project = page.project
    gestures = [page.gesture_combo.itemText(i) for i in range(page.gesture_combo.count())]
    assert gestures[-1] == WIDE_SMILE and len(gestures) == 10
    assert page.timeline.rows()[-1] == WIDE_SMILE
    assert page.needs() == "1 problem"
    assert page.problem_list.item(0).text().endswith(
        f"combination {WIDE_SMILE} has no take (no positive segment)")
    page.gesture_combo.setCurrentIndex(gestures.index(WIDE_SMILE))
    n = len(project.labels.segments)
    tl = page.timeline
    tl.setFocus()
    start = free_frame(project.labels)
    for offset, key in ((0, Qt.Key.Key_P), (5, Qt.Key.Key_A), (10, Qt.Key.Key_N)):
        tl.set_playhead(start + offset)
        qtbot.keyClick(tl, key)
    added = project.labels.segments[n:]
    assert [(s.gesture, s.phase, s.start) for s in added] == [
        (WIDE_SMILE, "positive", start), (WIDE_SMILE, "apex", start + 5),
        (WIDE_SMILE, "negative", start + 10)]
    assert project.labels.scope(added[0], project.template) == {"CR5"}
    assert page.needs() is None and page.problem_list.item(0).text() == "No problems"
    assert f"{WIDE_SMILE} negative" in page.segment_label.text()
    checked = [page.region_list.item(k).text() for k in range(page.region_list.count())
               if page.region_list.item(k).checkState() == Qt.CheckState.Checked]
    assert checked == ["CR5"]
    page.grab().save("/tmp/h-combo/labels_combination.png")
    for _ in range(3):
        page.undo_stack.undo()
    assert len(project.labels.segments) == n and page.needs() == "1 problem"


def test_a_take_of_a_combination_no_cr_lists_is_a_problem(qtbot, page):
    project = page.project
    tl = page.timeline
    page.gesture_combo.setCurrentText(WIDE_SMILE)
    tl.setFocus()
    tl.set_playhead(free_frame(project.labels))
    qtbot.keyClick(tl, Qt.Key.Key_P)
    plain = copy_template(project.template)
    plain.region("CR5").combinations = ()
    page.hide()                                  # edited on Regions, this page hidden
    project.replace_template(plain)
    with qtbot.waitSignal(page.needs_changed, timeout=1000):   # shown again: the badge follows
        page.show()
    index = len(project.labels.segments) - 1
    assert [p.message for p in page._problems] == [
        f"segment {index}: no CR lists the combination {WIDE_SMILE} (add it on Regions)"]
    assert page._problems[0].segment == index
    gestures = [page.gesture_combo.itemText(i) for i in range(page.gesture_combo.count())]
    assert WIDE_SMILE not in gestures            # not offered for new takes any more
    assert WIDE_SMILE in page.timeline.rows()    # but its segment keeps a row
