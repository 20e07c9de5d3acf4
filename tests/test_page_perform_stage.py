"""Perform page on stage (issues 13-16): every control has a tooltip; out-of-date models are a
banner and a question the first time Play is pressed; the caption names the character after a
switch; the camera choice lists the cameras that open (a fake camera seam: a video read as a
live device) and none is one clear line; a MIDI note fires its trigger (a fake MIDI port) and
is in the take; a take recorded from a video file keeps its sound."""
from __future__ import annotations

import shutil

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import (QAbstractButton, QAbstractSlider, QAbstractSpinBox, QComboBox,
                               QLineEdit, QTabBar, QWidget)

from app.pages import Page
from app.pages.perform import PerformPage
from app.window import MainWindow
from model.cameras import NO_CAMERA, list_cameras
from model.project import Project
from model.settings import AppSettings
from model.takes import list_takes, load_take
from tests.test_page_perform import (RECORDED_FRAMES, DiscardOnClose, ExportTo, choose,  # noqa: F401
                                     demo_project_path, page_of, play_fast)

pytestmark = pytest.mark.gui


class FakePort:
    """mido.open_input's stand-in: keeps the callback, the test sends notes through it."""
    opened: list["FakePort"] = []

    def __init__(self, name, callback):
        self.name, self.callback, self.closed = name, callback, False
        FakePort.opened.append(self)

    def close(self):
        self.closed = True


class Answers(ExportTo):
    def __init__(self, folder, stale_answers=()):
        super().__init__(folder)
        self.stale_answers = list(stale_answers)
        self.stale_asked = []

    def confirm_stale(self, parent, stale):
        self.stale_asked.append(dict(stale))
        return self.stale_answers.pop(0)


def demo_video():
    from model.demo import DemoPaths, demo_folder, ensure_demo
    paths = DemoPaths.in_folder(demo_folder())
    return ensure_demo().performance_video if not paths.performance_video.exists() \
        else paths.performance_video


def make_window(qtbot, demo_project_path, tmp_path, **page_args):
    shutil.copytree(demo_project_path, tmp_path / "demo.coart")
    dialogs = page_args.pop("dialogs", None) or Answers(tmp_path)
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=DiscardOnClose(),
                     page_factory=lambda key: PerformPage(dialogs=dialogs, **page_args)
                     if key == "perform" else Page())
    qtbot.addWidget(win)
    win.resize(1280, 800)
    win.show()
    win.set_project(Project.open(tmp_path / "demo.coart"))
    win.show_page("perform")
    return win


@pytest.fixture()
def window(qtbot, demo_project_path, tmp_path):
    FakePort.opened.clear()
    win = make_window(qtbot, demo_project_path, tmp_path, midi_opener=FakePort,
                      cameras=lambda: [("Camera 0", str(demo_video()))])
    yield win
    win.pages["perform"].stop()


CONTROLS = (QAbstractButton, QAbstractSlider, QComboBox, QAbstractSpinBox, QLineEdit)


def test_every_visible_control_has_a_tooltip(qtbot, window):
    page = page_of(window)
    missing = set()
    for kind in ("demo", "file", "camera"):
        page.source_combo.setCurrentIndex(page.source_combo.findData(kind))
        for i in range(page.puppet_panel.count()):
            page.puppet_panel.setCurrentIndex(i)
            qtbot.wait(10)
            for w in (c for c in page.findChildren(QWidget) if isinstance(c, CONTROLS)):
                inner_of_spin = isinstance(w, QLineEdit) and isinstance(w.parent(), (QAbstractSpinBox, QComboBox))
                if w.isVisible() and not inner_of_spin and not w.toolTip() \
                        and not type(w).__name__.startswith("QScrollBar") \
                        and not isinstance(w.parent(), QTabBar):       # Qt's own tab arrows
                    missing.add(f"{type(w).__name__} {w.objectName() or w.text() if hasattr(w, 'text') else ''}")
    assert not missing, sorted(missing)
    assert "(Space)" in page.play_button.toolTip() and "(Ctrl+R)" in page.record_button.toolTip()


def test_space_plays_and_pauses(qtbot, window):
    page = page_of(window)
    page.set_speed(None)
    page.setFocus()
    qtbot.keyClick(page, Qt.Key.Key_Space)
    qtbot.waitUntil(lambda: page.frames_shown >= 3, timeout=15000)
    qtbot.keyClick(page, Qt.Key.Key_Space)
    assert page.live is not None and page.live.paused


