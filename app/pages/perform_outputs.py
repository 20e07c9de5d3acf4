"""Perform page, the outputs for other tools: OSC out (VMC blendshapes over UDP) and the
output window (display, surround). A mixin of PerformPage: it works on the page's own
attributes (live thread, last result, output window), so the page keeps every name."""
from __future__ import annotations

from PySide6.QtCore import Slot
from PySide6.QtWidgets import QCheckBox, QComboBox, QLineEdit, QPushButton, QSpinBox

from model.errors import CoartError
from widgets.preview import OutputWindow

DEFAULT_OSC_PORT = 39539           # the usual VMC receiver port
# The output window's surround: a chroma key for OBS window capture, or transparency.
OUTPUT_SURROUNDS = (("Checkerboard", "checker"), ("Green key", "#00ff00"), ("Blue key", "#0000ff"),
                    ("Magenta key", "#ff00ff"), ("White", "#ffffff"), ("Transparent", None))


class PerformOutputs:
    """The output controls and their handlers (mixed into PerformPage)."""

    def _build_output_controls(self) -> None:
        self.osc_check = QCheckBox("OSC out")
        self.osc_check.toggled.connect(self._on_osc_toggled)
        self.osc_host = QLineEdit("127.0.0.1")
        self.osc_host.setMaximumWidth(120)
        self.osc_port = QSpinBox()
        self.osc_port.setRange(1, 65535)
        self.osc_port.setValue(DEFAULT_OSC_PORT)
        self.vmc_sender = None
        self.surround_combo = QComboBox()
        for text, value in OUTPUT_SURROUNDS:
            self.surround_combo.addItem(text, value)
        self.surround_combo.currentIndexChanged.connect(self._on_surround_changed)
        self.screen_combo = QComboBox()
        self.output_button = QPushButton("Output window")
        self.output_button.setCheckable(True)
        self.output_button.toggled.connect(self._on_output_toggled)

    def _fill_screens(self) -> None:
        self.screen_combo.clear()
        for i, screen in enumerate(OutputWindow.available_screens()):
            size = screen.geometry().size()
            self.screen_combo.addItem(f"Display {i + 1} ({size.width()}×{size.height()})", i)

    # -- OSC out ----------------------------------------------------------------------------
    @Slot(bool)
    def _on_osc_toggled(self, on: bool) -> None:
        from model.vmc import VmcSender, load_mapping
        old, self.vmc_sender = self.vmc_sender, None
        if on:
            try:
                self.vmc_sender = VmcSender(self.osc_host.text().strip(), self.osc_port.value(),
                                            load_mapping(self.project))
            except CoartError as err:
                self.osc_check.blockSignals(True)
                self.osc_check.setChecked(False)
                self.osc_check.blockSignals(False)
                self.report_error("OSC out", err)
        if self.live is not None:
            self.live.set_vmc_sender(self.vmc_sender)
        del old      # not closed here: the analysis thread may be sending its last frame with it
        self.osc_host.setEnabled(self.vmc_sender is None)
        self.osc_port.setEnabled(self.vmc_sender is None)

    # -- output window ----------------------------------------------------------------------
    @Slot(bool)
    def _on_output_toggled(self, shown: bool) -> None:
        if shown:
            # Full screen only on another display than the studio's: on a single display it
            # would cover the studio (Esc or double-click still toggles full screen).
            screen = self.screen_combo.currentData()
            target = self.output_window.resolve_screen(screen)
            self.output_window.show_on_screen(screen, full_screen=target is not self.screen())
            if self.last_result is not None:
                self.output_window.set_image(self.last_result.composite)
        else:
            self.output_window.hide()

    @Slot(int)
    def _on_surround_changed(self, _index: int) -> None:
        self.output_window.set_surround(self.surround_combo.currentData())
        if self.output_window.isVisible():      # transparency is chosen when a window is shown
            self.output_window.hide()
            self.output_window.show_on_screen(self.screen_combo.currentData())
