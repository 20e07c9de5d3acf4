"""VideoTransport: play / step / scrub a video, the current frame in words, and the tracking
strip of every frame's registration under the scrubber (widgets.tracking_strip).

Emits ``frame_requested(index)`` when the scrubber moves (dragged, stepped, or a click on the
strip), ``play_toggled(playing)``; ``step(delta)`` moves the scrubber. ``set_frame_count(n,
live)`` starts over with a video of ``n`` frames (a live source has no scrubber). The Play
button's text follows its state; the caller runs the clock.
"""
from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QHBoxLayout, QLabel, QPushButton, QSlider, QVBoxLayout, QWidget

from widgets.tracking_strip import TrackingStrip

TOOLTIPS = {
    "play_button": "Play / pause the video (Space)",
    "back_button": "Step one frame back (←)",
    "forward_button": "Step one frame forward (→)",
    "scrubber": "Scrub the video; the strip below shows each frame's registration (←/→ step)",
    "strip": "Each frame's registration: green tracked, amber re-detected, blue seeded, red "
             "lost, violet below: low confidence. Click to jump there",
}


class VideoTransport(QWidget):
    frame_requested = Signal(int)
    play_toggled = Signal(bool)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.play_button = QPushButton("Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play_toggled)
        self.back_button = QPushButton("◀")
        self.back_button.clicked.connect(lambda: self.step(-1))
        self.forward_button = QPushButton("▶")
        self.forward_button.clicked.connect(lambda: self.step(1))
        self.scrubber = QSlider(Qt.Orientation.Horizontal)
        self.scrubber.setRange(0, 0)
        self.scrubber.valueChanged.connect(self.frame_requested)
        self.frame_label = QLabel()
        self.frame_label.setMinimumWidth(150)
        self.strip = TrackingStrip()
        self.strip.frameClicked.connect(self.scrubber.setValue)
        row = QHBoxLayout()
        for w in (self.back_button, self.play_button, self.forward_button):
            row.addWidget(w)
        row.addWidget(self.scrubber, 1)
        row.addWidget(self.frame_label)
        column = QVBoxLayout(self)
        column.setContentsMargins(0, 0, 0, 0)
        column.addLayout(row)
        column.addWidget(self.strip)
        for name, tip in TOOLTIPS.items():
            getattr(self, name).setToolTip(tip)

    def set_frame_count(self, n_frames: int, live: bool = False) -> None:
        """A new video of `n_frames` (at its first frame, without frame_requested)."""
        self.scrubber.blockSignals(True)
        self.scrubber.setRange(0, 0 if live else max(n_frames - 1, 0))
        self.scrubber.setValue(0)
        self.scrubber.blockSignals(False)
        self.scrubber.setEnabled(not live)
        self.strip.set_frame_count(0 if live else n_frames)

    def step(self, delta: int) -> None:
        if self.scrubber.isEnabled():
            self.scrubber.setValue(self.scrubber.value() + delta)

    def at_end(self) -> bool:
        return self.scrubber.value() >= self.scrubber.maximum()

    def show_frame_text(self, text: str, current: int | None) -> None:
        """`text` beside the scrubber; `current` frame marked on the strip (None: live)."""
        self.frame_label.setText(text)
        self.strip.set_current_frame(current)

    def _on_play_toggled(self, playing: bool) -> None:
        self.play_button.setText("Pause" if playing else "Play")
        self.play_toggled.emit(playing)
