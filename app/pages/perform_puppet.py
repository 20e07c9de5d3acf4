"""The Perform page's puppet controls (issue 16): tabs for smoothing per CR (strength slider and
the latency it adds, measured on the filter), trigger bindings, response curves per muscle
(editor with the live value, fit from calibration) and the behaviours (auto-blink, idle).

The panel edits a copy of the project's "puppet" setting and emits `changed(settings, text)`;
the page turns that into one undo step (perform_commands.SetPuppetCommand) and `load` shows the
project's settings again after any change, undo included.
"""
from __future__ import annotations

import copy

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QCheckBox, QComboBox, QDoubleSpinBox, QFormLayout, QGridLayout,
                               QHBoxLayout, QLabel, QLineEdit, QListWidget, QPushButton, QSlider,
                               QTabWidget, QVBoxLayout, QWidget)

from model.behaviours import Trigger
from model.midi_input import midi_line
from model.catalogue import MUSCLES
from model.errors import CoartError
from model.head_motion import AXES, DEFAULT_HEAD, check_head_settings
from model.puppet import DEFAULT_PUPPET, check_puppet_settings
from model.response import IDENTITY, fit_from_calibration
from model.smoothing import added_latency_ms
from widgets.curve_editor import CurveEditor
from widgets.flow_layout import FlowLayout, scrolled

SLIDER_STEPS = 100


