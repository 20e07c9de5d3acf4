"""Issue 13 item 8: every control of Capture, Labels, Regions and Train has a tooltip (with its
shortcut where it has one), on the demo project with everything loaded."""
from __future__ import annotations

import pytest
from PySide6.QtWidgets import (QAbstractButton, QAbstractSlider, QAbstractSpinBox, QApplication,
                               QComboBox, QLineEdit, QScrollBar)

from app.window import MainWindow
from model.settings import AppSettings
from tests.test_app_shell import ScriptedDialogs

pytestmark = pytest.mark.gui
CONTROLS = (QAbstractButton, QAbstractSlider, QComboBox, QAbstractSpinBox, QLineEdit)
PAGES = ("capture", "labels", "regions", "train")


@pytest.fixture(scope="module")
def demo_path():
    from model.demo_project import ensure_demo_project
    return ensure_demo_project()


def untipped_controls(page) -> list[str]:
    """The visible controls of `page` without a tooltip (the line edit inside a spin box or a
    combo box is part of that control; a list's scroll bar is part of the list)."""
    missing = []
    for kind in CONTROLS:
        for control in page.findChildren(kind):
            if isinstance(control, QLineEdit) and isinstance(control.parent(),
                                                             (QAbstractSpinBox, QComboBox)):
                continue
            if isinstance(control, QScrollBar):
                continue
            if control.isVisible() and not control.toolTip().strip():
                text = control.text() if hasattr(control, "text") else ""
                missing.append(f"{type(control).__name__} {control.objectName()!r} {text!r}")
    return missing


def test_every_visible_control_of_the_four_pages_has_a_tooltip(qtbot, demo_path):
    win = MainWindow(AppSettings(), dialogs=ScriptedDialogs())
    qtbot.addWidget(win)
    win.resize(1280, 800)
    win.show()
    qtbot.waitExposed(win)
    assert win.open_project(demo_path)
    try:
        for key in PAGES:
            win.show_page(key)
            QApplication.processEvents()
            page = win.pages[key]
            assert len([c for kind in CONTROLS for c in page.findChildren(kind)
                        if c.isVisible()]) >= 4, key          # the walk sees the page's controls
            assert untipped_controls(page) == [], key
    finally:
        win.autosaver.stop()
        from app.workers import Worker
        Worker.stop_all()


def test_capture_tooltips_name_their_shortcuts(qtbot, demo_path):
    from app.pages.capture import CapturePage
    page = CapturePage()
    qtbot.addWidget(page)
    assert "(→)" in page.forward_button.toolTip() and "(←)" in page.back_button.toolTip()
    assert "(Space)" in page.play_button.toolTip()
    assert "Esc" in page.seed_button.toolTip()
