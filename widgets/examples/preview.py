"""Run: python -m widgets.examples.preview [--screenshot OUT.png] — an animated RGBA character in a
PreviewPane with caption and FPS; "Output window" opens the full-screen OutputWindow (Esc leaves
full screen) on the chosen screen."""
import sys

import cv2
import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QPushButton, QVBoxLayout, QWidget

from widgets.common import run_example
from widgets.preview import OutputWindow, PreviewPane


def character_frame(t: int, w: int = 320, h: int = 240) -> np.ndarray:
    """A round face whose mouth opens and closes."""
    img = np.zeros((h, w, 4), np.uint8)
    cv2.circle(img, (w // 2, h // 2), 100, (250, 215, 170, 255), -1)
    cv2.circle(img, (w // 2 - 35, h // 2 - 25), 10, (30, 30, 30, 255), -1)
    cv2.circle(img, (w // 2 + 35, h // 2 - 25), 10, (30, 30, 30, 255), -1)
    opening = 3 + int(22 * abs(np.sin(t / 20)))
    cv2.ellipse(img, (w // 2, h // 2 + 40), (40, opening), 0, 0, 360, (150, 40, 50, 255), -1)
    return img


def build() -> QWidget:
    window = QWidget()
    pane = PreviewPane(caption="character")
    pane.set_show_fps(True)
    output = OutputWindow(window)
    screens = QComboBox()
    screens.addItems([f"{i}: {s.name()}" for i, s in enumerate(OutputWindow.available_screens())])
    open_output = QPushButton("Output window")
    open_output.clicked.connect(lambda: output.show_on_screen(screens.currentIndex()))
    frames = [character_frame(t) for t in range(126)]   # one period, drawn once
    tick = iter(range(10 ** 9))

    def next_frame():
        frame = frames[next(tick) % len(frames)]
        pane.set_image(frame)
        if output.isVisible():
            output.set_image(frame)

    timer = QTimer(window)
    timer.setInterval(16)
    timer.timeout.connect(next_frame)
    timer.start()
    next_frame()
    controls = QHBoxLayout()
    controls.addWidget(screens)
    controls.addWidget(open_output)
    layout = QVBoxLayout(window)
    layout.addWidget(pane, 1)
    layout.addLayout(controls)
    window.resize(560, 460)
    return window


if __name__ == "__main__":
    sys.exit(run_example(build, "PreviewPane example"))
