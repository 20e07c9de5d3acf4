"""Timeline driven by real mouse and keyboard events."""
import numpy as np
import pytest
from PySide6 import QtCore

from model.labels import Segment
from widgets.timeline import ROW_HEIGHT, Timeline

pytestmark = pytest.mark.gui
Qt = QtCore.Qt
LEFT = Qt.MouseButton.LeftButton
SMILE = [{"gesture": "smile", "phase": "positive", "start": 120, "end": 134},
         {"gesture": "smile", "phase": "apex", "start": 135, "end": 142},
         {"gesture": "smile", "phase": "negative", "start": 143, "end": 155, "regions": ["CR5"]}]


@pytest.fixture
def timeline(qtbot):
    w = Timeline()
    w.resize(900, 360)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.set_frame_count(300)
    w.set_energy(np.sin(np.arange(300) / 10.0) ** 2)
    w.set_segments(SMILE)
    return w


def at(tl, frame_x, y):
    return tl.mapFromScene(tl.vb.mapViewToScene(QtCore.QPointF(frame_x, y)))


def row_y(tl, gesture):
    return -(tl.rows().index(gesture) + 0.5) * ROW_HEIGHT


def drag(qtbot, tl, x0, x1, y, steps=6):
    vp = tl.viewport()
    qtbot.mousePress(vp, LEFT, pos=at(tl, x0, y))
    for x in np.linspace(x0, x1, steps + 1)[1:]:
        qtbot.mouseMove(vp, at(tl, x, y))
    qtbot.mouseRelease(vp, LEFT, pos=at(tl, x1, y))


def record(signal):
    calls = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_drag_end_edge_emits_one_edit_with_snapped_frames(qtbot, timeline):
    edited, preview = record(timeline.segmentEdited), record(timeline.segmentPreview)
    y = row_y(timeline, "smile")
    drag(qtbot, timeline, 155.5, 160.3, y)  # negative's end edge is at 155.5
    assert edited == [(2, (143, 155), (143, 160))]
    assert preview and preview[-1] == (2, 143, 160)
    assert timeline.segments()[2][2:4] == (143, 160)
    assert timeline.selected_index() == 2


def test_shared_boundary_moves_the_band_under_the_cursor(qtbot, timeline):
    edited = record(timeline.segmentEdited)
    y = row_y(timeline, "smile")
    drag(qtbot, timeline, 135.0, 131.0, y)  # just right of 134.5: the apex's start
    assert edited == [(1, (135, 142), (131, 142))]
    drag(qtbot, timeline, 134.0, 128.0, y)  # just left: the positive's end
    assert edited[1] == (0, (120, 134), (120, 128))


def test_edges_are_clamped_to_video_and_other_edge(qtbot, timeline):
    edited = record(timeline.segmentEdited)
    y = row_y(timeline, "smile")
    drag(qtbot, timeline, 142.5, 100.0, y)  # apex end dragged far left stops at its start
    assert edited[-1] == (1, (135, 142), (135, 135))
    drag(qtbot, timeline, 155.5, 400.0, y)  # past the last frame
    assert edited[-1] == (2, (143, 155), (143, 299))


def test_drag_band_body_moves_whole_segment(qtbot, timeline):
    edited = record(timeline.segmentEdited)
    drag(qtbot, timeline, 138.0, 158.0, row_y(timeline, "smile"))
    assert edited == [(1, (135, 142), (155, 162))]


def test_click_band_selects_without_editing(qtbot, timeline):
    selected, edited = record(timeline.segmentSelected), record(timeline.segmentEdited)
    qtbot.mouseClick(timeline.viewport(), LEFT, pos=at(timeline, 127, row_y(timeline, "smile")))
    assert selected == [(0,)] and not edited
    qtbot.mouseClick(timeline.viewport(), LEFT, pos=at(timeline, 50, row_y(timeline, "frown")))
    assert selected[-1] == (-1,)


def test_scrub_in_energy_area_moves_playhead(qtbot, timeline):
    moved = record(timeline.playheadMoved)
    drag(qtbot, timeline, 40.2, 60.0, 0.5)
    assert moved[0] == (40,) and moved[-1] == (60,) and timeline.playhead() == 60


def test_keyboard_steps_playhead_and_requests_phases(qtbot, timeline):
    moved, requested = record(timeline.playheadMoved), record(timeline.phaseStartRequested)
    timeline.set_playhead(10)
    timeline.setFocus()
    qtbot.keyClick(timeline, Qt.Key.Key_Right)
    qtbot.keyClick(timeline, Qt.Key.Key_Right, Qt.KeyboardModifier.ShiftModifier)
    qtbot.keyClick(timeline, Qt.Key.Key_Left)
    assert moved == [(11,), (21,), (20,)]
    for key in (Qt.Key.Key_P, Qt.Key.Key_A, Qt.Key.Key_N):
        qtbot.keyClick(timeline, key)
    assert requested == [("positive", 20), ("apex", 20), ("negative", 20)]
    qtbot.keyClick(timeline, Qt.Key.Key_Home)
    qtbot.keyClick(timeline, Qt.Key.Key_Left)  # already at 0: no signal
    assert moved[-1] == (0,) and len(moved) == 4


def test_brackets_set_selected_segment_start_and_end(qtbot, timeline):
    edited = record(timeline.segmentEdited)
    timeline.set_selected_index(1)
    timeline.setFocus()
    timeline.set_playhead(133)
    qtbot.keyClick(timeline, Qt.Key.Key_BracketLeft)
    timeline.set_playhead(145)
    qtbot.keyClick(timeline, Qt.Key.Key_BracketRight)
    timeline.set_playhead(150)
    qtbot.keyClick(timeline, Qt.Key.Key_BracketLeft)  # start after end: refused
    assert edited == [(1, (135, 142), (133, 142)), (1, (133, 142), (133, 145))]


def test_delete_requests_removal_of_selected(qtbot, timeline):
    requested = record(timeline.segmentDeleteRequested)
    timeline.setFocus()
    qtbot.keyClick(timeline, Qt.Key.Key_Delete)  # nothing selected
    timeline.set_selected_index(2)
    qtbot.keyClick(timeline, Qt.Key.Key_Delete)
    assert requested == [(2,)]


def test_problem_marker_click_jumps_playhead(qtbot, timeline):
    clicked, moved = record(timeline.problemClicked), record(timeline.playheadMoved)
    timeline.set_problems([(200, "gap"), (250, "overlap")])
    qtbot.mouseClick(timeline.viewport(), LEFT, pos=at(timeline, 250, 1.08))
    assert clicked == [(1,)] and moved == [(250,)]


def test_accepts_model_segments_and_adds_rows_for_unknown_gestures(timeline):
    timeline.set_segments([Segment("smile", "apex", 5, 9), Segment("wink", "positive", 1, 2)])
    assert timeline.rows()[-1] == "wink"
    assert timeline.segments()[0][:4] == ("smile", "apex", 5, 9)


def test_setters_emit_nothing_and_bad_input_is_refused(timeline):
    edited = record(timeline.segmentEdited)
    timeline.set_segment_span(0, 100, 110)
    assert not edited
    with pytest.raises(ValueError, match="phase"):
        timeline.set_segments([("smile", "hold", 1, 2)])
    with pytest.raises(ValueError, match="energy"):
        timeline.set_energy(np.zeros(10))
