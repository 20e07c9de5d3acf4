"""Timeline: the Labels page's view of the calibration video over frame numbers.

Top area: a motion-energy curve (normalised to [0, 1]) and problem markers. Below: one row per
gesture holding its P/A/N bands (positive / apex / negative, coloured by phase); a segment
``start..end`` (inclusive frames) covers ``[start - 0.5, end + 0.5]``. Segments with a per-CR
override (``regions``) get a dashed outline.

Mouse: press in the energy area (or on the playhead) and drag to scrub -> ``playheadMoved``;
drag a band edge -> ``segmentEdited(index, (old_start, old_end), (new_start, new_end))`` once at
the release (``segmentPreview`` while dragging), snapped to integer frames and clamped to the
video and to the segment's other edge; drag a band's body to move it (same signal); a click on
a band selects it (``segmentSelected``); click a problem marker -> ``problemClicked``; drag on the
empty band area pans, the wheel zooms the frame axis.

Keyboard: Left/Right step the playhead (Shift: 10 frames), Home/End; P/A/N ->
``phaseStartRequested(phase, playhead)``; [ and ] set the selected segment's start / end to the
playhead (``segmentEdited``); Delete -> ``segmentDeleteRequested(index)``.

The widget applies its own edits before emitting; the setters emit nothing (undo/redo can call
them).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Sequence

import numpy as np
import pyqtgraph as pg
from PySide6 import QtCore, QtGui, QtWidgets

from model.catalogue import GESTURES
from widgets.common import (PHASE_COLOURS, PHASE_LETTERS, PLAYHEAD_COLOUR, PROBLEM_COLOUR,
                            SELECTION_COLOUR, fit_axis_to_labels, qcolor)

Qt = QtCore.Qt
ROW_HEIGHT = 0.32     # height of one gesture row, in units of the (normalised) energy axis
BAND_FILL = 0.8       # fraction of the row a band fills
MARKER_Y = 1.08       # problem markers sit just above the energy curve


class SegmentSpan(NamedTuple):
    gesture: str
    phase: str
    start: int
    end: int
    regions: tuple[str, ...] | None = None


def _as_span(segment: Any) -> SegmentSpan:
    """A ``model.labels.Segment``, a labels.json-style dict or a tuple -> SegmentSpan."""
    if isinstance(segment, dict):
        get = segment.get
    elif isinstance(segment, tuple) and not hasattr(segment, "gesture"):
        return SegmentSpan(*segment)
    else:
        def get(key, default=None):
            return getattr(segment, key, default)
    regions = get("regions", None)
    return SegmentSpan(str(get("gesture")), str(get("phase")), int(get("start")), int(get("end")),
                       None if regions is None else tuple(regions))


@dataclass
class _Drag:
    index: int
    part: str                 # "start", "end" or "body"
    x0: float                 # frame coordinate of the press
    before: tuple[int, int]


PHASE_LETTER = {phase: letter for letter, phase in PHASE_LETTERS.items()}
MIN_LETTER_PX = 9.0   # a band narrower than this on screen shows its colour only


class PhaseBand(QtWidgets.QGraphicsRectItem):
    """A segment's band with its phase letter (P, A, N) in the middle when it is wide enough,
    so the phases do not rest on colour alone."""

    letter = ""

    def paint(self, painter, option, widget=None) -> None:
        super().paint(painter, option, widget)
        if not self.letter:
            return
        rect = painter.transform().mapRect(self.rect())
        if rect.width() < MIN_LETTER_PX or rect.height() < MIN_LETTER_PX:
            return
        painter.save()
        painter.resetTransform()
        font = painter.font()
        font.setPixelSize(int(min(rect.height() * 0.7, 13)))
        font.setBold(True)
        painter.setFont(font)
        painter.setPen(QtGui.QColor(255, 255, 255))
        painter.drawText(rect, Qt.AlignmentFlag.AlignCenter, self.letter)
        painter.restore()


class Timeline(pg.PlotWidget):
    segmentEdited = QtCore.Signal(int, object, object)  # index, (start, end) old, new
    segmentPreview = QtCore.Signal(int, int, int)       # index, start, end (live)
    segmentSelected = QtCore.Signal(int)                # -1 = none
    segmentDeleteRequested = QtCore.Signal(int)
    playheadMoved = QtCore.Signal(int)
    phaseStartRequested = QtCore.Signal(str, int)       # phase name, frame
    problemClicked = QtCore.Signal(int)                 # index into set_problems' list

    EDGE_PX = 5      # grab distance around a band edge, in screen pixels
    MARKER_PX = 7

    def __init__(self, parent: QtWidgets.QWidget | None = None):
        super().__init__(parent)
        self._n_frames = 1
        self._rows: list[str] = list(GESTURES)
        self._spans: list[SegmentSpan] = []
        self._bands: list[QtWidgets.QGraphicsRectItem] = []
        self._selected = -1
        self._playhead = 0
        self._problems: list[tuple[int, str]] = []
        self._drag: _Drag | None = None
        self._scrubbing = False
        self._stripes: list[pg.LinearRegionItem] = []

        self.vb = self.plotItem.getViewBox()
        self.vb.setMouseEnabled(x=True, y=False)
        self.vb.setMenuEnabled(False)
        self.plotItem.hideButtons()
        self.plotItem.setLabel("bottom", "frame")
        self.energyCurve = self.plot([], [], pen=pg.mkPen((200, 200, 200), width=1.5))
        self.playheadLine = pg.InfiniteLine(0, angle=90, movable=False,
                                            pen=pg.mkPen(PLAYHEAD_COLOUR, width=2))
        self.playheadLine.setZValue(30)
        self.addItem(self.playheadLine)
        self.problemMarkers = pg.ScatterPlotItem(symbol="t", size=11, pen=pg.mkPen("k"),
                                                 brush=pg.mkBrush(PROBLEM_COLOUR))
        self.problemMarkers.setZValue(25)
        self.addItem(self.problemMarkers)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.viewport().setMouseTracking(True)
        self._relayout()

    # ------------------------------------------------------------------ data (no signals)
    def set_frame_count(self, n_frames: int) -> None:
        if n_frames < 1:
            raise ValueError(f"timeline: frame count must be >= 1, got {n_frames}")
        self._n_frames = int(n_frames)
        self._playhead = min(self._playhead, self._n_frames - 1)
        self.playheadLine.setValue(self._playhead)
        lo, hi = -0.5, self._n_frames - 0.5
        margin = 0.02 * (hi - lo)
        self.vb.setLimits(xMin=lo - margin, xMax=hi + margin, minXRange=5)
        self.vb.setXRange(lo, hi, padding=0.01)

    def frame_count(self) -> int:
        return self._n_frames

    def set_energy(self, energy: np.ndarray | None) -> None:
        """Motion energy per frame (any scale; drawn normalised). Sets the frame count when
        none was set; otherwise its length must match it."""
        if energy is None:
            self.energyCurve.setData([], [])
            return
        values = np.asarray(energy, dtype=np.float64).ravel()
        if self._n_frames <= 1 and len(values) > 1:
            self.set_frame_count(len(values))
        elif len(values) != self._n_frames:
            raise ValueError(f"timeline: energy has {len(values)} values for "
                             f"{self._n_frames} frames")
        peak = np.nanmax(values) if values.size else 0.0
        self.energyCurve.setData(np.arange(len(values)), values / peak if peak > 0 else values)

    def set_rows(self, gestures: Sequence[str]) -> None:
        """Order of the gesture rows (default: the catalogue's calibration order)."""
        self._rows = list(gestures)
        self.set_segments(self._spans)

    def rows(self) -> list[str]:
        return list(self._rows)

    def set_segments(self, segments: Sequence[Any]) -> None:
        """Replace the bands; accepts ``model.labels.Segment`` objects, labels.json dicts or
        ``(gesture, phase, start, end[, regions])`` tuples. Unknown gestures get extra rows."""
        spans = [_as_span(s) for s in segments]
        for s in spans:
            if s.phase not in PHASE_COLOURS:
                raise ValueError(f"timeline: segment {s} has unknown phase {s.phase!r}")
            if s.gesture not in self._rows:
                self._rows.append(s.gesture)
        for band in self._bands:
            self.removeItem(band)
        self._spans = spans
        self._bands = [self._make_band() for _ in spans]
        if self._selected >= len(spans):
            self._selected = -1
        self._relayout()

    def segments(self) -> list[SegmentSpan]:
        return list(self._spans)

    def set_segment_span(self, index: int, start: int, end: int) -> None:
        self._spans[index] = self._spans[index]._replace(start=int(start), end=int(end))
        self._place_band(index)

    def selected_index(self) -> int:
        return self._selected

    def set_selected_index(self, index: int) -> None:
        """Select segment ``index`` (-1 = none); emits segmentSelected when it changes."""
        index = index if 0 <= index < len(self._spans) else -1
        if index == self._selected:
            return
        self._selected = index
        for i in range(len(self._bands)):
            self._style_band(i)
        self.segmentSelected.emit(index)

    def playhead(self) -> int:
        return self._playhead

    def set_playhead(self, frame: int) -> None:
        self._playhead = int(np.clip(frame, 0, self._n_frames - 1))
        self.playheadLine.setValue(self._playhead)

    def set_problems(self, problems: Sequence[tuple[int, str]]) -> None:
        """Markers ``[(frame, message), ...]`` above the curve (e.g. from Labels.validate)."""
        self._problems = [(int(f), str(m)) for f, m in problems]
        frames = [f for f, _ in self._problems]
        self.problemMarkers.setData(frames, [MARKER_Y] * len(frames),
                                    data=[m for _, m in self._problems])
        self.problemMarkers.setToolTip("\n".join(f"{f}: {m}" for f, m in self._problems))

    # ------------------------------------------------------------------------ layout
    def _row_top(self, row: int) -> float:
        return -row * ROW_HEIGHT

    def _row_of(self, y: float) -> int | None:
        row = int(np.floor(-y / ROW_HEIGHT))
        return row if y < 0 and row < len(self._rows) else None

    def _relayout(self) -> None:
        labels = ["energy"] + self._rows
        ticks = [(self._row_top(r) - ROW_HEIGHT / 2, name) for r, name in enumerate(self._rows)]
        self.getAxis("left").setTicks([[(0.5, "energy")] + ticks, []])
        fit_axis_to_labels(self.getAxis("left"), labels)
        for stripe in self._stripes:
            self.removeItem(stripe)
        self._stripes = [self._make_stripe(r) for r in range(1, len(self._rows), 2)]
        self.vb.setYRange(-len(self._rows) * ROW_HEIGHT, MARKER_Y + 0.06, padding=0)
        for i in range(len(self._bands)):
            self._place_band(i)

    def _make_stripe(self, row: int) -> pg.LinearRegionItem:
        """A faint background behind every other gesture row, to read rows across."""
        top = self._row_top(row)
        stripe = pg.LinearRegionItem((top - ROW_HEIGHT, top), orientation="horizontal",
                                     movable=False, brush=pg.mkBrush(255, 255, 255, 14),
                                     pen=pg.mkPen(None))
        stripe.setZValue(-10)
        stripe.setAcceptedMouseButtons(Qt.MouseButton.NoButton)
        self.addItem(stripe)
        return stripe

    def _make_band(self) -> QtWidgets.QGraphicsRectItem:
        band = PhaseBand()
        self.addItem(band)
        return band

    def _place_band(self, index: int) -> None:
        s = self._spans[index]
        row = self._rows.index(s.gesture)
        height = ROW_HEIGHT * BAND_FILL
        top = self._row_top(row) - (ROW_HEIGHT - height) / 2 - height
        band = self._bands[index]
        band.setRect(QtCore.QRectF(s.start - 0.5, top, s.end - s.start + 1, height).normalized())
        scope = f" [{', '.join(s.regions)}]" if s.regions else ""
        band.setToolTip(f"#{index} {s.gesture} {s.phase} {s.start}-{s.end}{scope}")
        self._style_band(index)

    def _style_band(self, index: int) -> None:
        s, band = self._spans[index], self._bands[index]
        selected = index == self._selected
        pen = QtGui.QPen(qcolor(SELECTION_COLOUR if selected else (20, 20, 20)),
                         2.5 if selected else 1)
        pen.setCosmetic(True)
        if s.regions is not None:
            pen.setStyle(Qt.PenStyle.DashLine)
        band.setPen(pen)
        band.setBrush(QtGui.QBrush(qcolor(PHASE_COLOURS[s.phase], 230 if selected else 170)))
        band.letter = PHASE_LETTER.get(s.phase, "")
        band.setZValue(12 if selected else 10)

    # ------------------------------------------------------------------- hit testing
    def _frame_units_per_pixel(self) -> float:
        return float(self.vb.viewPixelSize()[0])

    def _view_pos(self, ev: QtGui.QMouseEvent) -> QtCore.QPointF | None:
        scene_pos = self.mapToScene(ev.position().toPoint())
        if not self.vb.sceneBoundingRect().contains(scene_pos):
            return None
        return self.vb.mapSceneToView(scene_pos)

    def _hit_band(self, x: float, y: float) -> tuple[int, str] | None:
        """(segment index, "start" | "end" | "body") under (x, y). Near a shared boundary the
        band under the cursor wins, so adjacent P|A|N edges stay separately draggable."""
        row = self._row_of(y)
        if row is None or not self._spans:
            return None
        gesture = self._rows[row]
        idx = np.array([i for i, s in enumerate(self._spans) if s.gesture == gesture], int)
        if idx.size == 0:
            return None
        lo = np.array([self._spans[i].start for i in idx]) - 0.5
        hi = np.array([self._spans[i].end for i in idx]) + 0.5
        tol = self.EDGE_PX * self._frame_units_per_pixel()
        d_lo, d_hi = np.abs(x - lo), np.abs(x - hi)
        inside = (x >= np.minimum(lo, hi)) & (x <= np.maximum(lo, hi))
        near = np.minimum(d_lo, d_hi)
        candidates = np.flatnonzero((near <= tol) | inside)
        if candidates.size == 0:
            return None
        # prefer an edge within reach, then the band containing x, then the nearer edge
        best = min(candidates, key=lambda k: (near[k] > tol, not inside[k], near[k]))
        if near[best] > tol:
            return int(idx[best]), "body"
        return int(idx[best]), "start" if d_lo[best] <= d_hi[best] else "end"

    def _hit_problem(self, x: float, y: float) -> int | None:
        if not self._problems:
            return None
        px_x = self._frame_units_per_pixel()
        px_y = float(self.vb.viewPixelSize()[1])
        frames = np.array([f for f, _ in self._problems], float)
        d = np.hypot((frames - x) / px_x, (MARKER_Y - y) / px_y)
        return int(d.argmin()) if d.min() <= self.MARKER_PX else None

    # -------------------------------------------------------------------------- mouse
    def mousePressEvent(self, ev: QtGui.QMouseEvent) -> None:
        pos = self._view_pos(ev)
        if ev.button() != Qt.MouseButton.LeftButton or pos is None:
            super().mousePressEvent(ev)
            return
        self.setFocus()
        x, y = pos.x(), pos.y()
        problem = self._hit_problem(x, y)
        hit = self._hit_band(x, y)
        if problem is not None:
            self._user_moves_playhead(self._problems[problem][0])
            self.problemClicked.emit(problem)
        elif hit is not None:
            index, part = hit
            self.set_selected_index(index)
            s = self._spans[index]
            self._drag = _Drag(index, part, x, (s.start, s.end))
        elif y >= 0 or abs(x - self._playhead) <= self.EDGE_PX * self._frame_units_per_pixel():
            self._scrubbing = True
            self._user_moves_playhead(round(x))
        else:
            self.set_selected_index(-1)
            super().mousePressEvent(ev)
            return
        ev.accept()

    def mouseMoveEvent(self, ev: QtGui.QMouseEvent) -> None:
        x = self.vb.mapSceneToView(self.mapToScene(ev.position().toPoint())).x()
        if self._scrubbing:
            self._user_moves_playhead(round(x))
        elif self._drag is not None:
            self._drag_to(x)
        else:
            self._update_cursor(ev)
            super().mouseMoveEvent(ev)
            return
        ev.accept()

    def mouseReleaseEvent(self, ev: QtGui.QMouseEvent) -> None:
        if self._scrubbing:
            self._scrubbing = False
        elif self._drag is not None:
            drag, self._drag = self._drag, None
            s = self._spans[drag.index]
            if (s.start, s.end) != drag.before:
                self.segmentEdited.emit(drag.index, drag.before, (s.start, s.end))
        else:
            super().mouseReleaseEvent(ev)
            return
        ev.accept()

    def _drag_to(self, x: float) -> None:
        drag = self._drag
        start, end = drag.before
        delta = round(x - drag.x0)
        last = self._n_frames - 1
        if drag.part == "start":
            start = int(np.clip(start + delta, 0, end))
        elif drag.part == "end":
            end = int(np.clip(end + delta, start, last))
        else:
            delta = int(np.clip(delta, -start, last - end))
            start, end = start + delta, end + delta
        s = self._spans[drag.index]
        if (start, end) != (s.start, s.end):
            self.set_segment_span(drag.index, start, end)
            self.segmentPreview.emit(drag.index, start, end)

    def dragged_edge_frame(self) -> int | None:
        """The frame under the edge being dragged (a moved band's start), None when no drag."""
        drag = self._drag
        if drag is None:
            return None
        s = self._spans[drag.index]
        return s.end if drag.part == "end" else s.start

    def _update_cursor(self, ev: QtGui.QMouseEvent) -> None:
        pos = self._view_pos(ev)
        hit = None if pos is None else self._hit_band(pos.x(), pos.y())
        if hit is not None and hit[1] != "body":
            self.viewport().setCursor(Qt.CursorShape.SizeHorCursor)
        else:
            self.viewport().unsetCursor()

    def _user_moves_playhead(self, frame: int) -> None:
        before = self._playhead
        self.set_playhead(frame)
        if self._playhead != before:
            self.playheadMoved.emit(self._playhead)

    # ----------------------------------------------------------------------- keyboard
    def keyPressEvent(self, ev: QtGui.QKeyEvent) -> None:
        key, text = ev.key(), ev.text().upper()
        step = 10 if ev.modifiers() & Qt.KeyboardModifier.ShiftModifier else 1
        if key == Qt.Key.Key_Left:
            self._user_moves_playhead(self._playhead - step)
        elif key == Qt.Key.Key_Right:
            self._user_moves_playhead(self._playhead + step)
        elif key == Qt.Key.Key_Home:
            self._user_moves_playhead(0)
        elif key == Qt.Key.Key_End:
            self._user_moves_playhead(self._n_frames - 1)
        elif text in PHASE_LETTERS:
            self.phaseStartRequested.emit(PHASE_LETTERS[text], self._playhead)
        elif key in (Qt.Key.Key_BracketLeft, Qt.Key.Key_BracketRight) and self._selected >= 0:
            self._set_selected_edge("start" if key == Qt.Key.Key_BracketLeft else "end")
        elif key in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace) and self._selected >= 0:
            self.segmentDeleteRequested.emit(self._selected)
        else:
            super().keyPressEvent(ev)
            return
        ev.accept()

    def _set_selected_edge(self, part: str) -> None:
        """[ / ]: the selected segment's start / end jumps to the playhead, unless that would
        put start after end."""
        s = self._spans[self._selected]
        before = (s.start, s.end)
        after = (self._playhead, s.end) if part == "start" else (s.start, self._playhead)
        if after[0] > after[1] or after == before:
            return
        self.set_segment_span(self._selected, *after)
        self.segmentEdited.emit(self._selected, before, after)
