"""Run: python -m widgets.examples.swap_sets [--screenshot OUT.png] — the swap-set panel of a
character with nine CRs and two sets; the requests it emits are printed."""
import sys

from PySide6.QtWidgets import QWidget

from widgets.common import run_example
from widgets.swap_sets import SwapSetPanel


def build() -> QWidget:
    panel = SwapSetPanel()
    panel.resize(380, 220)
    panel.show_sets([f"CR{i}" for i in range(9)],
                    [("surprised", ("CR3", "CR4"), 5, 16), ("angry", ("CR1",), 0, 8)],
                    "surprised")
    panel.editingChanged.connect(lambda name: print("editing", name))
    panel.createRequested.connect(lambda name, regions: print("new", name, regions))
    panel.renameRequested.connect(lambda old, new: print("rename", old, new))
    panel.deleteRequested.connect(lambda name: print("delete", name))
    panel.regionsRequested.connect(lambda name, regions: print("CRs", name, regions))
    return panel


if __name__ == "__main__":
    sys.exit(run_example(build, "SwapSetPanel example"))
