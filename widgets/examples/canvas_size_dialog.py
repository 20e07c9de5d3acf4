"""Run: python -m widgets.examples.canvas_size_dialog [--screenshot OUT.png] — New ▸ Blank's
question: the new drawing's size, 1024 px high with the template's 4:3 aspect by default."""
import sys

from PySide6.QtWidgets import QWidget

from widgets.canvas_size_dialog import CanvasSizeDialog
from widgets.common import run_example


def build() -> QWidget:
    dialog = CanvasSizeDialog((1365, 1024), 4 / 3)
    dialog.resize(320, 160)
    return dialog


if __name__ == "__main__":
    sys.exit(run_example(build, "Drawing size example"))
