"""The Character page's live composite you can drive: the character as the Perform page would
play it, with the selected state's muscle at the intensity of a slider (scrub it to see the
levels and their fallback), plus any states pinned in other CRs (a combination of states across
CRs: pin the selected state, select another CR's state, pin again...). "Zoom to the CR" shows the
selected CR's rectangle (with a margin) instead of the whole drawing.

Self-contained: give it the character (`set_character`) and the selected state
(`set_selected`); it owns a model.compositor.Compositor, which follows the character's edits
(its revision) and only redraws the CRs that changed.
"""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QCheckBox, QGroupBox, QHBoxLayout, QLabel, QPushButton, QSlider,
                               QVBoxLayout)

from model.catalogue import muscle_name
from model.character import Character, State, level_centre, level_of
from model.character_editing import combination_vector
from model.compositor import DEFAULT_FEATHER, Compositor
from widgets.preview import PreviewPane

ZOOM_MARGIN = 0.25           # "Zoom to the CR": the rectangle plus this fraction on each side


def describe(region: str, muscle: int, intensity: float) -> str:
    return f"{region} {muscle_name(muscle)} {intensity:.2f}"   # a pseudo-muscle: "a+b"


class LiveCompositePanel(QGroupBox):
    """See the module docstring. `compositeChanged` after every new composite."""

    compositeChanged = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__("Live composite", parent)
        self.character: Character | None = None
        self.compositor: Compositor | None = None
        self.feather = DEFAULT_FEATHER
        self.selected: State | None = None
        self._pins: dict[str, tuple[int, float]] = {}
        self.preview = PreviewPane(caption="live composite")
        self.preview.setMinimumHeight(150)
        self.intensity_slider = QSlider(Qt.Orientation.Horizontal)
        self.intensity_slider.setRange(0, 100)
        self.intensity_slider.setToolTip("Scrub the selected state's muscle from 0 to 1: the "
                                         "composite shows the level each intensity plays "
                                         "(empty levels fall back to the nearest painted one)")
        self.intensity_slider.valueChanged.connect(self._on_slider)
        self.intensity_label = QLabel()
        self.intensity_label.setObjectName("hint")
        self.pin_button = QPushButton("Pin")
        self.pin_button.setToolTip("Keep the selected state at this intensity in the composite, "
                                   "then select states of other CRs to see the combination")
        self.pin_button.clicked.connect(self.pin_selected)
        self.clear_pins_button = QPushButton("Clear pins")
        self.clear_pins_button.setToolTip("Drop the pinned states: only the selected one shows")
        self.clear_pins_button.clicked.connect(self.clear_pins)
        self.zoom_box = QCheckBox("Zoom to the CR")
        self.zoom_box.setToolTip("Show the selected CR's rectangle instead of the whole drawing")
        self.zoom_box.toggled.connect(lambda _: self.refresh())
        self.pins_label = QLabel()
        self.pins_label.setObjectName("hint")
        self.pins_label.setWordWrap(True)
        scrub = QHBoxLayout()
        scrub.addWidget(QLabel("Intensity"))
        scrub.addWidget(self.intensity_slider, 1)
        scrub.addWidget(self.intensity_label)
        buttons = QHBoxLayout()
        for w in (self.pin_button, self.clear_pins_button):
            buttons.addWidget(w)
        buttons.addStretch(1)
        buttons.addWidget(self.zoom_box)
        layout = QVBoxLayout(self)
        layout.addWidget(self.preview, 1)
        layout.addLayout(scrub)
        layout.addLayout(buttons)
        layout.addWidget(self.pins_label)
        self._update_controls()

    # -- inputs -----------------------------------------------------------------------------
    def set_character(self, character: Character | None, feather: int = DEFAULT_FEATHER) -> None:
        if character is not self.character or feather != self.feather:
            if character is not self.character:
                self._pins.clear()
            self.character, self.feather = character, feather
            self.compositor = None if character is None else Compositor(character, feather)
        self.refresh()

    def set_selected(self, state: State | None) -> None:
        """The state to scrub (None: the neutral drawing); the slider jumps to its level's
        centre."""
        self.selected = state
        if state is not None and self.character is not None:
            self.intensity_slider.blockSignals(True)
            self.intensity_slider.setValue(round(100 * level_centre(state[2], self.character.levels)))
            self.intensity_slider.blockSignals(False)
        self.refresh()

    def set_intensity(self, intensity: float) -> None:
        self.intensity_slider.setValue(round(100 * float(np.clip(intensity, 0.0, 1.0))))

    def intensity(self) -> float:
        return self.intensity_slider.value() / 100.0

    def pin_selected(self) -> None:
        if self.selected is not None:
            region, muscle, _ = self.selected
            self._pins[region] = (muscle, self.intensity())
            self.refresh()

    def clear_pins(self) -> None:
        self._pins.clear()
        self.refresh()

    def pins(self) -> dict[str, tuple[int, float]]:
        return dict(self._pins)

    # -- output -----------------------------------------------------------------------------
    def vector(self) -> np.ndarray:
        """The state vector composited now."""
        selected = None if self.selected is None else (self.selected, self.intensity())
        return combination_vector(self._pins, selected)

    def refresh(self) -> None:
        """Composite again (after an edit of the character, or a change of the inputs)."""
        self._update_controls()
        if self.compositor is None:
            self.preview.set_image(None)
            self.preview.set_caption("live composite")
            return
        image = self.compositor.composite(self.vector())
        if self.zoom_box.isChecked() and self.selected is not None:
            image = self._zoomed(image, self.selected[0])
        self.preview.set_image(image)
        self.preview.set_caption(self._caption())
        self.compositeChanged.emit()

    def _caption(self) -> str:
        """Short enough for the side panel: the selected state and how many are pinned."""
        others = len([r for r in self._pins if self.selected is None or r != self.selected[0]])
        main = describe(*self._shown(self.selected[0])) if self.selected is not None else "neutral"
        return main + (f" + {others} pinned" if others else "")

    def _shown(self, region: str) -> tuple[str, int, float]:
        if self.selected is not None and self.selected[0] == region:
            return region, self.selected[1], self.intensity()
        return (region, *self._pins[region])

    def _zoomed(self, image: np.ndarray, region: str) -> np.ndarray:
        x, y, w, h = self.character.rects[region]
        mx, my = round(w * ZOOM_MARGIN), round(h * ZOOM_MARGIN)
        H, W = image.shape[:2]
        return image[max(0, y - my):min(H, y + h + my), max(0, x - mx):min(W, x + w + mx)]

    def _on_slider(self, _value: int) -> None:
        self.refresh()

    def _update_controls(self) -> None:
        has_state = self.selected is not None and self.character is not None
        for w in (self.intensity_slider, self.pin_button):
            w.setEnabled(has_state)
        self.clear_pins_button.setEnabled(bool(self._pins))
        if has_state:
            level = level_of(self.intensity(), self.character.levels)
            self.intensity_label.setText(f"{self.intensity():.2f} → "
                                         + (f"level {level}" if level else "neutral"))
        else:
            self.intensity_label.setText("")
        self.pins_label.setText("Pinned: " + ", ".join(describe(r, m, i) for r, (m, i)
                                                       in self._pins.items())
                                if self._pins else "Pin states of several CRs to see them "
                                                   "together.")
