"""StateBars: values and drawn pixels (offscreen); the cost of an update is in tests/bench_gui.py."""

import numpy as np
import pytest

from widgets.common import muscle_colour
from widgets.state_bars import BarState, StateBars

pytestmark = pytest.mark.gui

REGIONS = [("CR3", (4, 6)), ("CR5", (9, 11, 13)), ("CR8", (15,))]


@pytest.fixture
def bars(qtbot):
    widget = StateBars(REGIONS, levels=4)
    widget.resize(460, widget.sizeHint().height())
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def frame_state(**intensities):
    state = np.zeros(16, np.float32)
    for muscle, value in intensities.items():
        state[int(muscle[1:])] = value
    return state


def test_bars_follow_the_state(qtbot, bars):
    bars.set_state(frame_state(m11=0.75, m6=0.3), [(6, 2), (11, 3), (-1, 0)])
    assert bars.bars() == {"CR3": BarState(6, 2, pytest.approx(0.3)),
                           "CR5": BarState(11, 3, 0.75), "CR8": BarState(-1, 0, 0.0)}
    shot = bars.grab().toImage()
    track = bars.track_rect("CR5")
    y = track.top() + 2                                 # above the label text
    filled_x = track.left() + int(track.width() * 0.7)
    empty_x = track.left() + int(track.width() * 0.8)
    assert shot.pixelColor(filled_x, y).getRgb()[:3] == muscle_colour(11)
    assert shot.pixelColor(empty_x, y).getRgb()[:3] == (70, 70, 70)
    neutral = bars.track_rect("CR8")
    assert shot.pixelColor(neutral.left() + 2, neutral.top() + 2).getRgb()[:3] == (70, 70, 70)

    bars.set_state(frame_state(m15=1.0), {"CR8": (15, 4)})    # by name; others neutral
    assert bars.bars()["CR8"] == BarState(15, 4, 1.0)
    assert bars.bars()["CR5"] == BarState(-1, 0, 0.0)
    shot = bars.grab().toImage()
    track = bars.track_rect("CR8")
    assert shot.pixelColor(track.right() - 2, track.top() + 2).getRgb()[:3] == muscle_colour(15)


def test_bad_input_is_refused(bars):
    with pytest.raises(ValueError, match="shape"):
        bars.set_state(np.zeros(9), [(-1, 0)] * 3)
    with pytest.raises(ValueError, match="2 region states for 3 CRs"):
        bars.set_state(np.zeros(16), [(-1, 0)] * 2)


def test_many_updates_leave_the_last_state_shown(qtbot, bars):
    # How fast an update+repaint is: tests/bench_gui.py (timings do not belong in make test).
    rng = np.random.default_rng(0)
    for i in range(300):
        state = rng.random(16).astype(np.float32)
        bars.set_state(state, [(4 + i % 3, 1 + i % 4), (9, 2), (-1, 0)])
        bars.repaint()
    assert bars.bars()["CR5"] == BarState(9, 2, pytest.approx(float(state[9])))
    assert bars.bars()["CR8"] == BarState(-1, 0, 0.0)


def test_screenshot(qtbot, tmp_path):
    bars = StateBars([("CR0", (0,)), ("CR1", (1, 3)), ("CR2", (2,)), ("CR3", (4, 6)),
                      ("CR4", (5, 7)), ("CR5", (9, 11, 13)), ("CR6", (10, 12, 14)),
                      ("CR7", (8,)), ("CR8", (15,))])
    qtbot.addWidget(bars)
    bars.resize(480, bars.sizeHint().height())
    bars.show()
    state = frame_state(m0=0.2, m3=0.55, m6=1.0, m7=0.9, m9=0.7, m10=0.65, m15=0.3)
    bars.set_state(state, [(0, 1), (3, 3), (-1, 0), (6, 4), (7, 4), (9, 3), (10, 3), (-1, 0), (15, 2)])
    out = tmp_path / "state_bars.png"
    assert bars.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    track = bars.track_rect("CR6")   # zygomatic right at 0.65: filled at 30 %, empty at 90 %
    y = track.top() + 2
    assert shot.pixelColor(track.left() + int(track.width() * 0.3), y).getRgb()[:3] == muscle_colour(10)
    assert shot.pixelColor(track.left() + int(track.width() * 0.9), y).getRgb()[:3] != muscle_colour(10)


def test_confidence_strip_and_lost_frames_grey_the_bars(qtbot, bars):
    from PySide6.QtGui import QColor
    from widgets.state_bars import CONFIDENCE_HEIGHT, LOST_FILL_COLOUR
    state = frame_state(m9=0.8)
    bars.set_state(state, [(-1, 0), (9, 3), (-1, 0)], [1.0, 0.2, 0.0], "tracked")
    assert bars.confidences() == {"CR3": 1.0, "CR5": 0.2, "CR8": 0.0} and not bars.lost
    track = bars.track_rect("CR5")
    shot = bars.grab().toImage()
    strip_y = track.bottom() - CONFIDENCE_HEIGHT // 2
    low = shot.pixelColor(track.left() + int(track.width() * 0.1), strip_y)
    assert low.red() > low.green()                       # 0.2: reddish
    cr3 = bars.track_rect("CR3")
    high = shot.pixelColor(cr3.left() + 20, cr3.bottom() - CONFIDENCE_HEIGHT // 2)
    assert high.green() > high.red()                     # 1.0: green
    assert shot.pixelColor(track.left() + 10, track.top() + 2).getRgb()[:3] == muscle_colour(9)
    bars.set_state(state, [(-1, 0), (9, 3), (-1, 0)], [0.0, 0.0, 0.0], "lost")
    assert bars.lost
    shot = bars.grab().toImage()
    assert shot.pixelColor(track.left() + 10, track.top() + 2) == QColor(LOST_FILL_COLOUR)
    with pytest.raises(ValueError, match="confidences"):
        bars.set_state(state, [(-1, 0)] * 3, [1.0])


def test_a_combination_bar_names_the_pseudo_muscle(qtbot, bars):
    from model.catalogue import pseudo_id
    wide = pseudo_id((9, 11))
    bars.set_state(frame_state(m9=0.6, m11=0.6), [(-1, 0), (wide, 3), (-1, 0)])
    assert bars.bars()["CR5"] == BarState(wide, 3, pytest.approx(0.6))
    shot = bars.grab().toImage()
    track = bars.track_rect("CR5")
    y = track.top() + 2
    assert shot.pixelColor(track.left() + int(track.width() * 0.4), y).getRgb()[:3] == \
        muscle_colour(9)
