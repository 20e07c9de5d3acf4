"""StatusStrip: colours per frame, click and drag to jump."""
import pytest
from PySide6 import QtCore, QtGui

from widgets.common import LED_STATUS_COLOURS
from widgets.status_strip import StatusStrip

pytestmark = pytest.mark.gui
LEFT = QtCore.Qt.MouseButton.LeftButton


@pytest.fixture
def strip(qtbot):
    w = StatusStrip()
    w.resize(500, 12)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    w.set_statuses(["tracked"] * 50 + ["lost"] * 25 + ["redetected"] * 25)
    return w


def test_click_jumps_to_frame_under_cursor(qtbot, strip):
    with qtbot.waitSignal(strip.frameClicked) as blocker:
        qtbot.mouseClick(strip, LEFT, pos=QtCore.QPoint(377, 6))
    assert blocker.args == [75]


def test_drag_scrubs_through_frames(qtbot, strip):
    frames = []
    strip.frameClicked.connect(frames.append)
    qtbot.mousePress(strip, LEFT, pos=QtCore.QPoint(2, 6))
    qtbot.mouseMove(strip, QtCore.QPoint(252, 6))
    qtbot.mouseRelease(strip, LEFT, pos=QtCore.QPoint(252, 6))
    assert frames == [0, 50]


def test_painted_colours_match_statuses(strip):
    strip.set_status(99, None)
    image = strip.grab().toImage()
    for x, status in [(100, "tracked"), (300, "lost"), (450, "redetected"), (498, None)]:
        assert image.pixelColor(x, 6) == QtGui.QColor(*LED_STATUS_COLOURS[status])
    assert strip.counts() == {"tracked": 50, "lost": 25, "redetected": 24, None: 1}


def test_unknown_status_is_refused(strip):
    with pytest.raises(ValueError, match="unknown status"):
        strip.set_statuses(["tracked", "fine"])
