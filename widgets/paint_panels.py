"""The Character page's side panels that drive the paint canvas: the brush (tool, size,
hardness, opacity, smoothing, pen pressure, colour), the onion-skin opacities and the import
controls. Each is a self-contained QGroupBox that talks to the page through its signals (and, for
the brush, writes to the PaintCanvas it was given); every control has a tooltip with its key.
"""
from __future__ import annotations

from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (QButtonGroup, QCheckBox, QDoubleSpinBox, QFormLayout, QGroupBox,
                               QHBoxLayout, QLabel, QPushButton, QSlider, QSpinBox)

from widgets.paint_canvas import MAX_BRUSH_SIZE, MIN_BRUSH_SIZE, PaintCanvas

TOOLS = (("brush", "Brush", "B", "Paint with the brush colour"),
         ("eraser", "Eraser", "E", "Erase to transparency (E again: back to the brush)"),
         ("picker", "Picker", "I", "Pick the visible colour under the cursor (or Ctrl-click "
                                   "with any tool)"))


def percent_slider(tooltip: str) -> QSlider:
    slider = QSlider(Qt.Orientation.Horizontal)
    slider.setRange(0, 100)
    slider.setToolTip(tooltip)
    return slider


class BrushPanel(QGroupBox):
    """Tool buttons and brush settings, kept in step with `canvas` both ways. The colour
    button asks through `colourRequested` (the page owns its dialogs)."""

    colourRequested = Signal()

    def __init__(self, canvas: PaintCanvas, parent=None) -> None:
        super().__init__("Brush", parent)
        self.canvas = canvas
        self._syncing = False
        self.tool_buttons: dict[str, QPushButton] = {}
        group = QButtonGroup(self)
        tools = QHBoxLayout()
        for tool, text, key, tip in TOOLS:
            button = QPushButton(f"{text} ({key})")
            button.setCheckable(True)
            button.setToolTip(f"{tip} — key {key} anywhere on this page")
            button.clicked.connect(lambda _=False, t=tool: self.canvas.set_tool(t))
            group.addButton(button)
            tools.addWidget(button)
            self.tool_buttons[tool] = button
        self.size_spin = QDoubleSpinBox()
        self.size_spin.setRange(MIN_BRUSH_SIZE, MAX_BRUSH_SIZE)
        self.size_spin.setDecimals(0)
        self.size_spin.setSuffix(" px")
        self.size_spin.setToolTip("Brush diameter in the drawing's pixels — [ smaller, ] larger")
        self.size_spin.valueChanged.connect(
            lambda v: None if self._syncing else self.canvas.set_brush_size(v))
        self.hardness_slider = self._slider(
            "Hardness: 100 % a crisp (still anti-aliased) edge, lower a softer fall-off",
            self.canvas.set_hardness)
        self.opacity_slider = self._slider(
            "Opacity of a stroke: overlapping dabs of one stroke never exceed it",
            self.canvas.set_opacity)
        self.smoothing_slider = self._slider(
            "Stroke smoothing (lazy mouse): higher filters the hand's tremble, the line lags",
            self.canvas.set_smoothing)
        self.pressure_size = QCheckBox("size")
        self.pressure_size.setToolTip("With a tablet pen, the dab size follows the pressure")
        self.pressure_opacity = QCheckBox("opacity")
        self.pressure_opacity.setToolTip("With a tablet pen, the dab opacity follows the pressure")
        for box in (self.pressure_size, self.pressure_opacity):
            box.toggled.connect(self._on_pressure)
        self.colour_button = QPushButton()
        self.colour_button.setToolTip("Brush colour — or pick one from the drawing with I / "
                                      "Ctrl-click")
        self.colour_button.clicked.connect(self.colourRequested)
        pressure = QHBoxLayout()
        pressure.addWidget(self.pressure_size)
        pressure.addWidget(self.pressure_opacity)
        pressure.addStretch(1)
        form = QFormLayout(self)
        form.addRow(tools)
        form.addRow("Size  [ ]", self.size_spin)
        form.addRow("Hardness", self.hardness_slider)
        form.addRow("Opacity", self.opacity_slider)
        form.addRow("Smoothing", self.smoothing_slider)
        form.addRow("Pressure →", pressure)
        form.addRow("Colour", self.colour_button)
        canvas.toolChanged.connect(self.sync)
        canvas.brushChanged.connect(self.sync)
        self.sync()

    def _slider(self, tooltip: str, setter) -> QSlider:
        slider = percent_slider(tooltip)
        slider.valueChanged.connect(lambda v: None if self._syncing else setter(v / 100.0))
        return slider

    def _on_pressure(self) -> None:
        if not self._syncing:
            self.canvas.set_pressure_response(self.pressure_size.isChecked(),
                                              self.pressure_opacity.isChecked())

    def sync(self, *_args) -> None:
        """Show the canvas's current tool and brush."""
        self._syncing = True
        canvas = self.canvas
        for tool, button in self.tool_buttons.items():
            button.setChecked(canvas.tool() == tool)
        self.size_spin.setValue(canvas.brush_size())
        self.hardness_slider.setValue(round(canvas.hardness() * 100))
        self.opacity_slider.setValue(round(canvas.opacity() * 100))
        self.smoothing_slider.setValue(round(canvas.smoothing() * 100))
        size, opacity = canvas.pressure_response()
        self.pressure_size.setChecked(size)
        self.pressure_opacity.setChecked(opacity)
        colour = canvas.colour()
        self.colour_button.setText(colour.name())
        self.colour_button.setStyleSheet(f"background: {colour.name()}; color: "
                                         f"{'black' if colour.lightness() > 128 else 'white'}")
        self._syncing = False


