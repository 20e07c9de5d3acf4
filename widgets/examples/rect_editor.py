"""Run: python -m widgets.examples.rect_editor [--screenshot OUT.png] — place the nine default CR
rectangles on a cartoon neutral drawing; every finished drag is logged."""
import sys

import cv2
import numpy as np
from PySide6.QtWidgets import QLabel, QVBoxLayout, QWidget

from widgets.common import run_example
from widgets.rect_editor import RectEditor

DEFAULT_RECTS = {   # (x, y, w, h) on a 320x240 drawing, roughly where a cartoon's features are
    "CR0": (95, 30, 50, 30), "CR1": (140, 45, 40, 30), "CR2": (175, 30, 50, 30),
    "CR3": (100, 75, 50, 35), "CR4": (170, 75, 50, 35), "CR5": (115, 150, 45, 35),
    "CR6": (160, 150, 45, 35), "CR7": (140, 110, 40, 35), "CR8": (130, 190, 60, 30),
}


def neutral_drawing(w: int = 320, h: int = 240) -> np.ndarray:
    img = np.zeros((h, w, 4), np.uint8)
    cv2.ellipse(img, (w // 2, h // 2), (95, 115), 0, 0, 360, (250, 215, 170, 255), -1)
    cv2.ellipse(img, (w // 2, h // 2), (95, 115), 0, 0, 360, (70, 45, 30, 255), 2)
    for x in (125, 195):
        cv2.circle(img, (x, 92), 9, (30, 30, 30, 255), -1)
        cv2.line(img, (x - 20, 62), (x + 20, 58), (70, 45, 30, 255), 3)
    cv2.ellipse(img, (160, 168), (38, 12), 0, 0, 180, (150, 40, 50, 255), 3)
    return img


def build() -> QWidget:
    editor = RectEditor(neutral_drawing(), DEFAULT_RECTS)
    log = QLabel("drag a rectangle or its edges; arrows nudge the selected one")
    editor.rectChanged.connect(lambda name, old, new: log.setText(f"{name}: {old} -> {new}"))
    window = QWidget()
    layout = QVBoxLayout(window)
    layout.addWidget(editor, 1)
    layout.addWidget(log)
    window.resize(660, 540)
    return window


if __name__ == "__main__":
    sys.exit(run_example(build, "RectEditor example"))
