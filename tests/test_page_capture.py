"""Capture page, driven as a user would: seed the LEDs by clicks, drag the threshold slider,
track the whole video, record a guided session from a video standing in for the camera."""
from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QStyle, QStyleOptionSlider

from app.pages.capture import CapturePage
from app.pages.capture_commands import SEEDS_KEY
from model.frames import CameraSource
from model.synth import LED_CENTRES
from tests.capture_train_helpers import window_on_page, make_smile_project, smile_session
from widgets.common import LED_STATUS_COLOURS


@pytest.fixture(scope="module")
def session():
    return smile_session()


@pytest.fixture
def window(qtbot, tmp_path, session):
    project = make_smile_project(tmp_path, *session)
    win = window_on_page(qtbot, project, "capture", CapturePage)
    yield win
    win.pages["capture"].cancel_tracking()


def click_check(qtbot, box):
    """Click a check box on its indicator (its centre may be empty space right of the text)."""
    qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=QPoint(8, box.height() // 2))


def click_image(qtbot, view, x, y):
    qtbot.mouseClick(view.viewport(), Qt.MouseButton.LeftButton, pos=view.map_from_image(x, y))


def strip_colour(page, frame):
    image = page.strip.grab().toImage()
    x = int((frame + 0.5) / page.strip.frame_count() * image.width())
    c = image.pixelColor(x, image.height() // 2)
    return c.red(), c.green(), c.blue()


def wait_tracked(qtbot, page):
    qtbot.waitUntil(lambda: page._track_worker is None and page.track is not None, timeout=20000)


def test_seed_leds_by_clicks_sets_the_reference_and_undo_restores(qtbot, window):
    page, project = window.pages["capture"], window.project
    original = project.led_reference.copy()
    project.led_reference = None
    project.mark_dirty("leds")
    assert page.needs() == "LED reference missing"
    qtbot.mouseClick(page.seed_button, Qt.MouseButton.LeftButton)
    assert page.overlay.is_seeding()
    for x, y in LED_CENTRES + 2.0:   # a little off: the seed snaps to the blobs
        click_image(qtbot, page.view, x, y)
    assert not page.overlay.is_seeding()
    assert window.undo_stack.count() == 1
    np.testing.assert_allclose(project.led_reference, original, atol=0.3)
    assert np.allclose(project.extra[SEEDS_KEY]["0"], project.led_reference)
    assert page.needs() is None
    assert page.overlay.status() == "seeded"
    window.undo_stack.undo()
    assert project.led_reference is None and SEEDS_KEY not in project.extra
    assert page.needs() == "LED reference missing"
    window.undo_stack.redo()
    np.testing.assert_allclose(project.led_reference, original, atol=0.3)


def drag_slider(qtbot, slider, dx_steps):
    option = QStyleOptionSlider()
    slider.initStyleOption(option)
    handle = slider.style().subControlRect(QStyle.ComplexControl.CC_Slider, option,
                                           QStyle.SubControl.SC_SliderHandle, slider).center()
    qtbot.mousePress(slider, Qt.MouseButton.LeftButton, pos=handle)
    for k in range(1, 6):
        qtbot.mouseMove(slider, QPoint(handle.x() + dx_steps * k // 5, handle.y()))
    qtbot.mouseRelease(slider, Qt.MouseButton.LeftButton,
                       pos=QPoint(handle.x() + dx_steps, handle.y()))


def test_threshold_drag_is_one_command_with_live_feedback(qtbot, window):
    page, project, stack = window.pages["capture"], window.project, window.undo_stack
    click_check(qtbot, page.auto_threshold)   # to a fixed threshold
    assert stack.count() == 1 and project.led_params.threshold is not None
    before = project.led_params.threshold
    drag_slider(qtbot, page.threshold_slider, 60)
    assert stack.count() == 2, [stack.text(i) for i in range(stack.count())]
    after = project.led_params.threshold
    assert after > before and after == page.threshold_slider.value()
    assert f"Threshold {after} (fixed)" in page.feedback_label.text()
    # the view now redraws with the pixels above the threshold painted over the frame
    click_check(qtbot, page.show_mask)
    assert page.view.has_overlay()
    stack.undo()
    assert project.led_params.threshold == before and page.threshold_slider.value() == before
    stack.undo()
    assert project.led_params.threshold is None and page.auto_threshold.isChecked()


def test_tracking_the_video_fills_the_strip_and_counts_lost_frames(qtbot, window):
    page, project = window.pages["capture"], window.project
    wait_tracked(qtbot, page)   # showing the page started it
    assert len(page.strip.statuses()) == 75 and "lost" not in page.strip.statuses()
    assert strip_colour(page, 40) == LED_STATUS_COLOURS["tracked"]
    assert page.needs() is None
    # a fixed threshold above the LEDs' brightness loses them everywhere
    click_check(qtbot, page.auto_threshold)
    page.threshold_slider.setFocus()
    qtbot.keyClick(page.threshold_slider, Qt.Key.Key_End)
    assert project.led_params.threshold == 254
    assert page.track is None   # the old statuses no longer hold
    qtbot.mouseClick(page.track_button, Qt.MouseButton.LeftButton)
    wait_tracked(qtbot, page)
    assert page.needs() == "75 frames lost"
    assert strip_colour(page, 40) == LED_STATUS_COLOURS["lost"]
    assert page.overlay.leds() is None and "NOT found" in page.feedback_label.text()
    # new settings make the strip stale; tracking again, then cancel: nothing is counted
    qtbot.keyClick(page.threshold_slider, Qt.Key.Key_PageDown)
    assert page.track is None and page.needs() is None
    qtbot.mouseClick(page.track_button, Qt.MouseButton.LeftButton)
    worker = page._track_worker
    qtbot.mouseClick(page.track_cancel, Qt.MouseButton.LeftButton)
    with qtbot.waitSignal(worker.signals.finished, timeout=10000):
        pass
    assert page.track is None and page.track_summary.text() == "tracking cancelled"
    assert page.track_button.isEnabled() and set(page.strip.statuses()) == {None}


def test_transport_keys_and_strip_click(qtbot, window):
    page = window.pages["capture"]
    page.setFocus()
    qtbot.keyClick(page, Qt.Key.Key_Right)
    qtbot.keyClick(page, Qt.Key.Key_Right)
    assert page.frame_index == 2 and page.frame_label.text().startswith("frame 3 / 75")
    qtbot.keyClick(page, Qt.Key.Key_Left)
    assert page.frame_index == 1
    qtbot.mouseClick(page.strip, Qt.MouseButton.LeftButton,
                     pos=QPoint(page.strip.width() * 3 // 4, page.strip.height() // 2))
    assert abs(page.frame_index - 56) <= 1
    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
    start = page.frame_index
    qtbot.waitUntil(lambda: page.frame_index >= start + 3, timeout=5000)
    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
    assert not page.play_timer.isActive()


def test_guided_session_records_the_training_video_and_proposes_labels(qtbot, window, tmp_path):
    page, project, stack = window.pages["capture"], window.project, window.undo_stack
    old_video, old_labels = project.video_path(), project.labels.to_dict()
    # no camera on this machine: a video file through the camera code path stands in
    assert page.open_frames(CameraSource(str(old_video)))
    assert page.is_live() and page.session_button.isEnabled()
    page.reps_spin.setValue(2)
    steps = {"relax": 0.2, "onset": 0.2, "hold": 0.2, "release": 0.2}  # 5 frames each at 25 fps
    page.start_session(interval_ms=2, gestures=("smile",), step_seconds=steps,
                       countdown_seconds=0.4)
    assert "Get ready" in page.prompt_label.text() and page.prompt_label.isVisible()
    qtbot.waitUntil(lambda: "Smile — 1 of 2" in page.prompt_label.text(), timeout=5000)
    qtbot.waitUntil(lambda: "Smile — 2 of 2" in page.prompt_label.text(), timeout=5000)
    qtbot.waitUntil(lambda: stack.count() == 1, timeout=20000)
    assert not page.prompt_label.isVisible()
    segments = [(s.phase, s.start, s.end) for s in project.labels.segments]
    assert segments == [("positive", 15, 19), ("apex", 20, 24), ("negative", 25, 29),
                        ("positive", 35, 39), ("apex", 40, 44), ("negative", 45, 49)]
    assert project.labels.neutral_frame == 5
    assert project.video_path() != old_video and len(page.source) == 50
    assert project.video_path().suffix == ".mkv"       # stored lossless (FFV1), not re-encoded
    assert page.showing_project_video and project.led_reference is not None
    stack.undo()
    assert project.video_path() == old_video and project.labels.to_dict() == old_labels
    stack.redo()
    assert len(project.labels.segments) == 6


def test_malformed_stored_seeds_show_one_message_and_the_page_works(qtbot, tmp_path, session):
    """Issue 10: a damaged led_seeds entry in the project no longer crashes the page."""
    from app.pages.base import Page
    from app.window import MainWindow
    from model.settings import AppSettings
    from tests.capture_train_helpers import DiscardOnClose

    class Recording(DiscardOnClose):
        errors: list[str] = []

        def show_error(self, parent, title, message):
            self.errors.append(f"{title}: {message}")

    project = make_smile_project(tmp_path, *session)
    project.extra[SEEDS_KEY] = {"3": [[1, 2]], "zero": "x"}
    win = MainWindow(AppSettings(), dialogs=Recording(),
                     page_factory=lambda k: CapturePage() if k == "capture" else Page())
    qtbot.addWidget(win)
    win.set_project(project)
    win.show()
    page = win.pages["capture"]
    assert len(win.dialogs.errors) == 1 and "Stored LED seeds" in win.dialogs.errors[0]
    assert "seed that frame again" in win.dialogs.errors[0]
    qtbot.waitUntil(lambda: page._track_worker is None and page.track is not None, timeout=20000)
    assert page.track.statuses[3] != "seeded"   # the damaged seed was skipped
    page.cancel_tracking()
