"""Issue 13 (a newcomer can finish): the window fits 1280x800, the threshold-at-the-top crash,
undo that names its step and shows its page, the emergency copy only when unsaved, "no project"
badges, the start screen, the Help menu, `coart --version` and `--size`; driven with real
widgets, keys and mouse, with assertions on the model and on pixels."""
from __future__ import annotations

import sys

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QColor
from PySide6.QtWidgets import QApplication, QMessageBox, QTableWidget, QTextBrowser

from app.pages.capture import CapturePage
from app.window import MainWindow, NO_PROJECT
from model.leds import LedParams, _blob_centroid, refine_seed
from model.settings import AppSettings
from tests.capture_train_helpers import make_smile_project, smile_session, window_on_page
from tests.test_app_shell import (BrightnessPage, ScriptedDialogs, StandInRecovery, show_active,
                                  type_up)

pytestmark = pytest.mark.gui
LEFT = Qt.MouseButton.LeftButton


@pytest.fixture
def store(tmp_path):
    folder = tmp_path / "recovery"
    folder.mkdir()
    return StandInRecovery(folder)


@pytest.fixture
def window(qtbot, store):
    win = MainWindow(AppSettings(), page_factory=BrightnessPage, dialogs=ScriptedDialogs(),
                     recovery_store=store)
    show_active(qtbot, win)
    return win


@pytest.fixture
def project(tmp_path):
    from model.project import Project
    from model.regions import load_default_template
    project = Project(load_default_template())
    project.path = tmp_path / "actor.coart"
    return project


# -- item 2: the LED centre of a tiny blob at a high fixed threshold --------------------------
def test_blob_centroid_of_a_two_pixel_wide_blob_is_its_weighted_centre():
    # cv2.moments gives m00 = 0 for patches two pixels wide: this divided by zero.
    patch = np.array([[250, 254], [252, 254]], np.uint8)
    mask = patch > 249
    x, y = _blob_centroid(patch, mask, 10, 20, 249)
    weights = patch.astype(float) - 249
    assert x == pytest.approx(10 + weights[:, 1].sum() / weights.sum())
    assert y == pytest.approx(20 + weights[1].sum() / weights.sum())


def test_blob_centroid_with_nothing_above_the_threshold_is_the_mask_centre():
    patch = np.full((3, 3), 200, np.uint8)
    assert _blob_centroid(patch, patch > 0, 5, 7, 200) == (6.0, 8.0)


def test_seeding_tiny_leds_at_a_high_fixed_threshold_does_not_divide_by_zero():
    img = np.full((120, 160), 40, np.uint8)
    centres = [(40, 40), (120, 40), (40, 80), (120, 80)]
    for x, y in centres:
        img[y:y + 2, x:x + 2] = 255          # 2x2 px LEDs
    blobs = refine_seed(img, np.array(centres, float) + 1, LedParams(threshold=254))
    np.testing.assert_allclose(blobs.points, np.array(centres) + 0.5, atol=0.6)


@pytest.fixture(scope="module")
def session():
    return smile_session()