class PuppetPanel(QTabWidget):
    changed = Signal(dict, str)          # the new "puppet" setting, the undo step's text

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.settings: dict = copy.deepcopy(DEFAULT_PUPPET)
        self.regions: list[tuple[str, tuple[int, ...]]] = []
        self.models: dict = {}
        self.fps = 30.0
        self.sliders: dict[str, QSlider] = {}
        self.latency_labels: dict[str, QLabel] = {}
        self._loading = False
        # Each tab scrolls vertically: the side column is narrow and short on a laptop.
        self.smoothing_tab = scrolled(self._build_smoothing())
        self.triggers_tab = scrolled(self._build_triggers())
        self.curves_tab = scrolled(self._build_curves())
        self.behaviours_tab = scrolled(self._build_behaviours())
        self.addTab(self.smoothing_tab, "Smoothing")
        self.addTab(self.triggers_tab, "Triggers")
        self.addTab(self.curves_tab, "Curves")
        self.addTab(self.behaviours_tab, "Behaviours")
        self._set_tooltips()

    TOOLTIPS = {
        "trigger_list": "Trigger bindings: the key (or midi:<note>), the CR and the state it forces",
        "trigger_key": "The key that fires the trigger (a letter, digit or F-key), or "
                       "midi:<note> for a MIDI note, e.g. midi:60",
        "trigger_region": "The CR the trigger forces",
        "trigger_muscle": "The state it forces in that CR",
        "trigger_intensity": "The forced intensity (0..1)",
        "trigger_mode": "hold: while the key is down; latch: on until pressed again",
        "add_trigger_button": "Bind the key to the chosen state (one undo step)",
        "remove_trigger_button": "Remove the selected binding (one undo step)",
        "curve_muscle": "The muscle whose response curve is shown",
        "curve_editor": "Drag the points: analysed intensity (x) to output intensity (y); the "
                        "line shows the incoming value",
        "add_point_button": "Add a control point in the widest gap",
        "reset_curve_button": "Make the curve linear again",
        "blink_check": "Blink at a rate with randomness when the actor's own blink is not seen",
        "blink_rate": "Auto-blinks per minute",
        "blink_randomness": "How irregular the auto-blinks are (0 = metronome)",
        "blink_after": "Auto-blink only after this long without a blink of the actor",
        "idle_check": "A subtle idle motion while tracking is lost longer than the hold time",
        "head_check": "The character follows the head's roll, scale, position (gain, dead zone "
                      "per axis)",
    }

    def _set_tooltips(self) -> None:
        for name, text in self.TOOLTIPS.items():
            getattr(self, name).setToolTip(text)
        for axis in AXES:
            self.head_gain[axis].setToolTip(f"Head {axis}: how much the character follows")
            self.head_dead_zone[axis].setToolTip(f"Head {axis}: motion below this is ignored")

    # -- construction -----------------------------------------------------------------------
    def _build_smoothing(self) -> QWidget:
        self.smoothing_box = QWidget()
        self.smoothing_grid = QGridLayout(self.smoothing_box)
        return self.smoothing_box

    def _build_triggers(self) -> QWidget:
        box = QWidget()
        self.trigger_list = QListWidget()
        self.trigger_key = QLineEdit()
        self.trigger_key.setPlaceholderText("key, e.g. B or 1")
        self.trigger_key.setMaximumWidth(90)
        self.trigger_region = QComboBox()
        self.trigger_region.currentIndexChanged.connect(self._fill_trigger_muscles)
        self.trigger_muscle = QComboBox()
        self.trigger_intensity = QDoubleSpinBox()
        self.trigger_intensity.setRange(0.0, 1.0)
        self.trigger_intensity.setSingleStep(0.1)
        self.trigger_intensity.setValue(1.0)
        self.trigger_mode = QComboBox()
        self.trigger_mode.addItems(["hold", "latch"])
        self.add_trigger_button = QPushButton("Add")
        self.add_trigger_button.clicked.connect(self.add_trigger_from_form)
        self.remove_trigger_button = QPushButton("Remove")
        self.remove_trigger_button.clicked.connect(self.remove_selected_trigger)
        form = FlowLayout()
        for w in (self.trigger_key, self._build_trigger_swap(), self.trigger_region,
                  self.trigger_muscle, self.trigger_intensity, self.trigger_mode,
                  self.add_trigger_button, self.remove_trigger_button):
            form.addWidget(w)
        layout = QVBoxLayout(box)
        intro = QLabel("Keys force a CR's state while held (hold) or until pressed "
                       "again (latch), while the Perform page has the keyboard focus.")
        intro.setWordWrap(True)
        layout.addWidget(intro)
        layout.addWidget(self.trigger_list, 1)
        layout.addLayout(form)
        self.midi_label = QLabel(midi_line())
        self.midi_label.setWordWrap(True)
        self.midi_label.setObjectName("midiStatus")
        layout.addWidget(self.midi_label)
        return box

    def _build_trigger_swap(self) -> QComboBox:
        """What a new trigger does: force a state, or show one of the character's swap sets."""
        self.swap_sets: dict[str, tuple[str, ...]] = {}
        self.trigger_swap = QComboBox()
        self.trigger_swap.setObjectName("triggerSwap")
        self.trigger_swap.setToolTip("Force a state, or show a swap set of the character "
                                     "(its alternative samples) while the trigger is on")
        self.trigger_swap.addItem("state", None)
        self.trigger_swap.currentIndexChanged.connect(self._on_trigger_swap)
        return self.trigger_swap

    def set_swap_sets(self, character) -> None:
        """The swap sets a swap trigger can show: the performing character's (None: none)."""
        sets = {} if character is None else {n: s.regions for n, s in
                                             getattr(character, "swap_sets", {}).items()}
        if sets == self.swap_sets:
            return
        self.swap_sets = sets
        current = self.trigger_swap.currentData()
        self.trigger_swap.blockSignals(True)
        self.trigger_swap.clear()
        self.trigger_swap.addItem("state", None)
        for name in sets:
            self.trigger_swap.addItem(f"swap set {name}", name)
        self.trigger_swap.setCurrentIndex(max(self.trigger_swap.findData(current), 0))
        self.trigger_swap.blockSignals(False)
        self._on_trigger_swap()

    def _on_trigger_swap(self, _index=None) -> None:
        """A swap trigger needs no muscle; its CR may be every CR the set covers ("")."""
        swap = self.trigger_swap.currentData()
        for w in (self.trigger_muscle, self.trigger_intensity):
            w.setEnabled(swap is None)
        has_all = self.trigger_region.count() and self.trigger_region.itemData(0) == ""
        if swap is not None and not has_all:
            self.trigger_region.insertItem(0, "all", "")      # every CR the set covers
            self.trigger_region.setItemData(0, "Every CR the swap set covers",
                                            Qt.ItemDataRole.ToolTipRole)
            self.trigger_region.setCurrentIndex(0)
        elif swap is None and has_all:
            self.trigger_region.removeItem(0)

    def _build_curves(self) -> QWidget:
        box = QWidget()
        self.curve_muscle = QComboBox()
        for m in MUSCLES:
            self.curve_muscle.addItem(m.name, m.id)
        self.curve_muscle.currentIndexChanged.connect(lambda _i: self._show_curve())
        self.curve_editor = CurveEditor()
        self.curve_editor.setMinimumHeight(180)
        self.curve_editor.edited.connect(self._curve_edited)
        self.fit_button = QPushButton("Fit from calibration")
        self.fit_button.setToolTip("The curve that turns the training frames' change of look "
                                   "into a linear ramp")
        self.fit_button.clicked.connect(self.fit_current_curve)
        self.reset_curve_button = QPushButton("Linear")
        self.reset_curve_button.clicked.connect(lambda: self.set_curve(self.current_muscle(), None))
        self.add_point_button = QPushButton("+ point")
        self.add_point_button.clicked.connect(self.add_curve_point)
        # Two plain rows, not a flow: a height-for-width layout would size the tab by the
        # plot's preferred height and make it scroll.
        layout = QVBoxLayout(box)
        for widgets in ((QLabel("Muscle"), self.curve_muscle),
                        (self.add_point_button, self.reset_curve_button, self.fit_button)):
            row = QHBoxLayout()
            for w in widgets:
                row.addWidget(w)
            row.addStretch(1)
            layout.addLayout(row)
        layout.addWidget(self.curve_editor, 1)
        return box

    def _build_behaviours(self) -> QWidget:
        box = QWidget()
        self.blink_check = QCheckBox("Auto-blink")
        self.blink_rate = QDoubleSpinBox()
        self.blink_rate.setRange(0.5, 120.0)
        self.blink_rate.setSuffix(" /min")
        self.blink_randomness = QDoubleSpinBox()
        self.blink_randomness.setRange(0.0, 1.0)
        self.blink_randomness.setSingleStep(0.1)
        self.blink_after = QDoubleSpinBox()
        self.blink_after.setRange(0.0, 600.0)
        self.blink_after.setSuffix(" s")
        self.idle_check = QCheckBox("Idle while tracking is lost")
        for w in (self.blink_check, self.idle_check):
            w.toggled.connect(lambda _on: self._behaviours_edited())
        for w in (self.blink_rate, self.blink_randomness, self.blink_after):
            w.editingFinished.connect(self._behaviours_edited)
        layout = QFormLayout(box)
        layout.addRow(self.blink_check)
        layout.addRow("Rate", self.blink_rate)
        layout.addRow("Randomness", self.blink_randomness)
        layout.addRow("After", self.blink_after)
        layout.addRow(self.idle_check)
        self.head_check = QCheckBox("Head motion")
        self.head_check.toggled.connect(lambda _on: self._behaviours_edited())
        layout.addRow(self.head_check)
        grid = QGridLayout()
        grid.addWidget(QLabel("gain"), 0, 1)
        grid.addWidget(QLabel("dead zone"), 0, 2)
        self.head_gain: dict[str, QDoubleSpinBox] = {}
        self.head_dead_zone: dict[str, QDoubleSpinBox] = {}
        for row, axis in enumerate(AXES, start=1):
            gain, dead = QDoubleSpinBox(), QDoubleSpinBox()
            gain.setRange(0.0, 5.0)
            gain.setSingleStep(0.1)
            dead.setRange(0.0, 90.0)
            dead.setDecimals(3)
            dead.setSingleStep(0.01 if axis in ("scale", "x", "y") else 0.5)
            for w in (gain, dead):
                w.editingFinished.connect(self._behaviours_edited)
            grid.addWidget(QLabel(axis), row, 0)
            grid.addWidget(gain, row, 1)
            grid.addWidget(dead, row, 2)
            self.head_gain[axis], self.head_dead_zone[axis] = gain, dead
        layout.addRow(grid)
        return box

    # -- the project's settings ---------------------------------------------------------------
    def load(self, settings: dict, regions, models: dict, fps: float = 30.0) -> None:
        """Show `settings` (the project's "puppet" setting); emits nothing. Loading what is
        already shown does nothing (the page reloads on every settings edit)."""
        shown = (copy.deepcopy(settings), [(n, tuple(m)) for n, m in regions],
                 sorted((n, id(m)) for n, m in models.items()), fps)
        if shown == getattr(self, "_shown_load", None):
            return
        self._shown_load = shown
        self._loading = True
        try:
            self.settings = check_puppet_settings(settings)
            self.models, self.fps = models, fps
            if [r for r in regions] != self.regions:
                self.regions = [(n, tuple(m)) for n, m in regions]
                self._rebuild_smoothing_rows()
                self.trigger_region.clear()
                for name, _ in self.regions:
                    self.trigger_region.addItem(name, name)
                self._on_trigger_swap()
            for name, slider in self.sliders.items():
                strength = self.settings["smoothing"].get(name, 0.0)
                slider.setValue(round(strength * SLIDER_STEPS))
                self._show_latency(name, strength)
            self.trigger_list.clear()
            for t in self.settings["triggers"]:
                self.trigger_list.addItem(_trigger_text(Trigger.from_dict(t)))
            blink = {"per_minute": 15.0, "randomness": 0.5, "after_s": 4.0,
                     **self.settings["auto_blink"]}
            self.blink_check.setChecked(bool(blink.get("enabled", False)))
            self.blink_rate.setValue(blink["per_minute"])
            self.blink_randomness.setValue(blink["randomness"])
            self.blink_after.setValue(blink["after_s"])
            self.idle_check.setChecked(bool(self.settings["idle"].get("enabled", False)))
            head = check_head_settings(self.settings["head"])
            self.head_check.setChecked(head["enabled"])
            for axis in AXES:
                self.head_gain[axis].setValue(head["gain"][axis])
                self.head_dead_zone[axis].setValue(head["dead_zone"][axis])
            self._show_curve()
        finally:
            self._loading = False

    def _rebuild_smoothing_rows(self) -> None:
        while self.smoothing_grid.count():
            item = self.smoothing_grid.takeAt(0)
            if item.widget() is not None:
                item.widget().deleteLater()
        self.sliders.clear()
        self.latency_labels.clear()
        for row, (name, _) in enumerate(self.regions):
            slider = QSlider(Qt.Orientation.Horizontal)
            slider.setRange(0, SLIDER_STEPS)
            slider.setObjectName(f"smoothing_{name}")
            slider.setToolTip(f"Smoothing of {name}: one-euro filter on the intensity and "
                              "hysteresis on the state (←/→ step); the latency it adds is beside")
            slider.valueChanged.connect(lambda v, n=name: self._show_latency(n, v / SLIDER_STEPS))
            slider.sliderReleased.connect(lambda n=name: self._smoothing_edited(n))
            slider.actionTriggered.connect(lambda _a, n=name, s=slider:
                                           None if s.isSliderDown() else self._smoothing_later(n))
            label = QLabel("off")
            label.setMinimumWidth(70)
            self.smoothing_grid.addWidget(QLabel(name), row, 0)
            self.smoothing_grid.addWidget(slider, row, 1)
            self.smoothing_grid.addWidget(label, row, 2)
            self.sliders[name], self.latency_labels[name] = slider, label

    def _show_latency(self, name: str, strength: float) -> None:
        label = self.latency_labels[name]
        label.setText("off" if strength <= 0 else
                      f"{strength:.2f}  +{added_latency_ms(strength, self.fps):.0f} ms")

    # -- edits --------------------------------------------------------------------------------
    def _emit(self, settings: dict, text: str) -> None:
        if self._loading:
            return
        try:
            checked = check_puppet_settings(settings)
        except CoartError as err:
            self.setToolTip(str(err))
            return
        self.changed.emit(checked, text)

    def set_smoothing(self, name: str, strength: float) -> None:
        settings = copy.deepcopy(self.settings)
        if strength <= 0:
            settings["smoothing"].pop(name, None)
        else:
            settings["smoothing"][name] = round(float(strength), 2)
        self._emit(settings, f"Smoothing of {name}")

    def _smoothing_edited(self, name: str) -> None:
        self.set_smoothing(name, self.sliders[name].value() / SLIDER_STEPS)

    def _smoothing_later(self, name: str) -> None:
        # keyboard / page steps: the value is set after actionTriggered returns
        from PySide6.QtCore import QTimer
        QTimer.singleShot(0, lambda: self._smoothing_edited(name))

    def _fill_trigger_muscles(self, _index=None) -> None:
        self.trigger_muscle.clear()
        self.trigger_muscle.addItem("neutral", "neutral")
        name = self.trigger_region.currentData()
        for region, muscles in self.regions:
            if region == name:
                for m in muscles:
                    self.trigger_muscle.addItem(MUSCLES[m].name, MUSCLES[m].name)

    def add_trigger(self, trigger: Trigger) -> None:
        settings = copy.deepcopy(self.settings)
        settings["triggers"] = [t for t in settings["triggers"] if t["key"] != trigger.key]
        settings["triggers"].append(trigger.to_dict())
        self._emit(settings, f"Trigger {trigger.key}")

    def add_trigger_from_form(self) -> None:
        key = self.trigger_key.text().strip().upper()
        if not key:
            return
        swap = self.trigger_swap.currentData()
        if swap is not None:
            self.add_trigger(Trigger(key, self.trigger_region.currentData() or "", -1, 0.0,
                                     self.trigger_mode.currentText(), swap=swap))
            return
        self.add_trigger(Trigger(key, self.trigger_region.currentData(),
                                 _muscle_id(self.trigger_muscle.currentData()),
                                 self.trigger_intensity.value(), self.trigger_mode.currentText()))

    def remove_selected_trigger(self) -> None:
        row = self.trigger_list.currentRow()
        if row < 0:
            return
        settings = copy.deepcopy(self.settings)
        gone = settings["triggers"].pop(row)
        self._emit(settings, f"Remove trigger {gone['key']}")

    def current_muscle(self) -> int:
        return int(self.curve_muscle.currentData())

    def _show_curve(self) -> None:
        points = self.settings["curves"].get(MUSCLES[self.current_muscle()].name, IDENTITY)
        self.curve_editor.set_points(points)
        region = self._region_of(self.current_muscle())
        self.fit_button.setEnabled(region in self.models)

    def set_curve(self, muscle: int, points) -> None:
        settings = copy.deepcopy(self.settings)
        name = MUSCLES[muscle].name
        if points is None:
            settings["curves"].pop(name, None)
        else:
            settings["curves"][name] = [list(p) for p in points]
        self._emit(settings, f"Response curve of {name}")

    def _curve_edited(self, points: list) -> None:
        self.set_curve(self.current_muscle(), points)

    def add_curve_point(self) -> None:
        points = self.curve_editor.points()
        gaps = [b[0] - a[0] for a, b in zip(points, points[1:])]
        i = max(range(len(gaps)), key=gaps.__getitem__)
        a, b = points[i], points[i + 1]
        points.insert(i + 1, [round((a[0] + b[0]) / 2, 4), round((a[1] + b[1]) / 2, 4)])
        self.set_curve(self.current_muscle(), points)

    def fit_current_curve(self) -> None:
        muscle = self.current_muscle()
        model = self.models.get(self._region_of(muscle))
        if model is None:
            return
        try:
            points = fit_from_calibration(model, muscle)
        except CoartError as err:
            self.setToolTip(str(err))
            return
        self.set_curve(muscle, points)

    def _region_of(self, muscle: int) -> str | None:
        return next((name for name, muscles in self.regions if muscle in muscles), None)

    def _behaviours_edited(self) -> None:
        settings = copy.deepcopy(self.settings)
        settings["auto_blink"] = {**settings["auto_blink"],
                                  "enabled": self.blink_check.isChecked(),
                                  "per_minute": round(self.blink_rate.value(), 2),
                                  "randomness": round(self.blink_randomness.value(), 2),
                                  "after_s": round(self.blink_after.value(), 2)}
        settings["idle"] = {"enabled": self.idle_check.isChecked()}
        settings["head"] = {"enabled": self.head_check.isChecked(),
                            "gain": {a: round(w.value(), 3) for a, w in self.head_gain.items()},
                            "dead_zone": {a: round(w.value(), 3)
                                          for a, w in self.head_dead_zone.items()}}
        if not settings["head"]["enabled"] and settings["head"]["gain"] == DEFAULT_HEAD["gain"] \
                and settings["head"]["dead_zone"] == DEFAULT_HEAD["dead_zone"]:
            settings["head"] = self.settings["head"]      # untouched: keep it as stored
        if settings != self.settings:
            self._emit(settings, "Behaviours")

    # -- live ---------------------------------------------------------------------------------
    def show_live(self, state) -> None:
        """The incoming value of the muscle whose curve is shown (before the curve)."""
        if self.currentWidget() is self.curves_tab:
            self.curve_editor.set_live(None if state is None else float(state[self.current_muscle()]))


def _trigger_text(t: Trigger) -> str:
    if t.swap is not None:
        return f"{t.key} → swap set {t.swap} on {t.region or 'its CRs'} ({t.mode})"
    what = "neutral" if t.muscle < 0 else f"{MUSCLES[t.muscle].name} {t.intensity:.2f}"
    return f"{t.key} → {t.region}: {what} ({t.mode})"


def _muscle_id(name: str) -> int:
    return -1 if name == "neutral" else next(m.id for m in MUSCLES if m.name == name)
