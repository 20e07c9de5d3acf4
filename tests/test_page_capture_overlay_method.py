"""Capture page: the overlay names the reference points after the registration method — the
glasses' LEDs numbered 1..4, or, markerless, the corners of the face box — and follows undo."""
from __future__ import annotations

import pytest

from app.pages.capture import CapturePage
from tests.capture_train_helpers import window_on_page
from tests.registration_choice_helpers import face_project, face_with_glasses_session
from tests.test_page_capture_registration import choose

pytestmark = pytest.mark.gui


def test_the_overlay_labels_follow_the_method_and_undo(qtbot, tmp_path):
    project = face_project(tmp_path, face_with_glasses_session(tmp_path / "face"))
    win = window_on_page(qtbot, project, "capture", CapturePage)
    page = win.pages["capture"]
    try:
        qtbot.waitUntil(lambda: page.track is not None, timeout=60000)
        assert page.overlay.pointLabels() == ["1 TL", "2 TR", "3 BL", "4 BR"]
        choose(qtbot, page, "markerless")
        assert project.settings["registration"] == "markerless"
        qtbot.waitUntil(lambda: page.track is not None, timeout=60000)
        page.scrubber.setValue(5)
        assert page.overlay.method() == "markerless"
        assert page.overlay.pointLabels() == ["face TL", "face TR", "face BL", "face BR"]
        assert page.overlay.statusText().startswith("face box: ")
        assert page.overlay.leds() is not None          # the face box's corners are drawn
        win.grab().save("/tmp/h-combo/capture_markerless.png")
        win.undo_stack.undo()
        assert page.overlay.method() == "leds" and page.overlay.pointLabels()[0] == "1 TL"
    finally:
        page.cancel_tracking()
