"""Perform page on the demo project, driven as a performer would: play the demo performance,
switch the character while it plays, record a take, replay it with another character, export
it, delete it — undo/redo restore exactly; the live thread drops, never queues."""
from __future__ import annotations

import json
import shutil
import time

import cv2
import numpy as np
import pytest
from PIL import Image
from PySide6.QtCore import Qt

from app.pages import Page
from app.pages.character_commands import library_for
from app.pages.perform import LiveThread, PerformDialogs, PerformPage
from app.window import Dialogs, MainWindow
from model.analysis import read_states_csv
from model.character import BUNDLED_DIR, load_character
from model.compositor import Compositor
from model.demo_project import ensure_demo_project
from model.project import Project
from model.settings import AppSettings
from model.takes import list_takes, load_take

pytestmark = pytest.mark.gui
RECORDED_FRAMES = 12


class ExportTo(PerformDialogs):
    """Exports into `folder`; the options dialog answers with `options` (None: as offered)."""

    def __init__(self, folder, options=None):
        self.folder = folder
        self.options = options
        self.offered = []

    def export_path(self, parent, kind, suggested):
        return self.folder / (suggested if kind == "png" else f"{suggested}.{kind}")

    def export_options(self, parent, kind, options, character_size):
        self.offered.append((kind, options, character_size))
        return self.options or options

    def confirm_stale(self, parent, stale):
        raise AssertionError(f"unexpected stale-model question: {stale}")


class DiscardOnClose(Dialogs):
    def ask_save_changes(self, parent, name):
        return "discard"

    def show_error(self, parent, title, message):
        raise AssertionError(f"unexpected error box: {title}: {message}")


@pytest.fixture(scope="session")
def demo_project_path():
    """Built once per test session into the session's cache folder (tests/conftest.py)."""
    return ensure_demo_project()


@pytest.fixture()
def window(qtbot, demo_project_path, tmp_path):
    shutil.copytree(demo_project_path, tmp_path / "demo.coart")
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=DiscardOnClose(),
                     page_factory=lambda key: PerformPage(dialogs=ExportTo(tmp_path))
                     if key == "perform" else Page())
    qtbot.addWidget(win)
    win.resize(1300, 800)
    win.show()
    win.set_project(Project.open(tmp_path / "demo.coart"))
    win.show_page("perform")
    yield win
    win.pages["perform"].stop()


def page_of(window) -> PerformPage:
    return window.pages["perform"]


def choose(page: PerformPage, text: str) -> None:
    index = page.character_combo.findText(text)
    assert index >= 0, f"{text!r} not offered"
    page.character_combo.setCurrentIndex(index)
    page.character_combo.activated.emit(index)


def play_fast(qtbot, page: PerformPage, frames: int) -> None:
    page.set_speed(None)
    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.frames_shown >= frames, timeout=15000)


def test_playing_the_demo_performance_updates_bars_and_composite(qtbot, window):
    page = page_of(window)
    assert page.character_combo.currentText() == "actor"
    actor = library_for(window.project).get("actor")
    play_fast(qtbot, page, 20)
    assert page.play_button.text().endswith("Pause")
    result = page.last_result
    assert result.led_status in ("tracked", "redetected")
    bars = page.bars.bars()
    assert set(bars) == set(window.project.template.names())
    active = [b for b in bars.values() if b.muscle >= 0]
    assert active, "the demo performance moves some CR"
    for name, bar in bars.items():
        assert bar.intensity == pytest.approx(float(result.state[bar.muscle]) if bar.muscle >= 0 else 0)
    shown = page.character_pane.image()
    assert shown.shape == actor.neutral.shape
    assert (shown != actor.neutral).any(), "an active CR shows a sample"
    assert page.input_view.imageItem.image is not None and page.normalised_pane.image() is not None
    assert page.led_overlay.leds() is not None

    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)          # pause
    assert page.play_button.text().endswith("Play")
    qtbot.wait(150)
    paused_at = page.live.processed
    qtbot.wait(200)
    assert page.live.processed == paused_at


def test_switching_the_character_while_it_plays(qtbot, window):
    page = page_of(window)
    play_fast(qtbot, page, 5)
    choose(page, "pip")
    pip = load_character(BUNDLED_DIR / "pip")
    qtbot.waitUntil(lambda: page.character_pane.image().shape == pip.neutral.shape, timeout=5000)
    assert page.live is not None


