"""Run: python -m widgets.examples.state_grid [--screenshot OUT.png] — the default catalogue's CR
states with some filled thumbnails; click or use the arrow keys, Enter 'activates', drop an image
file on a cell."""
import sys

import cv2
import numpy as np
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

from model.catalogue import DEFAULT_REGION_TITLES, MUSCLES
from widgets.common import muscle_colour, run_example
from widgets.state_grid import StateGrid

LEVELS = 4


def default_regions() -> list[tuple[str, tuple[int, ...]]]:
    """CR name -> its muscles, from the catalogue's default regions."""
    return [(name, tuple(m.id for m in MUSCLES if m.default_region == name))
            for name in DEFAULT_REGION_TITLES]


def sample(muscle: int, level: int) -> np.ndarray:
    """A stand-in sample: a mouth-like arc that opens with the level, in the muscle's colour."""
    img = np.zeros((48, 64, 4), np.uint8)
    cv2.ellipse(img, (32, 20), (24, 4 + 4 * level), 0, 0, 180, (*muscle_colour(muscle), 255), 3)
    return img


def build() -> QWidget:
    grid = StateGrid(default_regions(), levels=LEVELS)
    for region, muscles in default_regions():
        for m in muscles:
            for level in range(1, LEVELS + 1):
                if (m + level) % 3:                      # leave some states empty
                    grid.set_thumbnail(region, m, level, sample(m, level))
    status = QLabel("click a state")
    grid.stateSelected.connect(lambda r, m, k: status.setText(f"selected {r} {MUSCLES[m].name} L{k}"))
    grid.stateActivated.connect(lambda r, m, k: status.setText(f"activated {r} {MUSCLES[m].name} L{k}"))
    grid.fileDropped.connect(lambda r, m, k, path: status.setText(f"dropped {path} on {r} L{k}"))
    window = QWidget()
    layout = QVBoxLayout(window)
    layout.addWidget(grid, 1)
    layout.addWidget(status)
    window.resize(520, 640)
    return window


if __name__ == "__main__":
    sys.exit(run_example(build, "StateGrid example"))