class OnionPanel(QGroupBox):
    """One opacity slider per onion-skin layer; `opacityChanged(name, fraction)`."""

    opacityChanged = Signal(str, float)

    def __init__(self, layers: tuple[tuple[str, str, int, str], ...], parent=None) -> None:
        """`layers`: (name, title, default percent, tooltip) per onion layer."""
        super().__init__("Onion skin", parent)
        form = QFormLayout(self)
        self.sliders: dict[str, QSlider] = {}
        for name, title, default, tip in layers:
            slider = percent_slider(tip)
            slider.setValue(default)
            slider.valueChanged.connect(lambda v, n=name: self.opacityChanged.emit(n, v / 100.0))
            form.addRow(title, slider)
            self.sliders[name] = slider

    def opacity(self, name: str) -> float:
        return self.sliders[name].value() / 100.0


class ImportPanel(QGroupBox):
    """Scale and offset of an imported picture and the import / paste / clear buttons."""

    fileRequested = Signal()
    pasteRequested = Signal()
    clearRequested = Signal()

    def __init__(self, parent=None) -> None:
        super().__init__("Import into the selected state", parent)
        self.scale_spin = QSpinBox()
        self.scale_spin.setRange(5, 800)
        self.scale_spin.setValue(100)
        self.scale_spin.setSuffix(" %")
        self.scale_spin.setToolTip("Scale of an imported picture, fitted into the CR's rectangle "
                                   "(a picture the size of the whole drawing is cut, unscaled)")
        self.dx_spin = QSpinBox()
        self.dy_spin = QSpinBox()
        for spin, axis in ((self.dx_spin, "right"), (self.dy_spin, "down")):
            spin.setRange(-2000, 2000)
            spin.setSuffix(" px")
            spin.setToolTip(f"Move an imported picture {axis} by this many pixels")
        self.file_button = QPushButton("File…")
        self.file_button.setToolTip("Import an image file into the selected state (or drop a "
                                    "file on a grid cell)")
        self.file_button.clicked.connect(self.fileRequested)
        self.paste_button = QPushButton("Paste")
        self.paste_button.setToolTip("Import the clipboard's image into the selected state")
        self.paste_button.clicked.connect(self.pasteRequested)
        self.clear_button = QPushButton("Clear state")
        self.clear_button.setToolTip("Empty the selected state (it falls back to the nearest "
                                     "painted level, then neutral) — undoable")
        self.clear_button.clicked.connect(self.clearRequested)
        offset = QHBoxLayout()
        offset.addWidget(self.dx_spin)
        offset.addWidget(self.dy_spin)
        buttons = QHBoxLayout()
        for b in (self.file_button, self.paste_button, self.clear_button):
            buttons.addWidget(b)
        form = QFormLayout(self)
        form.addRow("Scale", self.scale_spin)
        form.addRow("Offset x, y", offset)
        form.addRow(buttons)
        hint = QLabel("Or drop an image file on a grid cell.")
        hint.setObjectName("hint")
        form.addRow(hint)

    def scale(self) -> float:
        return self.scale_spin.value() / 100.0

    def offset(self) -> tuple[int, int]:
        return self.dx_spin.value(), self.dy_spin.value()
