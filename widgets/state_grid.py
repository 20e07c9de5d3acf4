"""The grid of a character's CR states: region -> muscle -> level, with thumbnails.

One block per CR: a header with the CR's name and its fill count ("5/12"), then one row per
muscle of the CR with one cell per level 1..L. A filled state shows its sample's thumbnail (RGBA
over a checkerboard, aspect kept); an empty one is hatched with a dashed border and "empty".

Signals: `stateSelected(region, muscle, level)` when the user selects a cell (click or arrow
keys); `stateActivated(region, muscle, level)` on double-click or Enter (e.g. "paint this one").
`fileDropped(region, muscle, level, path)` when a file is dropped on a cell (import a sample).
Programmatic `select()` does not emit, so the app can mirror its own state without loops.
Right-click selects the cell under the cursor, for the app's context menu.
Keys: arrows move (left/right = level, up/down = muscle row, across CRs), Home/End = first/last
level of the row, Enter activates.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QPoint, QRect, QRectF, QSize, Qt, Signal
from PySide6.QtGui import QBrush, QColor, QFont, QImage, QPainter, QPen
from PySide6.QtWidgets import QScrollArea, QWidget

from model.catalogue import DEFAULT_REGION_TITLES, muscle_name
from widgets.preview import as_display_array, checkerboard_pixmap, fit_rect, qimage_from_array

State = tuple[str, int, int]          # (region name, muscle id, level 1..L)

MARGIN = 8
HEADER_HEIGHT = 26
LABEL_WIDTH = 150
GAP = 4
REGION_GAP = 10


@dataclass(frozen=True)
class _Row:
    region: str
    muscle: int
    top: int                           # y of the row's cells in surface coordinates


def _local_files(mime) -> list[str]:
    return [url.toLocalFile() for url in mime.urls() if url.isLocalFile()]


class _GridSurface(QWidget):
    """The painted grid; StateGrid wraps it in a scroll area."""

    def __init__(self, grid: "StateGrid") -> None:
        super().__init__()
        self._grid = grid
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setAcceptDrops(True)
        self._checker = checkerboard_pixmap(cell=5)

    def sizeHint(self) -> QSize:  # noqa: N802
        return self._grid._surface_size()

    def paintEvent(self, event) -> None:  # noqa: N802
        painter = QPainter(self)
        painter.fillRect(self.rect(), self.palette().base())
        self._grid._paint(painter, event.rect(), self._checker, self.hasFocus())
        painter.end()

    def mousePressEvent(self, event) -> None:  # noqa: N802
        # Right-click selects too, so the app's context-menu actions act on the cell clicked.
        state = self._grid.state_at(event.position().toPoint())
        if state is not None and event.button() in (Qt.MouseButton.LeftButton,
                                                    Qt.MouseButton.RightButton):
            self._grid._user_select(state)

    def dragEnterEvent(self, event) -> None:  # noqa: N802
        if _local_files(event.mimeData()):
            event.acceptProposedAction()

    def dragMoveEvent(self, event) -> None:  # noqa: N802
        if self._grid.state_at(event.position().toPoint()) is not None:
            event.acceptProposedAction()
        else:
            event.ignore()

    def dropEvent(self, event) -> None:  # noqa: N802
        state = self._grid.state_at(event.position().toPoint())
        files = _local_files(event.mimeData())
        if state is not None and files:
            event.acceptProposedAction()
            self._grid._user_select(state)
            self._grid.fileDropped.emit(*state, files[0])

    def mouseDoubleClickEvent(self, event) -> None:  # noqa: N802
        state = self._grid.state_at(event.position().toPoint())
        if state is not None:
            self._grid.stateActivated.emit(*state)

    def keyPressEvent(self, event) -> None:  # noqa: N802
        if not self._grid._navigate(event.key()):
            super().keyPressEvent(event)


class StateGrid(QScrollArea):
    """Thumbnails of every CR state; see the module docstring."""

    stateSelected = Signal(str, int, int)
    stateActivated = Signal(str, int, int)
    fileDropped = Signal(str, int, int, str)          # state, local path of the first file

    def __init__(self, regions: Sequence[tuple[str, Sequence[int]]] = (), levels: int = 4,
                 titles: Mapping[str, str] = DEFAULT_REGION_TITLES,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._titles = dict(titles)
        self._cell = QSize(64, 48)
        self._regions: list[tuple[str, tuple[int, ...]]] = []
        self._levels = 1
        self._rows: list[_Row] = []
        self._headers: dict[str, int] = {}           # region -> y of its header
        self._sources: dict[State, QImage] = {}      # full-size copies, for rescaling
        self._thumbs: dict[State, QImage] = {}
        self._selected: State | None = None
        self.surface = _GridSurface(self)
        self.setWidget(self.surface)
        self.setWidgetResizable(False)
        self.set_states(regions, levels)

    # -- structure and data -----------------------------------------------------------------
    def set_states(self, regions: Sequence[tuple[str, Sequence[int]]], levels: int) -> None:
        """Lay out the grid for CRs [(name, muscle ids)] with `levels` levels per muscle.
        Thumbnails of states that still exist are kept."""
        if levels < 1:
            raise ValueError(f"a state grid needs at least one level, got {levels}")
        self._regions = [(name, tuple(int(m) for m in muscles)) for name, muscles in regions]
        self._levels = levels
        valid = set(self.states())
        self._sources = {s: img for s, img in self._sources.items() if s in valid}
        self._thumbs = {s: img for s, img in self._thumbs.items() if s in valid}
        if self._selected not in valid:
            self._selected = None
        self._relayout()

    def states(self) -> list[State]:
        return [(name, m, k) for name, muscles in self._regions for m in muscles
                for k in range(1, self._levels + 1)]

    def set_thumbnail(self, region: str, muscle: int, level: int,
                      image: np.ndarray | None) -> None:
        """Show `image` (RGBA/RGB/gray numpy) for that state, or mark it empty with None."""
        state = (region, int(muscle), int(level))
        self._check_state(state)
        if image is None:
            self._sources.pop(state, None)
            self._thumbs.pop(state, None)
        else:
            self._sources[state] = qimage_from_array(as_display_array(image)).copy()
            self._thumbs[state] = self._scaled(self._sources[state])
        self.surface.update(self.cell_rect(*state).adjusted(-3, -3, 3, 3))
        self.surface.update(self._header_rect(region))

    def set_thumbnails(self, images: Mapping[State, np.ndarray | None]) -> None:
        """Set many thumbnails at once (e.g. a whole character); states not named keep theirs."""
        for (region, muscle, level), image in images.items():
            self.set_thumbnail(region, muscle, level, image)

    def clear_thumbnails(self) -> None:
        self._sources.clear()
        self._thumbs.clear()
        self.surface.update()

    def is_filled(self, region: str, muscle: int, level: int) -> bool:
        return (region, muscle, level) in self._thumbs

    def fill_count(self, region: str) -> tuple[int, int]:
        """(filled, total) states of a CR."""
        muscles = dict(self._regions)[region]
        filled = sum(1 for s in self._thumbs if s[0] == region)
        return filled, len(muscles) * self._levels

    def set_cell_size(self, width: int, height: int) -> None:
        self._cell = QSize(width, height)
        self._thumbs = {s: self._scaled(img) for s, img in self._sources.items()}
        self._relayout()

    # -- selection --------------------------------------------------------------------------
    def select(self, region: str, muscle: int, level: int) -> None:
        """Select a state from code (no signal) and scroll it into view."""
        state = (region, int(muscle), int(level))
        self._check_state(state)
        self._set_selected(state)

    def selected(self) -> State | None:
        return self._selected

    def _user_select(self, state: State) -> None:
        if state != self._selected:
            self._set_selected(state)
            self.stateSelected.emit(*state)

    def _set_selected(self, state: State | None) -> None:
        previous, self._selected = self._selected, state
        for s in (previous, state):
            if s is not None:
                self.surface.update(self.cell_rect(*s).adjusted(-4, -4, 4, 4))
        if state is not None:
            cell = self.cell_rect(*state)
            self.ensureVisible(cell.center().x(), cell.center().y(),
                               cell.width() // 2 + MARGIN, cell.height() // 2 + MARGIN)

    def _navigate(self, key: int) -> bool:
        """Move the selection for an arrow/Home/End key, activate on Enter; False if unhandled."""
        if not self._rows:
            return False
        if self._selected is None:
            if key in (Qt.Key.Key_Left, Qt.Key.Key_Right, Qt.Key.Key_Up, Qt.Key.Key_Down,
                       Qt.Key.Key_Home, Qt.Key.Key_End):
                self._user_select((self._rows[0].region, self._rows[0].muscle, 1))
                return True
            return False
        region, muscle, level = self._selected
        row = next(i for i, r in enumerate(self._rows) if (r.region, r.muscle) == (region, muscle))
        moves = {Qt.Key.Key_Left: (row, level - 1), Qt.Key.Key_Right: (row, level + 1),
                 Qt.Key.Key_Up: (row - 1, level), Qt.Key.Key_Down: (row + 1, level),
                 Qt.Key.Key_Home: (row, 1), Qt.Key.Key_End: (row, self._levels)}
        if key in (Qt.Key.Key_Return, Qt.Key.Key_Enter):
            self.stateActivated.emit(*self._selected)
            return True
        if key not in moves:
            return False
        new_row, new_level = moves[key]
        new_row = min(max(new_row, 0), len(self._rows) - 1)
        new_level = min(max(new_level, 1), self._levels)
        target = self._rows[new_row]
        self._user_select((target.region, target.muscle, new_level))
        return True

    # -- geometry ---------------------------------------------------------------------------
    def cell_rect(self, region: str, muscle: int, level: int) -> QRect:
        """Rectangle of a state's cell in `surface` coordinates."""
        row = next(r for r in self._rows if (r.region, r.muscle) == (region, muscle))
        x = MARGIN + LABEL_WIDTH + (level - 1) * (self._cell.width() + GAP)
        return QRect(x, row.top, self._cell.width(), self._cell.height())

    def state_at(self, pos) -> State | None:
        """The state whose cell contains `pos` (surface coordinates), if any."""
        for row in self._rows:
            if row.top <= pos.y() < row.top + self._cell.height():
                level = (pos.x() - MARGIN - LABEL_WIDTH) // (self._cell.width() + GAP) + 1
                if 1 <= level <= self._levels and self.cell_rect(
                        row.region, row.muscle, level).contains(pos):
                    return (row.region, row.muscle, level)
        return None

    def _relayout(self) -> None:
        self._rows, self._headers = [], {}
        y = MARGIN
        for name, muscles in self._regions:
            self._headers[name] = y
            y += HEADER_HEIGHT
            for m in muscles:
                self._rows.append(_Row(name, m, y))
                y += self._cell.height() + GAP
            y += REGION_GAP
        self.surface.resize(self._surface_size())
        self.surface.update()

    def _surface_size(self) -> QSize:
        width = MARGIN * 2 + LABEL_WIDTH + self._levels * (self._cell.width() + GAP)
        height = (self._rows[-1].top + self._cell.height() + MARGIN) if self._rows else MARGIN * 2
        return QSize(width, height)

    def _header_rect(self, region: str) -> QRect:
        return QRect(0, self._headers[region], self._surface_size().width(), HEADER_HEIGHT)

    def _check_state(self, state: State) -> None:
        region, muscle, level = state
        muscles = dict(self._regions).get(region)
        if muscles is None or muscle not in muscles or not 1 <= level <= self._levels:
            raise KeyError(f"no state {state} in this grid")

    def _scaled(self, image: QImage) -> QImage:
        target = fit_rect(image.width(), image.height(), QRectF(0, 0, self._cell.width() - 4,
                                                                self._cell.height() - 4))
        return image.scaled(max(int(target.width()), 1), max(int(target.height()), 1),
                            Qt.AspectRatioMode.IgnoreAspectRatio,
                            Qt.TransformationMode.SmoothTransformation)

    # -- drawing ----------------------------------------------------------------------------
    def _paint(self, painter: QPainter, dirty: QRect, checker, focused: bool) -> None:
        palette = self.surface.palette()
        text_colour = palette.text().color()
        for name in self._headers:
            header = self._header_rect(name)
            if header.intersects(dirty):
                self._paint_header(painter, name, header, text_colour)
        for row in self._rows:
            label = QRect(MARGIN, row.top, LABEL_WIDTH - GAP, self._cell.height())
            if label.intersects(dirty):
                painter.setPen(text_colour)
                painter.drawText(label, Qt.AlignmentFlag.AlignVCenter | Qt.AlignmentFlag.AlignLeft,
                                 muscle_name(row.muscle).replace("+", " +\n"))  # a pseudo-muscle on lines
            for level in range(1, self._levels + 1):
                cell = self.cell_rect(row.region, row.muscle, level)
                if cell.adjusted(-4, -4, 4, 4).intersects(dirty):
                    self._paint_cell(painter, (row.region, row.muscle, level), cell, checker,
                                     palette, focused)

    def _paint_header(self, painter: QPainter, region: str, rect: QRect, text_colour) -> None:
        filled, total = self.fill_count(region)
        title = self._titles.get(region)
        font = QFont(painter.font())
        font.setBold(True)
        painter.setFont(font)
        painter.setPen(text_colour)
        text_rect = rect.adjusted(MARGIN, 0, -MARGIN, 0)
        label = f"{region}  {title}" if title else region
        painter.drawText(text_rect, Qt.AlignmentFlag.AlignVCenter | Qt.AlignmentFlag.AlignLeft, label)
        font.setBold(False)
        painter.setFont(font)
        complete = filled == total
        painter.setPen(QColor(40, 150, 60) if complete else text_colour)
        painter.drawText(text_rect, Qt.AlignmentFlag.AlignVCenter | Qt.AlignmentFlag.AlignRight,
                         f"{filled}/{total}")
        painter.setPen(QPen(QColor(128, 128, 128, 120), 1))
        painter.drawLine(rect.left() + MARGIN, rect.bottom(), rect.right() - MARGIN, rect.bottom())

    def _paint_cell(self, painter: QPainter, state: State, cell: QRect, checker, palette,
                    focused: bool) -> None:
        thumb = self._thumbs.get(state)
        if thumb is None:
            painter.fillRect(cell, QColor(128, 128, 128, 30))
            painter.fillRect(cell, QBrush(QColor(128, 128, 128, 110), Qt.BrushStyle.BDiagPattern))
            painter.setPen(QPen(QColor(128, 128, 128), 1, Qt.PenStyle.DashLine))
            painter.drawRect(cell.adjusted(0, 0, -1, -1))
            painter.setPen(QColor(110, 110, 110))
            painter.drawText(cell, Qt.AlignmentFlag.AlignCenter, "empty")
        else:
            target = fit_rect(thumb.width(), thumb.height(), QRectF(cell.adjusted(2, 2, -2, -2)))
            painter.fillRect(target, checker)
            painter.drawImage(target, thumb)
            painter.setPen(QPen(QColor(128, 128, 128), 1))
            painter.drawRect(cell.adjusted(0, 0, -1, -1))
        # The level number on a small tab so it reads over any thumbnail.
        tab = painter.fontMetrics().boundingRect(str(state[2])).adjusted(-2, 0, 2, 0)
        tab.moveTopLeft(cell.topLeft() + QPoint(1, 1))
        painter.fillRect(tab, QColor(255, 255, 255, 190))
        painter.setPen(QColor(40, 40, 40))
        painter.drawText(tab, Qt.AlignmentFlag.AlignCenter, str(state[2]))
        if state == self._selected:
            colour = palette.highlight().color()
            if not focused:
                colour.setAlpha(150)
            painter.setPen(QPen(colour, 3))
            painter.drawRect(cell.adjusted(-2, -2, 1, 1))
