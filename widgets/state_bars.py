"""The live state of every CR as a horizontal bar: muscle, level and intensity.

One row per CR: its name, then a track split into L level divisions, filled to the active
muscle's intensity in that muscle's colour (widgets.common.muscle_colour) and labelled with the
muscle name and level; a neutral CR shows an empty track and "neutral". `set_state` is meant to
be called every displayed frame (60 fps): it stores a few numbers and repaints only when they
change. With a confidence per CR (model.puppet: distance to the nearest signature relative to
the CR's training spread) a thin strip under the track shows it, red to green, and the
registration status is written at the track's right end; a lost frame greys every bar.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from PySide6.QtCore import QEvent, QPointF, QRect, QSize
from PySide6.QtGui import QColor, QPainter, QPen, QStaticText
from PySide6.QtWidgets import QSizePolicy, QWidget

from model.catalogue import DEFAULT_REGION_TITLES, N_MUSCLES, components, muscle_name
from widgets.common import muscle_colour, qcolor

ROW_HEIGHT = 22
LABEL_WIDTH = 130
MARGIN = 6
TRACK_COLOUR = QColor(70, 70, 70)
TICK_COLOUR = QColor(255, 255, 255, 60)
NEUTRAL_TEXT_COLOUR = QColor(170, 170, 170)
LOST_FILL_COLOUR = QColor(110, 110, 110)
CONFIDENCE_HEIGHT = 3
PILL_COLOUR = QColor(40, 40, 40, 200)


@dataclass(frozen=True)
class BarState:
    muscle: int          # catalogue id, -1 = neutral
    level: int           # 1..L, 0 for neutral
    intensity: float     # 0..1


NEUTRAL = BarState(-1, 0, 0.0)


class StateBars(QWidget):
    """Bars for CRs [(name, muscle ids)]; update with set_state(state_vector, region_states)."""

    def __init__(self, regions: Sequence[tuple[str, Sequence[int]]] = (), levels: int = 4,
                 titles: Mapping[str, str] = DEFAULT_REGION_TITLES,
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._titles = dict(titles)
        self._text_cache: dict[str, QStaticText] = {}
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.set_regions(regions, levels)

    def set_regions(self, regions: Sequence[tuple[str, Sequence[int]]], levels: int) -> None:
        self._regions = [(name, tuple(int(m) for m in muscles)) for name, muscles in regions]
        self._levels = max(int(levels), 1)
        self._bars = [NEUTRAL] * len(self._regions)
        self._confidence: list[float | None] = [None] * len(self._regions)
        self._status: str | None = None
        self.setMinimumHeight(self.sizeHint().height())
        self.updateGeometry()
        self.update()

    def set_state(self, state: np.ndarray,
                  region_states: Sequence[tuple[int, int]] | Mapping[str, tuple[int, int]],
                  confidence: Sequence[float] | None = None, status: str | None = None) -> None:
        """Show one frame's states. `state` is the (16,) intensity vector; `region_states` gives
        (muscle, level) per CR — a sequence in the order of the regions, or a mapping by name —
        with muscle -1 for neutral. The bar length is state[muscle]. `confidence` (0..1 per CR,
        in region order) and the registration `status` are shown when given; "lost" greys."""
        confidences = ([None] * len(self._regions) if confidence is None
                       else [round(float(c), 2) for c in confidence])
        if len(confidences) != len(self._regions):
            raise ValueError(f"{len(confidences)} confidences for {len(self._regions)} CRs")
        if status != self._status:
            self.update()
        for row, (old, new) in enumerate(zip(self._confidence, confidences)):
            if old != new:
                self.update(self._row_rect(row))
        self._confidence, self._status = confidences, status
        state = np.asarray(state, dtype=np.float32)
        if state.shape != (N_MUSCLES,):
            raise ValueError(f"state vector must have shape ({N_MUSCLES},), got {state.shape}")
        if isinstance(region_states, Mapping):
            pairs = [region_states.get(name, (-1, 0)) for name, _ in self._regions]
        else:
            pairs = list(region_states)
            if len(pairs) != len(self._regions):
                raise ValueError(f"{len(pairs)} region states for {len(self._regions)} CRs")
        # m may be a pseudo-muscle (a combination): its bar is its strongest muscle's intensity.
        bars = [BarState(int(m), int(k), float(np.clip(max(state[c] for c in components(m)),
                                                        0.0, 1.0))) if m >= 0 else NEUTRAL
                for m, k in pairs]
        # Repaint only the rows that changed: in a performance most CRs hold still.
        for row, (old, new) in enumerate(zip(self._bars, bars)):
            if old != new:
                self.update(self._row_rect(row))
        self._bars = bars

    def confidences(self) -> dict[str, float | None]:
        return {name: c for (name, _), c in zip(self._regions, self._confidence)}

    @property
    def lost(self) -> bool:
        return self._status == "lost"

    def bars(self) -> dict[str, BarState]:
        return {name: bar for (name, _), bar in zip(self._regions, self._bars)}

    def track_rect(self, region: str) -> QRect:
        """Where the region's bar track is drawn, in widget coordinates."""
        return self._track_rect([name for name, _ in self._regions].index(region))

    def _track_rect(self, row: int) -> QRect:
        top = MARGIN + row * ROW_HEIGHT
        return QRect(MARGIN + LABEL_WIDTH, top + 2, max(self.width() - 2 * MARGIN - LABEL_WIDTH, 10),
                     ROW_HEIGHT - 4)

    def _row_rect(self, row: int) -> QRect:
        return QRect(0, MARGIN + row * ROW_HEIGHT, self.width(), ROW_HEIGHT)

    def _text(self, text: str) -> QStaticText:
        """Laid-out text, cached: re-laying out ~20 strings per frame is most of a repaint."""
        static = self._text_cache.get(text)
        if static is None:
            static = self._text_cache[text] = QStaticText(text)
            static.prepare(font=self.font())
        return static

    def _draw_text(self, painter: QPainter, rect: QRect, text: str) -> None:
        """Left-aligned, vertically centred in `rect`."""
        static = self._text(text)
        painter.drawStaticText(QPointF(rect.left(), rect.top() + (rect.height() - static.size().height()) / 2),
                               static)

    def sizeHint(self) -> QSize:  # noqa: N802
        return QSize(LABEL_WIDTH + 260, 2 * MARGIN + ROW_HEIGHT * max(len(self._regions), 1))

    def changeEvent(self, event) -> None:  # noqa: N802
        if event.type() == QEvent.Type.FontChange:
            self._text_cache.clear()
        super().changeEvent(event)

    def paintEvent(self, event) -> None:  # noqa: N802
        painter = QPainter(self)
        painter.fillRect(event.rect(), self.palette().window())
        text_colour = self.palette().windowText().color()
        for row, ((name, _), bar) in enumerate(zip(self._regions, self._bars)):
            if not event.region().intersects(self._row_rect(row)):
                continue
            track = self._track_rect(row)
            label = QRect(MARGIN, track.top(), LABEL_WIDTH - MARGIN, track.height())
            title = self._titles.get(name)
            painter.setPen(text_colour)
            painter.setClipRect(label)
            self._draw_text(painter, label, f"{name} {title}" if title else name)
            painter.setClipping(False)
            self._paint_track(painter, track, bar)
            self._paint_confidence(painter, track, self._confidence[row])
        painter.end()

    def _paint_confidence(self, painter: QPainter, track: QRect, confidence: float | None) -> None:
        if confidence is None and self._status is None:
            return
        if confidence is not None:
            strip = QRect(track.left(), track.bottom() - CONFIDENCE_HEIGHT + 1,
                          round(track.width() * min(max(confidence, 0.0), 1.0)), CONFIDENCE_HEIGHT)
            colour = (LOST_FILL_COLOUR if self.lost else
                      QColor.fromHsvF(0.33 * min(max(confidence, 0.0), 1.0), 0.9, 0.9))
            painter.fillRect(strip, colour)
        text = " ".join(t for t in (None if confidence is None else f"{confidence:.2f}",
                                    self._status) if t)
        static = self._text(text)
        size = static.size()
        left = track.right() - size.width() - 6
        # on a dark pill: the bar under it may be any muscle's colour
        painter.fillRect(QRect(round(left) - 3, track.top() + 1, round(size.width()) + 6,
                               track.height() - CONFIDENCE_HEIGHT - 1), PILL_COLOUR)
        painter.setPen(QColor(220, 220, 220))
        painter.drawStaticText(QPointF(left, track.top() + (track.height() - size.height()) / 2),
                               static)

    def _paint_track(self, painter: QPainter, track: QRect, bar: BarState) -> None:
        painter.fillRect(track, TRACK_COLOUR)
        fill_colour = LOST_FILL_COLOUR if self.lost else qcolor(muscle_colour(components(bar.muscle)[0] if bar.muscle >= 0 else -1))
        filled = QRect(track.left(), track.top(), round(track.width() * bar.intensity),
                       track.height())
        if bar.muscle >= 0:
            painter.fillRect(filled, fill_colour)
        painter.setPen(QPen(TICK_COLOUR, 1))
        for k in range(1, self._levels):
            x = track.left() + round(track.width() * k / self._levels)
            painter.drawLine(x, track.top(), x, track.bottom())
        text_rect = track.adjusted(6, 0, -6, 0)
        if bar.muscle < 0:
            painter.setPen(NEUTRAL_TEXT_COLOUR)
            self._draw_text(painter, text_rect, "neutral")
            return
        # Progress-bar style: the label is drawn twice, clipped to the filled part in a colour
        # that reads on the muscle's colour, and to the empty track in white.
        text = f"{muscle_name(bar.muscle)}  L{bar.level}  {bar.intensity:.2f}"
        on_fill = QColor("black") if _luminance(fill_colour) > 150 else QColor("white")
        for clip, colour in ((filled, on_fill),
                             (QRect(filled.right() + 1, track.top(), track.width(), track.height()),
                              QColor("white"))):
            painter.setClipRect(clip & text_rect)
            painter.setPen(colour)
            self._draw_text(painter, text_rect, text)
        painter.setClipping(False)


def _luminance(colour: QColor) -> float:
    """Perceived brightness 0..255 (Rec. 601 weights): decides dark or light text."""
    return 0.299 * colour.red() + 0.587 * colour.green() + 0.114 * colour.blue()