def test_stale_models_are_a_banner_and_a_question_the_first_time_play_is_pressed(
        qtbot, demo_project_path, tmp_path):
    dialogs = Answers(tmp_path, stale_answers=[False, True])
    win = make_window(qtbot, demo_project_path, tmp_path, dialogs=dialogs)
    page = page_of(win)
    try:
        assert page.stale_banner.isHidden()
        win.project.stale_regions = lambda: {"CR3": "labels"}
        page.refresh()
        assert page.stale_banner.isVisible() and "CR3" in page.stale_banner.text()
        page.set_speed(None)
        qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)      # "no": not played
        assert dialogs.stale_asked == [{"CR3": "labels"}] and page.live is None
        assert not page.play_button.isChecked()
        qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)      # "yes": plays
        qtbot.waitUntil(lambda: page.frames_shown >= 2, timeout=15000)
        page.stop()
        qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)      # asked once
        qtbot.waitUntil(lambda: page.live is not None, timeout=5000)
        assert len(dialogs.stale_asked) == 2
    finally:
        page.stop()


def test_the_caption_names_the_character_after_switching_while_playing(qtbot, window):
    page = page_of(window)
    play_fast(qtbot, page, 3)
    assert page.character_pane.caption().startswith("actor")
    choose(page, "pip")
    qtbot.waitUntil(lambda: page.character_pane.caption().startswith("pip"), timeout=10000)


def test_camera_choice_lists_cameras_that_open_and_plays_live(qtbot, window):
    page = page_of(window)
    page.source_combo.setCurrentIndex(page.source_combo.findData("camera"))
    assert page.camera_combo.count() == 1 and page.camera_combo.currentText() == "Camera 0"
    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.frames_shown >= 5, timeout=20000)
    assert page.live.feed.camera and not page.live.feed.paced        # read as a live device
    assert page.last_result.led_status in ("tracked", "redetected")
    assert page.live.feed.analyzer.registrar.method == window.project.settings.get(
        "registration", "leds")


def test_no_camera_is_one_clear_line(qtbot, demo_project_path, tmp_path):
    win = make_window(qtbot, demo_project_path, tmp_path, cameras=lambda: [])
    page = page_of(win)
    errors = []
    page.error_raised.disconnect()
    page.error_raised.connect(lambda title, err: errors.append(str(err)))
    page.source_combo.setCurrentIndex(page.source_combo.findData("camera"))
    assert page.source_line.isVisible() and NO_CAMERA in page.source_line.text()
    qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
    assert errors == [NO_CAMERA] and page.live is None


def test_list_cameras_keeps_only_the_ones_that_open():
    assert list_cameras([0, 1, 2], opens=lambda i: i == 1) == [("Camera 1", 1)]
    assert list_cameras([], opens=lambda i: True) == []


def test_a_midi_note_fires_its_trigger_and_is_recorded_in_the_take(qtbot, window):
    import mido
    page = page_of(window)
    panel = page.puppet_panel
    panel.setCurrentWidget(panel.triggers_tab)
    panel.trigger_key.setText("midi:60")
    panel.trigger_region.setCurrentIndex(panel.trigger_region.findData("CR3"))
    panel.trigger_muscle.setCurrentIndex(panel.trigger_muscle.findData("palpebral_left"))
    panel.add_trigger_button.click()
    play_fast(qtbot, page, 3)
    (port,) = FakePort.opened
    assert page.midi is not None and "listening" in panel.midi_label.text()
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    port.callback(mido.Message("note_on", note=60, velocity=90))
    qtbot.waitUntil(lambda: page.last_result is not None and page.last_result.state[6] == 1.0,
                    timeout=10000)
    assert page.pressed_triggers == {"MIDI:60"}
    start = page.live.processed
    qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
    port.callback(mido.Message("note_on", note=60, velocity=0))        # = note off
    qtbot.waitUntil(lambda: page.last_result.state[6] < 1.0
                    or page.last_result.region_levels[3][0] != 6, timeout=10000)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=10000)
    page.stop()
    assert port.closed and page.midi is None
    take = load_take(window.project, list_takes(window.project)[0].id)
    assert take.trigger_keys == ("MIDI:60",)
    forced = take.states[:, 6] == 1.0
    assert forced.sum() >= RECORDED_FRAMES and (~forced).any()
    np.testing.assert_array_equal(take.triggers[:, 0] == 1, forced)


def test_no_midi_device_is_one_clear_line_on_the_triggers_tab(qtbot, demo_project_path, tmp_path):
    from model.midi_input import MidiTriggerInput, MidiUnavailable
    with pytest.raises(MidiUnavailable) as err:
        MidiTriggerInput(lambda k, p: None, names=lambda: []).open()
    assert str(err.value) == "MIDI: no input device found"
    win = make_window(qtbot, demo_project_path, tmp_path)
    line = page_of(win).puppet_panel.midi_label.text()
    assert line.startswith("MIDI:") and "\n" not in line