def record(qtbot, page: PerformPage) -> None:
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    start = page.live.processed
    qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=10000)


def test_record_then_replay_with_another_character(qtbot, window):
    page = page_of(window)
    project = window.project
    play_fast(qtbot, page, 5)
    record(qtbot, page)
    page.stop()
    (info,) = list_takes(project)
    take = load_take(project, info.id)
    assert len(take) >= RECORDED_FRAMES and take.frames.shape[1:] == (240, 320)
    assert take.states.any()
    window.undo_stack.undo()
    assert page.takes_list.count() == 0 and list_takes(project) == []
    window.undo_stack.redo()
    assert [t.id for t in list_takes(project)] == [info.id]

    shown = []
    original = page.show_result
    page.show_result = lambda result: (shown.append(result), original(result))
    choose(page, "pip")
    qtbot.waitUntil(lambda: page.character_pane.caption() == "pip — press Play", timeout=5000)
    page.set_speed(None)
    page.takes_list.setCurrentRow(0)
    qtbot.mouseClick(page.replay_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.replaying == info.id, timeout=5000)
    qtbot.waitUntil(lambda: page.live is None, timeout=10000)        # the take ran out
    assert shown
    actor = Compositor(library_for(project).get("actor"))
    for result in shown:
        np.testing.assert_array_equal(result.state, take.states[result.index])
        np.testing.assert_array_equal(result.frame, take.frames[result.index])
        assert result.composite.shape != actor.composite(result.state).shape  # pip, not actor
    pip = Compositor(load_character(BUNDLED_DIR / "pip"))
    last = shown[-1]
    np.testing.assert_array_equal(last.composite, pip.composite(last.state))


def test_export_writes_every_kind_and_delete_is_undoable(qtbot, window, tmp_path):
    page = page_of(window)
    project = window.project
    play_fast(qtbot, page, 5)
    record(qtbot, page)
    page.stop()
    (info,) = list_takes(project)
    n = info.frames
    for kind in ("mp4", "png", "gif", "csv", "json"):
        worker = page.export_selected(kind)
        with qtbot.waitSignal(worker.signals.finished, timeout=20000):
            pass
    stem = "take_1_actor"
    video = cv2.VideoCapture(str(tmp_path / f"{stem}.mp4"))
    assert int(video.get(cv2.CAP_PROP_FRAME_COUNT)) == n
    video.release()
    pngs = sorted((tmp_path / stem).glob("*.png"))
    assert len(pngs) == n and Image.open(pngs[0]).mode == "RGBA"
    gif = Image.open(tmp_path / f"{stem}.gif")
    durations = []
    for i in range(gif.n_frames):  # Pillow merges identical frames, adding their durations
        gif.seek(i)
        durations.append(gif.info["duration"])
    assert sum(durations) == pytest.approx(n * 1000 / info.fps, abs=10 * n)   # GIF: 10 ms units
    frames, states = read_states_csv(tmp_path / f"{stem}.csv")
    np.testing.assert_allclose(states, load_take(project, info.id).states, atol=1e-4)
    assert len(json.loads((tmp_path / f"{stem}.json").read_text())["frames"]) == n

    qtbot.mouseClick(page.delete_button, Qt.MouseButton.LeftButton)
    assert page.takes_list.count() == 0
    window.undo_stack.undo()
    assert page.takes_list.count() == 1 and list_takes(project)[0] == info


class SlowFeed:
    """A paced feed whose analysis takes two frame times (for the drop test)."""

    paced = True
    fps = 100.0

    def open(self):
        pass

    def frames(self):
        for i in range(40):
            yield i, np.full((24, 32), i, np.uint8)

    def process(self, index, img, levels):
        time.sleep(0.02)
        return np.zeros(16, np.float32), [], None, "tracked", None

    def close(self):
        pass


def test_live_thread_skips_late_frames_and_never_queues_results(qtbot):
    pip = load_character(BUNDLED_DIR / "pip")
    live = LiveThread(SlowFeed(), pip, speed=1.0)
    signals = []
    live.resultReady.connect(lambda: signals.append(live.take_result()))
    with qtbot.waitSignal(live.ended, timeout=10000):
        live.start()
        time.sleep(0.3)                 # the GUI is busy: results pile up in the thread...
        assert live.processed >= 5
    live.wait()
    # ...but only one notification was waiting; the rest were replaced, not queued
    assert live.skipped > 10 and live.processed + live.skipped == 40
    assert len(signals) < live.processed
    assert signals[0] is not None and signals[0].index >= 4      # the newest, not the first


