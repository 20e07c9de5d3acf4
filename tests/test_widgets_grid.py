"""StateGrid: click and keyboard selection, fill counts, thumbnails (offscreen)."""
import numpy as np
import pytest
from PySide6.QtCore import QEvent, QMimeData, QPoint, QPointF, Qt, QUrl
from PySide6.QtGui import QDragEnterEvent, QDragMoveEvent, QDropEvent
from PySide6.QtWidgets import QApplication

from widgets.state_grid import StateGrid

pytestmark = pytest.mark.gui

REGIONS = [("CR3", (4, 6)), ("CR5", (9, 11, 13)), ("CR8", (15,))]


def sample(colour, w=40, h=30):
    img = np.zeros((h, w, 4), np.uint8)
    img[4:-4, 4:-4] = (*colour, 255)
    return img


@pytest.fixture
def grid(qtbot):
    widget = StateGrid(REGIONS, levels=4)
    widget.resize(520, 700)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    return widget


def record(signal):
    calls = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_click_selects_a_state(qtbot, grid):
    selected = record(grid.stateSelected)
    cell = grid.cell_rect("CR5", 11, 3)
    qtbot.mouseClick(grid.surface, Qt.MouseButton.LeftButton, pos=cell.center())
    assert selected == [("CR5", 11, 3)] and grid.selected() == ("CR5", 11, 3)
    qtbot.mouseClick(grid.surface, Qt.MouseButton.LeftButton, pos=cell.center())
    assert len(selected) == 1                                   # same cell: no new signal
    qtbot.mouseClick(grid.surface, Qt.MouseButton.LeftButton, pos=QPoint(2, 2))   # margin
    assert grid.selected() == ("CR5", 11, 3)
    activated = record(grid.stateActivated)
    qtbot.mouseDClick(grid.surface, Qt.MouseButton.LeftButton, pos=cell.center())
    assert activated == [("CR5", 11, 3)]


def test_keyboard_navigation_crosses_rows_and_regions(qtbot, grid):
    selected = record(grid.stateSelected)
    grid.surface.setFocus()
    qtbot.keyClick(grid.surface, Qt.Key.Key_Right)        # nothing selected: first cell
    assert grid.selected() == ("CR3", 4, 1)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Right)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Down)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Down)          # CR3/6 -> CR5/9
    assert grid.selected() == ("CR5", 9, 2)
    qtbot.keyClick(grid.surface, Qt.Key.Key_End)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Right)         # clamps at the last level
    assert grid.selected() == ("CR5", 9, 4)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Home)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Up)
    assert grid.selected() == ("CR3", 6, 1)
    assert len(selected) == 7                              # the clamped move emitted nothing
    activated = record(grid.stateActivated)
    qtbot.keyClick(grid.surface, Qt.Key.Key_Return)
    assert activated == [("CR3", 6, 1)]
    grid.select("CR8", 15, 2)                              # from code: no signal
    assert grid.selected() == ("CR8", 15, 2) and len(selected) == 7


def test_fill_count_and_thumbnails(qtbot, grid):
    assert grid.fill_count("CR5") == (0, 12)
    grid.set_thumbnail("CR5", 9, 1, sample((255, 0, 0)))
    grid.set_thumbnails({("CR5", 9, 2): sample((0, 255, 0)), ("CR5", 13, 4): sample((0, 0, 255)),
                         ("CR8", 15, 1): sample((9, 9, 9))})
    assert grid.fill_count("CR5") == (3, 12) and grid.fill_count("CR8") == (1, 4)
    assert grid.is_filled("CR5", 13, 4) and not grid.is_filled("CR5", 13, 3)
    grid.set_thumbnail("CR5", 9, 2, None)
    assert grid.fill_count("CR5") == (2, 12)
    with pytest.raises(KeyError):
        grid.set_thumbnail("CR5", 15, 1, sample((1, 1, 1)))       # mentalis is not in CR5
    with pytest.raises(KeyError):
        grid.set_thumbnail("CR5", 9, 5, sample((1, 1, 1)))        # only 4 levels

    shot = grid.surface.grab().toImage()
    red = grid.cell_rect("CR5", 9, 1).center()
    assert shot.pixelColor(red).getRgb()[:3] == (255, 0, 0)
    empty = grid.cell_rect("CR5", 9, 3).center()
    assert shot.pixelColor(empty).getRgb()[:3] != (255, 0, 0)


def test_relayout_keeps_existing_thumbnails(qtbot, grid):
    grid.set_thumbnail("CR5", 9, 1, sample((255, 0, 0)))
    grid.set_thumbnail("CR3", 4, 1, sample((255, 0, 0)))
    grid.select("CR3", 4, 1)
    grid.set_states([("CR5", (9, 11))], levels=2)
    assert grid.fill_count("CR5") == (1, 4) and grid.selected() is None
    assert grid.states() == [("CR5", 9, 1), ("CR5", 9, 2), ("CR5", 11, 1), ("CR5", 11, 2)]


def test_screenshot(qtbot, grid, tmp_path):
    rng = np.random.default_rng(0)
    for region, muscles in REGIONS:
        for m in muscles:
            for level in range(1, 5):
                if rng.random() < 0.6:
                    img = sample(tuple(int(v) for v in rng.integers(40, 255, 3)), 60, 36)
                    img[10:26, 10 + level * 8:20 + level * 8] = (30, 30, 30, 255)
                    grid.set_thumbnail(region, m, level, img)
    grid.select("CR5", 11, 2)
    grid.surface.setFocus()
    out = tmp_path / "state_grid.png"
    assert grid.grab().save(str(out))
    from PySide6.QtGui import QImage
    shot = QImage(str(out))
    states = grid.states()
    filled = [s for s in states if grid.is_filled(*s)]
    empty = [s for s in states if not grid.is_filled(*s)]
    assert filled and empty

    def centre(state):
        rect = grid.cell_rect(*state)
        point = grid.surface.mapTo(grid, rect.center())
        return shot.pixelColor(point.x(), point.y()).getRgb()[:3]
    # every empty cell looks alike; a filled one shows its thumbnail instead
    assert len({centre(s) for s in empty}) == 1
    assert any(centre(s) != centre(empty[0]) for s in filled)


def test_right_click_selects_and_a_dropped_file_names_its_cell(qtbot, grid, tmp_path):
    qtbot.mouseClick(grid.surface, Qt.MouseButton.RightButton, pos=grid.cell_rect("CR8", 15, 2).center())
    assert grid.selected() == ("CR8", 15, 2)
    path = tmp_path / "smile.png"
    path.write_bytes(b"")
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    dropped = record(grid.fileDropped)
    target = QPointF(grid.cell_rect("CR5", 13, 4).center())
    for event_type in (QEvent.Type.DragEnter, QEvent.Type.DragMove):
        cls = QDragEnterEvent if event_type == QEvent.Type.DragEnter else QDragMoveEvent
        event = cls(target, Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton,
                    Qt.KeyboardModifier.NoModifier)
        QApplication.sendEvent(grid.surface, event)
        assert event.isAccepted()
    drop = QDropEvent(target, Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton,
                      Qt.KeyboardModifier.NoModifier)
    QApplication.sendEvent(grid.surface, drop)
    assert dropped == [("CR5", 13, 4, str(path))] and grid.selected() == ("CR5", 13, 4)