def test_a_take_recorded_from_a_video_file_keeps_its_sound_in_sync(qtbot, window, tmp_path):
    """The demo performance with a tone from source frame 60 on: the take (recorded from an
    earlier frame) and its mp4 export have the tone from the take frame that showed source
    frame 60, ±1 frame."""
    import av
    from model.frames import open_source
    from model.video_av import write_video_av
    from tests.test_video_av import _source_with_tone, _tone_onset
    tone = tmp_path / "tone.mp4"
    _source_with_tone(tone, n_frames=150, flash=60)
    source = open_source(demo_video())
    frames = [source.read(i) for i in range(150)]
    source.close()
    with_sound = tmp_path / "performance_with_sound.mp4"
    write_video_av(with_sound, frames, 30.0, audio_source=tone)
    page = page_of(window)
    page.dialogs.open_video = lambda parent: with_sound
    page.source_combo.setCurrentIndex(page.source_combo.findData("file"))
    page.choose_video()
    play_fast(qtbot, page, 3)
    recorded = []
    stop_recording = page.live.stop_recording
    page.live.stop_recording = lambda: recorded.append(stop_recording()) or recorded[-1]
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.last_result.index >= 80, timeout=30000)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=20000)
    page.stop()
    (info,) = list_takes(window.project)
    assert info.has_audio
    take = load_take(window.project, info.id)
    assert abs(len(take.audio) / take.audio_rate - len(take) / take.fps) < 1e-3
    times = recorded[0].times
    assert times[0] < 60 / 30.0 < times[-1]
    shown_at = next(k for k, t in enumerate(times) if t >= 60 / 30.0 - 1e-9) / take.fps
    onset = np.nonzero(np.abs(take.audio[:, 0]) > 3000)[0][0] / take.audio_rate
    assert abs(onset - shown_at) <= 1 / take.fps
    worker = page.export_selected("mp4")
    with qtbot.waitSignal(worker.signals.finished, timeout=60000):
        pass
    out = next(tmp_path.glob("take_1_*.mp4"))
    with av.open(str(out)) as c:
        assert c.streams.audio
    assert abs(_tone_onset(out) - shown_at) <= 1 / take.fps


def test_a_markerless_project_performs_live_from_a_camera(qtbot, tmp_path):
    """Live from a camera uses the project's registration: a glasses-free face through
    `coart new --registration markerless` and `train`, played from a (fake) camera."""
    from model.markerless import MarkerlessRegistrar
    from tests.bench_realface import coart
    from tests.realface import FaceRig, calibration, performance, write_bench_files
    rig = FaceRig(glasses=False)
    files = write_bench_files(tmp_path, rig, calibration(rig, seed=0, reps=2),
                              performance(rig, seed=1, n_frames=90))
    project = tmp_path / "face.coart"
    coart("new", project, "--video", files["TRAIN.mp4"], "--labels", files["labels.json"],
          "--regions", files["regions.json"], "--registration", "markerless")
    coart("train", project)
    win = MainWindow(AppSettings(autosave_interval_s=0), dialogs=DiscardOnClose(),
                     page_factory=lambda key: PerformPage(
                         dialogs=Answers(tmp_path),
                         cameras=lambda: [("Camera 0", str(files["PERF.mp4"]))])
                     if key == "perform" else Page())
    qtbot.addWidget(win)
    win.show()
    win.set_project(Project.open(project))
    win.show_page("perform")
    page = page_of(win)
    try:
        page.source_combo.setCurrentIndex(page.source_combo.findData("camera"))
        # a project without a character of its own plays a bundled one, loaded in a worker
        qtbot.waitUntil(lambda: page._current_character() is not None, timeout=20000)
        seen = []
        original = page.show_result
        page.show_result = lambda result: (seen.append(result.led_status), original(result))
        qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
        feed = page.live.feed
        # the stand-in camera (a video read as fast as it decodes) runs out after a while
        qtbot.waitUntil(lambda: len(seen) >= 3, timeout=60000)
        assert feed.camera and isinstance(feed.analyzer.registrar, MarkerlessRegistrar)
        assert "lost" not in seen[1:], seen
    finally:
        page.stop()