def test_needs_names_untrained_regions(window):
    page = page_of(window)
    assert page.needs() is None
    del window.project.models["CR3"]
    assert page.needs() == "1 CR untrained"


def test_output_window_shows_only_the_character(qtbot, window):
    page = page_of(window)
    play_fast(qtbot, page, 3)
    qtbot.mouseClick(page.output_button, Qt.MouseButton.LeftButton)
    assert page.output_window.isVisible()
    # One display: the output opens as a window, not full screen over the studio.
    assert len(page.output_window.available_screens()) > 1 or not page.output_window.isFullScreen()
    start = page.frames_shown
    qtbot.waitUntil(lambda: page.frames_shown > start + 2, timeout=5000)
    np.testing.assert_array_equal(page.output_window.pane.image(), page.character_pane.image())
    qtbot.mouseClick(page.output_button, Qt.MouseButton.LeftButton)
    assert not page.output_window.isVisible()


def test_camera_path_keeps_only_the_newest_frame(qtbot, demo_project_path):
    """A camera (driven by a video file, as frames.CameraSource allows) goes through the
    grabber thread: the analysis takes the newest frame, frames arriving meanwhile drop."""
    from app.pages.perform import AnalysisFeed
    from model.demo import ensure_demo
    from model.frames import CameraSource
    project = Project.open(demo_project_path)
    camera = CameraSource(str(ensure_demo().performance_video))
    live = LiveThread(AnalysisFeed(project, camera), library_for(project).get("actor"), 1.0)
    seen = []
    live.resultReady.connect(lambda: seen.append(live.take_result()))
    with qtbot.waitSignal(live.ended, timeout=20000):
        live.start()
    live.wait()
    assert not live.feed.paced and seen and live.processed > 0
    assert live.processed < 600       # the grabber outruns the analysis: the rest dropped
    assert all(r.led_status != "lost" for r in seen if r is not None)


class RecordErrors(DiscardOnClose):
    def __init__(self):
        self.errors = []

    def show_error(self, parent, title, message):
        self.errors.append((title, message))


def test_export_to_a_refused_target_is_one_message_in_a_dialog(qtbot, demo_project_path, tmp_path):
    """The model's output check (model.outputs) reaches the studio as its one-line message."""
    shutil.copytree(demo_project_path, tmp_path / "demo.coart")
    real = tmp_path / "real.csv"
    real.write_text("keep")
    dialogs = RecordErrors()

    class ToSymlink(ExportTo):
        def export_path(self, parent, kind, suggested):
            link = tmp_path / f"link.{kind}"
            if not link.is_symlink():
                link.symlink_to(real)
            return link

    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=dialogs,
                     page_factory=lambda key: PerformPage(dialogs=ToSymlink(tmp_path))
                     if key == "perform" else Page())
    qtbot.addWidget(win)
    win.show()
    win.set_project(Project.open(tmp_path / "demo.coart"))
    win.show_page("perform")
    page = page_of(win)
    try:
        play_fast(qtbot, page, 5)
        record(qtbot, page)
        page.stop()
        # A refused target fails at once, possibly before a wait on the worker's signal could
        # connect: wait for the message instead.
        for n, kind in enumerate(("csv", "gif"), start=1):
            page.export_selected(kind)
            qtbot.waitUntil(lambda: len(dialogs.errors) == n, timeout=20000)
        for _title, message in dialogs.errors:
            assert "symbolic link" in message and "\n" not in message.strip()
        assert real.read_text() == "keep"
    finally:
        page.stop()


def test_a_mostly_empty_character_is_announced_before_it_plays_as_a_blank_face(qtbot, window):
    from model.character import Character
    page = page_of(window)
    drawn = page.character_key
    blank = Character.new("sketch", window.project.template,
                          np.zeros((240, 320, 4), np.uint8))
    window.project.add_character(blank)
    page.select_character("project:sketch")
    assert not page.empty_banner.isHidden()
    assert "sketch has 0 of" in page.empty_banner.text() and "CR1" in page.empty_banner.text()
    page.select_character(drawn)                    # the demo's drawn character: no warning
    assert page.empty_banner.isHidden()
