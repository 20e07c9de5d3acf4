"""Run: python -m widgets.examples.composite_panel [--screenshot OUT.png] — the live composite of
the bundled character pip: scrub the selected state's intensity, pin it, and the combination of
pinned states shows with the next one selected (here: a brow raise pinned, a smile selected).
"""
import sys

from PySide6.QtWidgets import QWidget

from model.character import load_character
from widgets.common import run_example
from widgets.composite_panel import LiveCompositePanel


def build() -> QWidget:
    panel = LiveCompositePanel()
    panel.set_character(load_character("pip"))
    panel.set_selected(("CR0", 0, 4))
    panel.pin_selected()
    panel.set_selected(("CR5", 9, 3))
    panel.set_intensity(0.7)
    panel.resize(360, 520)
    return panel


if __name__ == "__main__":
    sys.exit(run_example(build, "Live composite example"))
