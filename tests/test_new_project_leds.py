"""GUI New Project when the neutral frame's LEDs are not found (issue 9): the project is still
created, the Capture page opens on the neutral frame asking for the four clicks, and the clicks
(a hidden LED where it should be) give the project its LED reference."""
from __future__ import annotations

import numpy as np

from app.pages.base import Page
from app.pages.capture import CapturePage
from app.window import MainWindow
from model.frames import write_video
from model.settings import AppSettings
from tests.capture_train_helpers import DiscardOnClose
from tests.led_scenes import NEUTRAL_LEDS, scene


class NewProjectDialogs(DiscardOnClose):
    def __init__(self, video, target):
        self.video, self.target = video, target
        self.errors: list[str] = []

    def open_file(self, parent, title, file_filter):
        return self.video

    def save_project_path(self, parent, start):
        return self.target

    def choose_registration(self, parent):
        return "leds"

    def show_error(self, parent, title, message):
        self.errors.append(f"{title}: {message}")


def test_new_project_with_a_hidden_led_opens_capture_asking_for_the_clicks(qtbot, tmp_path):
    frames = np.stack([scene(NEUTRAL_LEDS[[0, 2, 3]] if i < 3 else NEUTRAL_LEDS, seed=i % 3)
                       for i in range(12)])
    video = tmp_path / "hidden.mp4"
    write_video(video, frames, 25.0)
    target = tmp_path / "hidden.coart"
    win = MainWindow(AppSettings(), dialogs=NewProjectDialogs(video, target),
                     page_factory=lambda k: CapturePage() if k == "capture" else Page())
    qtbot.addWidget(win)
    win.resize(1300, 800)
    win.show()
    qtbot.waitExposed(win)
    win.new_project()
    qtbot.waitUntil(lambda: win.project is not None, timeout=30000)
    assert win.dialogs.errors == []
    assert (target / "project.json").is_file() and win.project.led_reference is None
    page = win.pages["capture"]
    assert win.current_page_key() == "capture"
    assert page.leds_prompt.isVisible() and "click the four leds" in page.leds_prompt.text().lower()
    assert page.overlay.is_seeding() and page.frame_index == 0
    clicks = NEUTRAL_LEDS + [1.5, -1.0]
    page.overlay.seedPoints.emit(clicks)   # what the fourth click emits
    np.testing.assert_allclose(win.project.led_reference[[0, 2, 3]], NEUTRAL_LEDS[[0, 2, 3]], atol=0.5)
    np.testing.assert_allclose(win.project.led_reference[1], clicks[1])
    assert not page.leds_prompt.isVisible()
    assert win.project.led_seeds().keys() == {0}