def test_capture_threshold_dragged_to_the_top_keeps_working(qtbot, tmp_path, session):
    """Seed, untick automatic, move the threshold to its top: no exception, the page says what
    it found and the document holds the fixed threshold."""
    win = window_on_page(qtbot, make_smile_project(tmp_path, *session), "capture", CapturePage)
    page = win.pages["capture"]
    try:
        qtbot.mouseClick(page.auto_threshold, LEFT, pos=QPoint(8, page.auto_threshold.height() // 2))
        assert not page.auto_threshold.isChecked()
        page.threshold_slider.setFocus()
        qtbot.keyClick(page.threshold_slider, Qt.Key.Key_End)
        assert page.threshold_slider.value() == 254
        assert win.project.led_params.threshold == 254
        assert "Threshold 254 (fixed)" in page.feedback_label.text()
        page.retrack_timer.timeout.emit()  # the retrack the drag schedules, now
        qtbot.waitUntil(lambda: page._track_worker is None, timeout=30000)
    finally:
        page.cancel_tracking()


# -- item 1: every page fits a 1280x800 laptop --------------------------------------------------
@pytest.fixture(scope="module")
def demo_path():
    from model.demo_project import ensure_demo_project
    return ensure_demo_project()


@pytest.mark.parametrize("size", [(1280, 800), (1920, 1080)])
def test_every_page_fits_the_screen_and_the_history_dock_does_not_widen_it(qtbot, demo_path,
                                                                          size, tmp_path):
    win = MainWindow(AppSettings(), dialogs=ScriptedDialogs())
    qtbot.addWidget(win)
    win.resize(*size)
    win.show()
    qtbot.waitExposed(win)
    assert win.open_project(demo_path)
    for dock_shown in (False, True):
        win.history_dock.setVisible(dock_shown)
        for key in win.pages:
            win.show_page(key)
            QApplication.processEvents()
            hint = win.minimumSizeHint()
            assert hint.width() <= 1280 and hint.height() <= 800, (key, hint)
            assert (win.width(), win.height()) == size, key
            # the page is laid out at least as large as its room (it scrolls when larger)
            assert win.pages[key].width() >= win.page_scrolls[key].viewport().width() - 1
            # without the History dock every page fits, Perform included
            if not dock_shown:
                scroll = win.page_scrolls[key]
                assert not scroll.horizontalScrollBar().isVisible(), key
                assert not scroll.verticalScrollBar().isVisible(), key
    image = win.grab().toImage()
    assert (image.width(), image.height()) == size
    win.autosaver.stop()
    from app.workers import Worker
    Worker.stop_all()   # the pages' background work (motion energy, tracking) ends with the test


def test_cli_size_renders_the_window_at_that_size(tmp_path, demo_path):
    import subprocess
    from PySide6.QtGui import QImage
    out = tmp_path / "train.png"
    env = {**__import__("os").environ, "QT_QPA_PLATFORM": "offscreen",
           "XDG_CONFIG_HOME": str(tmp_path / "config"), "XDG_DATA_HOME": str(tmp_path / "data")}
    done = subprocess.run([sys.executable, "-m", "app.cli", str(demo_path), "--page", "train",
                           "--screenshot", str(out), "--size", "1280x800"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    image = QImage(str(out))
    assert (image.width(), image.height()) == (1280, 800)


def test_cli_size_that_is_not_a_size_is_one_line_and_status_two(capsys):
    from app.cli import main
    assert main(["--size", "big", "--screenshot", "x.png"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "1280x800" in err


def test_cli_version_prints_the_studio_and_library_versions(capsys):
    from app.cli import main
    from app.version import studio_version
    assert main(["--version"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"coart {studio_version()}"
    assert any(line.strip().startswith("numpy ") for line in out)
    assert any(line.strip().startswith("PySide6 ") for line in out)


# -- item 5: undo names the step and shows its page ---------------------------------------------
def test_ctrl_z_on_another_page_switches_to_the_steps_page_and_names_it(window, project, qtbot):
    window.set_project(project)
    window.show_page("regions")
    type_up(qtbot, window)                       # "Set brightness" on Regions
    window.show_page("perform")
    assert window.current_page_key() == "perform"
    qtbot.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert project.extra.get("brightness", 0) == 0
    assert window.current_page_key() == "regions"
    assert window.statusBar().currentMessage() == "Undid: Set brightness on Regions"
    window.show_page("train")
    qtbot.keyClick(window, Qt.Key.Key_Z,
                   Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert project.extra["brightness"] == 1
    assert window.current_page_key() == "regions"
    assert window.statusBar().currentMessage() == "Redid: Set brightness on Regions"


def test_undo_with_nothing_to_undo_says_so(window, project):
    window.set_project(project)
    window.undo_step()
    assert window.statusBar().currentMessage() == "Nothing to undo"


def test_history_click_still_goes_back_to_a_step(window, project, qtbot):
    window.set_project(project)
    type_up(qtbot, window, 1)
    window.undo_stack.setIndex(0)
    assert project.extra.get("brightness", 0) == 0


# -- item 10: emergency copies, badges, the start screen ----------------------------------------
def test_crash_with_nothing_unsaved_writes_no_emergency_copy(window, project, store, monkeypatch):
    from app import main as app_main
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    window.set_project(project)
    assert not window.is_dirty()
    app_main.install_excepthook(window)
    try:
        raise RuntimeError("boom while clean")
    except RuntimeError:
        sys.excepthook(*sys.exc_info())
    assert store.emergencies == 0 and not store.copy_path(project).exists()
    box = next(w for w in QApplication.topLevelWidgets()
               if isinstance(w, QMessageBox) and w.isVisible())
    assert "Nothing was unsaved" in box.informativeText()
    box.close()


def test_with_no_project_every_badge_says_so_and_the_start_screen_is_shown(window):
    assert window.project is None
    assert {tab.badge.text() for tab in window.page_tabs.values()} == {NO_PROJECT}
    assert window.start_screen_shown() and window.start_screen.isVisible()


def test_start_screen_lists_recent_projects_with_thumbnails_and_opens_one(qtbot, demo_path,
                                                                         tmp_path):
    win = MainWindow(AppSettings(recent_files=[str(demo_path), str(tmp_path / "gone.coart")]),
                     dialogs=ScriptedDialogs(), page_factory=BrightnessPage)
    show_active(qtbot, win)
    listing = win.start_screen.recent_list
    assert listing.count() == 1                  # the vanished project is not offered
    icon = listing.item(0).icon().pixmap(160, 120).toImage()
    centre = QColor(icon.pixel(icon.width() // 2, icon.height() // 2))
    assert centre.value() > 40                   # the actor's face, not an empty grey square
    rect = listing.visualItemRect(listing.item(0))
    qtbot.mouseClick(listing.viewport(), LEFT, pos=rect.center())
    assert win.project is not None and str(win.project.path) == str(demo_path)
    assert not win.start_screen_shown()
    win.autosaver.stop()


def test_start_screen_buttons_reach_new_open_and_the_walkthroughs(window, qtbot, monkeypatch):
    asked = []
    monkeypatch.setattr(window.dialogs, "open_file",
                        lambda *args: asked.append("video") or None, raising=False)
    monkeypatch.setattr(window.dialogs, "open_project_path",
                        lambda *args: asked.append("folder") or None, raising=False)
    qtbot.mouseClick(window.start_screen.new_button, LEFT)
    qtbot.mouseClick(window.start_screen.open_button, LEFT)
    assert asked == ["video", "folder"]
    qtbot.mouseClick(window.start_screen.walkthrough_buttons["artist"], LEFT)
    browser = window._help_window.findChild(QTextBrowser, "walkthroughText")
    assert "The studio: the puppet" in browser.textCursor().block().text()
    window._help_window.close()


def test_file_start_screen_comes_back_after_a_project_is_open(window, project):
    window.set_project(project)
    assert not window.start_screen_shown()
    window.actions.start_screen.trigger()
    assert window.start_screen_shown()
    window.show_page("train")
    assert not window.start_screen_shown()


# -- item 8: Help menu, shortcuts, check boxes ----------------------------------------------------
def test_help_menu_has_walkthroughs_shortcuts_and_about(window, qtbot):
    menus = {a.text().replace("&", ""): a.menu() for a in window.menuBar().actions()}
    texts = [a.text().replace("&", "") for a in menus["Help"].actions() if a.text()]
    assert texts == ["Walkthroughs…", "Keyboard Shortcuts…", "About CoArt Studio"]
    window.actions.shortcuts.trigger()
    table = window._help_window.findChild(QTableWidget, "shortcutsTable")
    rows = {(table.item(r, 1).text(), table.item(r, 2).text()) for r in range(table.rowCount())}
    assert ("Ctrl+Z", "Undo") in rows and ("B", "Brush") in rows
    window._help_window.close()
    window.actions.about.trigger()
    about = window._help_window
    assert "numpy" in about.text() and "PySide6" in about.text()
    about.close()


def test_an_unticked_check_box_is_visible_on_the_dark_theme(qtbot):
    from app.main import STYLE_SHEET
    from PySide6.QtWidgets import QCheckBox, QWidget, QVBoxLayout
    holder = QWidget()
    holder.setStyleSheet(STYLE_SHEET.read_text(encoding="utf-8")
                         + "QWidget { background: #2b2d31; }")
    box = QCheckBox("show pixels above the threshold", holder)
    QVBoxLayout(holder).addWidget(box)
    qtbot.addWidget(holder)
    holder.show()
    qtbot.waitExposed(holder)
    image = box.grab().toImage()
    row = [QColor(image.pixel(x, image.height() // 2)).value() for x in range(0, 20)]
    assert max(row) - min(row) > 80               # the box's outline stands out from the page


# -- item 9 (Regions part): moving a muscle out of another CR says so -------------------------
def test_ticking_a_muscle_held_by_another_cr_says_it_moved(qtbot, tmp_path):
    from app.pages.regions import RegionsPage
    from tests.regions_labels_helpers import make_project
    from tests.test_page_regions import click_muscle
    project = make_project(tmp_path)
    win = window_on_page(qtbot, project, "regions", RegionsPage)
    page = win.pages["regions"]
    page.region_list.setCurrentRow(8)               # CR8; muscle 8 is held by CR7
    click_muscle(qtbot, page, 8)
    assert 8 in project.template.region("CR8").muscles
    message = win.statusBar().currentMessage()
    assert "moved out of CR7 into CR8" in message
    assert win.undo_stack.text(win.undo_stack.count() - 1).startswith("Move ")


# -- item 8: the paint keys work wherever the focus is on the Character page --------------------
def test_paint_keys_work_with_the_focus_on_the_grid_or_the_sidebar(qtbot, tmp_path):
    from app.pages.base import Page
    from app.pages.character import CharacterPage
    from model.labels import Labels
    from model.project import Project
    from model.regions import Template
    from tests.capture_train_helpers import DiscardOnClose
    from tests.project_helpers import write_tiny_session
    from tests.test_page_character import LABELS
    video, regions = write_tiny_session(tmp_path)
    project = Project.create(tmp_path / "p.coart", video, labels=Labels.from_dict(LABELS),
                             regions=Template.from_dict(regions))
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=DiscardOnClose(),
                     page_factory=lambda key: CharacterPage() if key == "character" else Page())
    show_active(qtbot, win)
    win.set_project(project)
    win.show_page("character")
    page = win.pages["character"]
    page.grid.setFocus()                                   # not the canvas
    qtbot.keyClick(page.grid, Qt.Key.Key_E)
    assert page.canvas.tool() == "eraser" and page.tool_buttons["eraser"].isChecked()
    win.sidebar.setFocus()
    qtbot.keyClick(win.sidebar, Qt.Key.Key_I)
    assert page.canvas.tool() == "picker"
    size = page.canvas.brush_size()
    qtbot.keyClick(win.sidebar, Qt.Key.Key_BracketRight)
    assert page.canvas.brush_size() > size
    qtbot.keyClick(win.sidebar, Qt.Key.Key_B)
    assert page.canvas.tool() == "brush"
    # on another page the letters are not paint keys
    win.show_page("train")
    win.sidebar.setFocus()
    qtbot.keyClick(win.sidebar, Qt.Key.Key_E)
    assert page.canvas.tool() == "brush"


# -- item 6: Labels letters, legend, the thumbnail under a dragged edge ---------------------------
def test_labels_thumbnail_follows_a_dragged_edge_and_bands_carry_letters(qtbot, tmp_path):
    from tests.regions_labels_helpers import make_project
    from tests.test_page_labels import at, build_page, index_of, row_y
    project = make_project(tmp_path)
    page = build_page(qtbot, project)
    i = index_of(project.labels, "smile", "negative")
    end = project.labels.segments[i].end
    page.timeline.set_playhead(0)
    viewport = page.timeline.viewport()
    y = row_y(page, "smile")
    qtbot.mousePress(viewport, LEFT, pos=at(page, end + 0.5, y))
    for x in np.linspace(end + 0.5, end + 6.2, 6)[1:]:
        qtbot.mouseMove(viewport, at(page, x, y))
    qtbot.waitUntil(lambda: page.thumbnail_frame() == end + 6, timeout=3000)
    qtbot.wait(50)   # the coalescing timer shows the frame
    shown = page.thumbnail.image()
    np.testing.assert_array_equal(shown, page._source.read(end + 6))
    assert not np.array_equal(shown, page._source.read(0))
    qtbot.mouseRelease(viewport, LEFT, pos=at(page, end + 6.2, y))
    assert project.labels.segments[i].end == end + 6
    assert page.thumbnail_frame() == page.timeline.playhead() == 0
    # the legend names the three phases; the bands are letter-marked
    text = page.phase_legend.text()
    assert all(f"<b>{letter}</b>" in text for letter in "PAN")
    bands = page.timeline._bands
    assert {b.letter for b in bands} == {"P", "A", "N"}


def test_sidebar_order_puts_labels_before_regions(window):
    keys = [window.sidebar.item(r).data(Qt.ItemDataRole.UserRole)
            for r in range(window.sidebar.count())]
    assert keys == ["capture", "labels", "regions", "train", "character", "perform"]


# -- item 9 (Regions): the difference image ------------------------------------------------------
def test_smoothing_takes_the_8x8_blocks_out_of_the_difference():
    from app.pages.regions import smoothed_difference
    rng = np.random.default_rng(0)
    blocks = np.kron(rng.normal(0, 1, (16, 16)), np.ones((8, 8))).astype(np.float32)
    gesture = np.zeros((128, 128), np.float32)
    gesture[40:60, 30:100] = 6.0                        # the brow's real change
    smooth = smoothed_difference(gesture + blocks)
    def edge_energy(img):                                # steps at the block borders
        return float(np.abs(np.diff(img, axis=1))[:, 7::8].mean())
    assert edge_energy(smooth) < 0.5 * edge_energy(gesture + blocks)
    assert smooth[50, 65] > 4.0                         # the gesture survives


def test_regions_colour_scale_smooth_and_fill_options(qtbot, tmp_path):
    from app.pages.regions import RegionsPage
    from tests.regions_labels_helpers import make_project
    win = window_on_page(qtbot, make_project(tmp_path), "regions", RegionsPage)
    page = win.pages["regions"]
    page.gesture_combo.setCurrentText("smile")
    assert page.scale_low.text().startswith("−") and page.scale_high.text().startswith("+")
    scale = page.scale_bar.pixmap().toImage()
    left, right = QColor(scale.pixel(2, 6)), QColor(scale.pixel(scale.width() - 3, 6))
    assert left.blue() > left.red() and right.red() > right.blue()   # blue darker, red brighter
    assert page.editor.fill_alpha() == 0                  # outlines only by default
    qtbot.mouseClick(page.fill_check, LEFT, pos=QPoint(8, page.fill_check.height() // 2))
    assert page.editor.fill_alpha() > 0
    smooth_on = page.editor.grab().toImage()
    qtbot.mouseClick(page.smooth_check, LEFT, pos=QPoint(8, page.smooth_check.height() // 2))
    assert not page.smooth_check.isChecked()
    assert page.editor.grab().toImage() != smooth_on     # the raw difference is shown instead


# -- item 8: arrows on Capture move a focused slider, not the video --------------------------------
def test_capture_arrows_move_a_focused_slider_and_otherwise_step_the_video(qtbot, tmp_path,
                                                                          session):
    win = window_on_page(qtbot, make_smile_project(tmp_path, *session), "capture", CapturePage)
    page = win.pages["capture"]
    try:
        qtbot.mouseClick(page.auto_threshold, LEFT, pos=QPoint(8, page.auto_threshold.height() // 2))
        frame = page.scrubber.value()
        level = page.threshold_slider.value()
        page.threshold_slider.setFocus()
        qtbot.keyClick(page.threshold_slider, Qt.Key.Key_Right)
        assert page.threshold_slider.value() == level + 1 and page.scrubber.value() == frame
        page.scrubber.setFocus()
        qtbot.keyClick(page.scrubber, Qt.Key.Key_Right)
        assert page.scrubber.value() == frame + 1
        # every button and slider of the page says what it does
        from PySide6.QtWidgets import QAbstractButton, QAbstractSlider
        controls = page.findChildren(QAbstractButton) + page.findChildren(QAbstractSlider)
        assert [c for c in controls if c.isVisible() and not c.toolTip()] == []
    finally:
        page.cancel_tracking()
