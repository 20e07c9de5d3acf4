"""LedParamsPanel: the Capture page's "LED detection" box — automatic or fixed threshold, the
LED size range, painting the pixels above the threshold, and "Seed LEDs".

It shows a ``model.leds.LedParams`` (``show_params``) and asks for a new one: every change
emits ``params_edited(new_params, undo_text, merge_key)``, where the pushes of one slider drag
share a merge key (one undo step) and a click or key press has ``None`` (a step of its own).
The page decides whether to accept it; the panel never changes a document.
"""
from __future__ import annotations

import dataclasses
import itertools

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QCheckBox, QFormLayout, QGroupBox, QLabel, QPushButton, QSlider, QVBoxLayout

from model.leds import LedParams

AREA_STEP = 1e-4              # area sliders move in steps of 0.01 % of the image
AREA_MIN_RANGE = (1, 100)     # 0.01 % .. 1 %
AREA_MAX_RANGE = (10, 400)    # 0.1 % .. 4 %
FALLBACK_THRESHOLD = 200      # a fixed threshold when the frame shows no automatic one
_drags = itertools.count(1)

TOOLTIPS = {
    "auto_threshold": "Find the LEDs with a ladder of automatic thresholds; untick to fix one "
                      "with the slider",
    "threshold_slider": "Fixed binarisation level 0–254 (←/→ or Page Up/Down with the slider "
                        "focused)",
    "area_min_slider": "Smallest blob that counts as an LED, as a share of the image (←/→ with "
                       "the slider focused)",
    "area_max_slider": "Largest blob that counts as an LED, as a share of the image (←/→ with "
                       "the slider focused)",
    "show_mask": "Paint the pixels above the threshold over the frame",
    "seed_button": "Click the LEDs in order: top-left, top-right, bottom-left, bottom-right "
                   "(a hidden one where it should be). Esc cancels, Backspace takes one back.",
}


def slider(lo: int, hi: int) -> QSlider:
    s = QSlider(Qt.Orientation.Horizontal)
    s.setRange(lo, hi)
    return s


class LedParamsPanel(QGroupBox):
    params_edited = Signal(object, str, object)   # (LedParams, undo text, merge key | None)
    mask_toggled = Signal(bool)
    seed_requested = Signal()

    def __init__(self, parent=None):
        super().__init__("LED detection", parent)
        self._params = LedParams()
        self._frame_threshold: int | None = None
        self._drag_key: tuple | None = None
        self._updating = False
        self.auto_threshold = QCheckBox("automatic")
        self.auto_threshold.toggled.connect(self._on_auto_toggled)
        self.threshold_slider = slider(0, 254)
        self.area_min_slider = slider(*AREA_MIN_RANGE)
        self.area_max_slider = slider(*AREA_MAX_RANGE)
        self.threshold_value = QLabel()
        self.area_value = QLabel()
        self.area_value.setWordWrap(True)
        for name, s in (("threshold", self.threshold_slider), ("area_min", self.area_min_slider),
                        ("area_max", self.area_max_slider)):
            s.sliderPressed.connect(lambda name=name: self._start_drag(name))
            s.sliderReleased.connect(self._end_drag)
            s.valueChanged.connect(lambda _value, name=name: self._on_slider(name))
        self.show_mask = QCheckBox("show pixels above the threshold")
        self.show_mask.toggled.connect(self.mask_toggled)
        self.seed_button = QPushButton("Seed LEDs (click the four)")
        self.seed_button.clicked.connect(self.seed_requested)
        self.feedback_label = QLabel()
        self.feedback_label.setWordWrap(True)
        column = QVBoxLayout(self)
        form = QFormLayout()
        form.addRow("Threshold", self.auto_threshold)
        form.addRow("", self.threshold_slider)
        form.addRow("", self.threshold_value)
        form.addRow("Smallest LED", self.area_min_slider)
        form.addRow("Largest LED", self.area_max_slider)
        column.addLayout(form)
        for w in (self.area_value, self.show_mask, self.seed_button, self.feedback_label):
            column.addWidget(w)
        for name, tip in TOOLTIPS.items():
            getattr(self, name).setToolTip(tip)

    # ---- showing ---------------------------------------------------------------------------
    def show_params(self, params: LedParams, frame_threshold: int | None = None) -> None:
        """Show `params`; `frame_threshold` is the level the automatic detector tries first on
        the current frame (the slider shows it while automatic)."""
        self._params, self._frame_threshold = params, frame_threshold
        self._updating = True
        try:
            self.auto_threshold.setChecked(params.threshold is None)
            self.threshold_slider.setEnabled(params.threshold is not None)
            shown = params.threshold if params.threshold is not None else frame_threshold
            if shown is not None:
                self.threshold_slider.setValue(shown)
            self.area_min_slider.setValue(round(params.area_min / AREA_STEP))
            self.area_max_slider.setValue(round(params.area_max / AREA_STEP))
        finally:
            self._updating = False
        self.threshold_value.setText("automatic" if params.threshold is None
                                     else f"{params.threshold} of 255")
        self.area_value.setText(f"LED size {params.area_min:.2%} – {params.area_max:.2%} of the image")

    def show_feedback(self, text: str) -> None:
        self.feedback_label.setText(text)

    def set_seeding(self, seeding: bool) -> None:
        self.seed_button.setEnabled(not seeding)

    # ---- asking ----------------------------------------------------------------------------
    def _start_drag(self, name: str) -> None:
        self._drag_key = ("led_params", name, next(_drags))

    def _end_drag(self) -> None:
        self._drag_key = None

    def _on_auto_toggled(self, automatic: bool) -> None:
        if self._updating:
            return
        threshold = None if automatic else (self._frame_threshold if self._frame_threshold
                                            is not None else FALLBACK_THRESHOLD)
        self.params_edited.emit(dataclasses.replace(self._params, threshold=threshold),
                                "Automatic LED threshold" if automatic
                                else f"LED threshold {threshold}", None)

    def _on_slider(self, name: str) -> None:
        if self._updating:
            return
        params = self._params
        if name == "threshold":
            new = dataclasses.replace(params, threshold=self.threshold_slider.value())
            text = f"LED threshold {new.threshold}"
        elif name == "area_min":
            new = dataclasses.replace(params, area_min=self.area_min_slider.value() * AREA_STEP)
            text = f"Smallest LED {new.area_min:.2%}"
        else:
            new = dataclasses.replace(params, area_max=self.area_max_slider.value() * AREA_STEP)
            text = f"Largest LED {new.area_max:.2%}"
        self.params_edited.emit(new, text, self._drag_key)