def test_a_take_from_a_camera_records_the_chosen_microphone(qtbot, demo_project_path, tmp_path):
    """The microphone seam: lavfi's tone generator paced in real time stands in for a sound
    device, as a video read live stands in for the camera."""
    tone = "sine=frequency=1000:sample_rate=48000,arealtime"
    win = make_window(qtbot, demo_project_path, tmp_path,
                      cameras=lambda: [("Camera 0", str(demo_video()))],
                      microphones=lambda: [("Tone", tone, "lavfi")])
    page = page_of(win)
    try:
        page.source_combo.setCurrentIndex(page.source_combo.findData("camera"))
        assert page.microphone_combo.currentText() == "Tone" and page.source_line.isHidden()
        qtbot.mouseClick(page.play_button, Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: page.frames_shown >= 3, timeout=20000)
        qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
        assert page.microphone is not None
        start = page.live.processed
        qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
        qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
        qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=20000)
    finally:
        page.stop()
    (info,) = list_takes(win.project)
    take = load_take(win.project, info.id)
    assert info.has_audio and take.audio_rate == 48000
    assert abs(len(take.audio) / take.audio_rate - len(take) / take.fps) < 1e-3
    assert np.abs(take.audio[len(take.audio) // 2:]).max() > 3000     # the tone, not silence


def test_no_sound_device_is_one_clear_line(qtbot, demo_project_path, tmp_path):
    win = make_window(qtbot, demo_project_path, tmp_path,
                      cameras=lambda: [("Camera 0", str(demo_video()))], microphones=lambda: [])
    page = page_of(win)
    page.source_combo.setCurrentIndex(page.source_combo.findData("camera"))
    assert page.source_line.isVisible()
    assert page.source_line.text().startswith("No sound input device found")
    assert "\n" not in page.source_line.text()


def test_head_motion_is_recorded_in_the_take_and_replays_identically(qtbot, window):
    from model.compositor import Compositor, feather_of
    from model.head_motion import apply_to_image
    page = page_of(window)
    panel = page.puppet_panel
    panel.setCurrentWidget(panel.behaviours_tab)
    for axis in ("roll", "scale", "x", "y"):
        panel.head_dead_zone[axis].setValue(0.0)
        panel.head_gain[axis].setValue(3.0)
    panel.head_check.setChecked(True)
    panel.head_gain["x"].editingFinished.emit()
    assert window.project.settings["puppet"]["head"]["enabled"]
    play_fast(qtbot, page, 5)
    record_take(qtbot, page)
    page.stop()
    take = load_take(window.project, list_takes(window.project)[0].id)
    assert take.head is not None and np.abs(take.head).max() > 0    # the demo's head sways

    character = page._current_character()
    compositor = Compositor(character, feather_of(window.project))
    shown = []
    original = page.show_result
    page.show_result = lambda result: (shown.append(result), original(result))
    page.set_speed(None)
    page.takes_list.setCurrentRow(0)
    qtbot.mouseClick(page.replay_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.replaying is not None, timeout=5000)
    qtbot.waitUntil(lambda: page.live is None, timeout=10000)
    assert shown
    for result in shown:
        expected = apply_to_image(compositor.composite(take.states[result.index]),
                                  take.head_at(result.index))
        np.testing.assert_array_equal(result.composite, expected)


def record_take(qtbot, page):
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    start = page.live.processed
    qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=20000)


def test_the_export_dialog_offers_size_fps_and_background(qtbot):
    from app.pages.perform_export import ExportOptionsDialog
    from model.take_export import ExportOptions
    dialog = ExportOptionsDialog(None, "mp4", ExportOptions("", 30.0, "#ffffff"), (640, 700))
    qtbot.addWidget(dialog)
    assert dialog.background_combo.findData("transparent") < 0     # mp4 has no alpha
    qtbot.keyClicks(dialog.size_edit, "320x240")
    dialog.fps_spin.setValue(15.0)
    dialog.background_combo.setCurrentIndex(dialog.background_combo.findData("#00ff00"))
    assert dialog.options() == ExportOptions("320x240", 15.0, "#00ff00")
    dialog.background_combo.setEditText("greenish")
    dialog._accept_if_valid()
    assert dialog.result() != dialog.DialogCode.Accepted
    assert "--background" in dialog.problem.text() and "\n" not in dialog.problem.text()
    dialog.background_combo.setEditText("#123456")
    dialog._accept_if_valid()
    assert dialog.result() == dialog.DialogCode.Accepted
    assert dialog.options().parsed()[2].colour == (0x12, 0x34, 0x56)
    movie = ExportOptionsDialog(None, "mov", ExportOptions(), (640, 700))
    qtbot.addWidget(movie)
    assert movie.background_combo.findData("transparent") >= 0
