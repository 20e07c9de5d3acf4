"""TakePanel example: an asymmetric smile take that holds for CR5 only; edits are printed.

    python -m widgets.examples.take_panel [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.take_panel import TakePanel


def build() -> TakePanel:
    panel = TakePanel()
    panel.show_take("#4 smile apex 120–131 (12 frames)", [("CR5", True), ("CR6", False)],
                    every=False)
    panel.every_region_toggled.connect(lambda every: print("every CR:", every))
    panel.regions_checked.connect(lambda names: print("holds for", names))
    panel.delete_requested.connect(lambda: print("delete"))
    panel.resize(300, 220)
    return panel


if __name__ == "__main__":
    raise SystemExit(run_example(build, "TakePanel example"))
