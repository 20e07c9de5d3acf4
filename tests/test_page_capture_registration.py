"""Issue 14 on the Capture page: the registration method of an existing project (LEDs /
markerless) is one undoable step that drops the trained models (Project.set_registration),
markerless hides the LED panel, and the readout and the tracking strip show each frame's status
and confidence; asserted on the model and on the readout's pixels."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QApplication

from app.pages.base import Page
from app.pages.capture import CapturePage
from app.window import MainWindow
from model.frames import write_video
from model.project import Project
from model.settings import AppSettings
from tests.capture_train_helpers import DiscardOnClose, window_on_page
from tests.registration_choice_helpers import face_project, face_with_glasses_session
from widgets.common import LED_STATUS_COLOURS
from widgets.registration_readout import BAR_FULL
from widgets.tracking_strip import LOW_CONFIDENCE_COLOUR

pytestmark = pytest.mark.gui


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return face_with_glasses_session(tmp_path_factory.mktemp("face"))


def rgb(image, x, y) -> tuple[int, int, int]:
    c = QColor(image.pixel(x, y))
    return c.red(), c.green(), c.blue()


def bar_fill(readout) -> int:
    """How many pixels of the confidence bar's middle row are filled (green or violet)."""
    image, bar = readout.grab().toImage(), readout.bar_rect()
    y = bar.center().y()
    return sum(rgb(image, x, y) in (BAR_FULL, LOW_CONFIDENCE_COLOUR)
               for x in range(bar.left(), bar.right() + 1))


def choose(qtbot, page, method: str) -> None:
    """Pick `method` in the box with the keyboard, as the technician would."""
    combo = page.method_combo
    combo.setFocus()
    key = Qt.Key.Key_Down if combo.findData(method) > combo.currentIndex() else Qt.Key.Key_Up
    qtbot.keyClick(combo, key)


def test_switching_to_markerless_drops_the_models_and_undo_brings_them_back(qtbot, tmp_path, files):
    project = face_project(tmp_path, files)
    models, leds = dict(project.models), project.led_reference.copy()
    win = window_on_page(qtbot, project, "capture", CapturePage)
    page = win.pages["capture"]
    try:
        qtbot.waitUntil(lambda: page.track is not None, timeout=60000)
        assert page.led_panel.isVisible() and page.seed_button.isVisible()
        assert page.readout.status() == page.track.statuses[0]
        assert page.readout.confidence() is None and page.readout.bar_rect().isEmpty()
        chip = page.readout.chip_rect().center()
        assert rgb(page.readout.grab().toImage(), chip.x(), chip.y()) == \
            LED_STATUS_COLOURS[page.readout.status()]

        choose(qtbot, page, "markerless")
        assert page.method_combo.currentData() == "markerless"
        assert project.settings["registration"] == "markerless" and project.models == {}
        assert win.undo_stack.count() == 1
        assert win.undo_stack.undoText() == "Registration: markerless"
        assert not page.led_panel.isVisible() and not page.seed_button.isVisible()
        qtbot.waitUntil(lambda: page.track is not None, timeout=60000)
        assert page.track.lost() == 0
        page.scrubber.setValue(5)
        confidence = page.readout.confidence()
        assert confidence == pytest.approx(float(page.track.confidence[5]))
        assert 0.3 < confidence <= 1.0 and page.readout.status() == "tracked"
        image = page.readout.grab().toImage()
        chip = page.readout.chip_rect().center()
        assert rgb(image, chip.x(), chip.y()) == LED_STATUS_COLOURS["tracked"]
        width = page.readout.bar_rect().width()
        assert abs(bar_fill(page.readout) - confidence * width) <= 2
        assert f"{confidence:.2f}" in page.readout.text() and "markerless" in page.readout.toolTip()

        win.undo_stack.undo()
        assert project.settings["registration"] == "leds"
        assert project.models == models and np.array_equal(project.led_reference, leds)
        assert page.method_combo.currentData() == "leds" and page.led_panel.isVisible()
        page.scrubber.setValue(4)
        assert page.readout.confidence() is None and bar_fill(page.readout) == 0
        win.undo_stack.redo()
        assert project.settings["registration"] == "markerless" and project.models == {}
    finally:
        page.cancel_tracking()


class RecordingDialogs(DiscardOnClose):
    def __init__(self):
        self.errors: list[str] = []

    def show_error(self, parent, title, message):
        self.errors.append(f"{title}: {message}")


def test_markerless_without_a_face_is_refused_with_one_message(qtbot, tmp_path):
    video = tmp_path / "leds_only.mp4"
    frames = np.full((6, 240, 320), 30, np.uint8)
    for x, y in ((90, 80), (230, 80), (90, 110), (230, 110)):
        frames[:, y - 2:y + 3, x - 2:x + 3] = 255
    write_video(video, frames, 25.0)
    project = Project.create(tmp_path / "p.coart", video)
    dialogs = RecordingDialogs()
    win = MainWindow(AppSettings(), dialogs=dialogs,
                     page_factory=lambda k: CapturePage() if k == "capture" else Page())
    qtbot.addWidget(win)
    win.set_project(project)
    win.show_page("capture")
    win.show()
    qtbot.waitExposed(win)
    page = win.pages["capture"]
    try:
        before = project.changes
        choose(qtbot, page, "markerless")
        assert len(dialogs.errors) == 1 and "no face" in dialogs.errors[0].lower()
        assert project.settings["registration"] == "leds" and project.changes == before
        assert win.undo_stack.count() == 0
        assert page.method_combo.currentData() == "leds" and page.led_panel.isVisible()
    finally:
        page.cancel_tracking()


def test_arrows_move_a_focused_spin_box_not_the_video(qtbot, tmp_path, files):
    win = window_on_page(qtbot, face_project(tmp_path, files), "capture", CapturePage)
    win.activateWindow()      # the page's shortcuts reach an active window only
    qtbot.waitUntil(lambda: QApplication.activeWindow() is win, timeout=2000)
    page = win.pages["capture"]
    try:
        frame, takes = page.scrubber.value(), page.reps_spin.value()
        page.reps_spin.setFocus()
        for key in (Qt.Key.Key_Right, Qt.Key.Key_Left, Qt.Key.Key_Right):   # the text cursor moves
            qtbot.keyClick(page.reps_spin, key)
        assert page.scrubber.value() == frame and page.reps_spin.value() == takes
        qtbot.keyClick(page.reps_spin, Qt.Key.Key_Up)
        assert page.scrubber.value() == frame and page.reps_spin.value() == takes + 1
        page.view.setFocus()
        qtbot.keyClick(page.view, Qt.Key.Key_Right)
        assert page.scrubber.value() == frame + 1
    finally:
        page.cancel_tracking()
