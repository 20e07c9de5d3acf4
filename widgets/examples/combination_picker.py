"""CombinationPicker example: the three muscles of a mouth CR, zygomatic+triangularis already
combined; the chosen combination is printed.

    python -m widgets.examples.combination_picker [--screenshot OUT.png]
"""
from widgets.combination_picker import CombinationPicker
from widgets.common import run_example


def build() -> CombinationPicker:
    picker = CombinationPicker("CR5", [(9, "zygomatic_left", "smile"),
                                       (11, "risorius_left", "cheek_pinch"),
                                       (13, "triangularis_left", "frown")], taken=[(9, 13)])
    picker.accepted.connect(lambda: print("combine", picker.chosen()))
    picker.resize(320, 220)
    return picker


if __name__ == "__main__":
    raise SystemExit(run_example(build, "CombinationPicker example"))
