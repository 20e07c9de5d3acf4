"""Perform page, the puppet controls (issue 16): smoothing sliders with their latency, trigger
keys (qtbot keys) that force a CR while playing and are in the recorded take, the take replays
identically, response curves (edit, fit from calibration), behaviours, confidence on the bars;
every edit one undo step. Screenshots under the test's tmp folder (see PUPPET_SHOTS)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt

from model.puppet import check_puppet_settings
from model.response import ResponseCurve
from model.takes import list_takes, load_take
from tests.test_page_perform import (RECORDED_FRAMES, demo_project_path, page_of,  # noqa: F401
                                     play_fast, window)

pytestmark = pytest.mark.gui
SHOTS = os.environ.get("PUPPET_SHOTS")     # a folder: keep the screenshots there


def puppet_of(window) -> dict:
    """The project's puppet setting with its defaults filled in (it is stored as written)."""
    return check_puppet_settings(window.project.settings["puppet"])


def shoot(widget, tmp_path, name: str) -> Path:
    folder = Path(SHOTS) if SHOTS else tmp_path
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / name
    assert widget.grab().save(str(out))
    return out


def test_smoothing_slider_sets_the_project_and_shows_its_latency(qtbot, window, tmp_path):
    page = page_of(window)
    panel = page.puppet_panel
    slider = panel.sliders["CR5"]
    assert panel.latency_labels["CR5"].text() == "off"
    slider.setValue(50)
    slider.sliderReleased.emit()
    assert puppet_of(window)["smoothing"] == {"CR5": 0.5}
    assert panel.latency_labels["CR5"].text().endswith("ms") and "+" in panel.latency_labels["CR5"].text()
    window.undo_stack.undo()
    assert puppet_of(window)["smoothing"] == {}
    assert slider.value() == 0 and panel.latency_labels["CR5"].text() == "off"
    window.undo_stack.redo()
    assert slider.value() == 50
    panel.setCurrentWidget(panel.smoothing_tab)
    shoot(page, tmp_path, "perform_smoothing.png")


def test_trigger_key_forces_the_cr_and_the_take_replays_identically(qtbot, window, tmp_path):
    page = page_of(window)
    panel = page.puppet_panel
    panel.setCurrentWidget(panel.triggers_tab)
    panel.trigger_key.setText("b")
    panel.trigger_region.setCurrentIndex(panel.trigger_region.findData("CR3"))
    panel.trigger_muscle.setCurrentIndex(panel.trigger_muscle.findData("palpebral_left"))
    panel.trigger_mode.setCurrentText("hold")
    panel.add_trigger_button.click()
    assert puppet_of(window)["triggers"] == [
        {"key": "B", "region": "CR3", "muscle": "palpebral_left", "intensity": 1.0, "mode": "hold"}]
    assert panel.trigger_list.count() == 1
    shoot(page, tmp_path, "perform_triggers.png")

    play_fast(qtbot, page, 5)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    page.setFocus()
    qtbot.keyPress(page, Qt.Key.Key_B)
    assert page.pressed_triggers == {"B"}
    qtbot.waitUntil(lambda: page.last_result is not None and page.last_result.state[6] == 1.0,
                    timeout=10000)
    assert page.bars.bars()["CR3"].muscle == 6
    assert panel.midi_label.text().startswith("MIDI:")
    qtbot.wait(300)                                  # the readout names the held trigger
    shoot(page, tmp_path, "perform_trigger_held.png")
    start = page.live.processed
    qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
    qtbot.keyRelease(page, Qt.Key.Key_B)
    qtbot.waitUntil(lambda: page.last_result.state[6] < 1.0 or page.last_result.region_levels[3][0] != 6,
                    timeout=10000)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=10000)
    page.stop()
    (info,) = list_takes(window.project)
    take = load_take(window.project, info.id)
    forced = take.states[:, 6] == 1.0
    assert forced.sum() >= RECORDED_FRAMES         # the held key is in the take
    assert (~forced).any()                          # ... and its release too
    assert take.trigger_keys == ("B",)
    np.testing.assert_array_equal(take.triggers[:, 0] == 1, forced)   # the key, frame by frame

    shown = replay_first_take(qtbot, page, info.id)
    for result in shown:
        np.testing.assert_array_equal(result.state, take.states[result.index])
        assert result.triggers == take.triggers_at(result.index)       # replayed
    assert any(result.triggers == ("B",) for result in shown)


def test_curves_edit_and_fit_from_calibration_are_undoable(qtbot, window, tmp_path):
    page = page_of(window)
    panel = page.puppet_panel
    panel.setCurrentWidget(panel.curves_tab)
    panel.curve_muscle.setCurrentIndex(panel.curve_muscle.findText("zygomatic_left"))
    panel.add_point_button.click()
    assert puppet_of(window)["curves"]["zygomatic_left"] == [[0, 0], [0.5, 0.5], [1, 1]]
    panel.curve_editor.move_point(1, 0.4, 0.8)
    points = puppet_of(window)["curves"]["zygomatic_left"]
    assert points[1] == [0.4, 0.8]
    panel.curve_editor.move_point(1, 0.4, 1.7)             # clamped: never above the next
    assert puppet_of(window)["curves"]["zygomatic_left"][1][1] == 1.0
    window.undo_stack.undo()
    assert puppet_of(window)["curves"]["zygomatic_left"][1] == [0.4, 0.8]
    assert panel.curve_editor.points()[1] == [0.4, 0.8]
    assert panel.fit_button.isEnabled()
    panel.fit_button.click()
    fitted = puppet_of(window)["curves"]["zygomatic_left"]
    assert len(fitted) == 5 and fitted[0] == [0.0, 0.0] and fitted[-1] == [1.0, 1.0]
    ResponseCurve(fitted)
    play_fast(qtbot, page, 10)                               # the live marker follows
    qtbot.waitUntil(lambda: len(panel.curve_editor.live.data) == 1, timeout=5000)
    shoot(page, tmp_path, "perform_curves.png")
    page.stop()


def test_bars_show_confidence_and_behaviours_are_settings(qtbot, window, tmp_path):
    page = page_of(window)
    play_fast(qtbot, page, 10)
    confidences = page.bars.confidences()
    assert set(confidences) == set(window.project.template.names())
    assert all(c is not None and 0.0 <= c <= 1.0 for c in confidences.values())
    assert max(confidences.values()) > 0.5
    shoot(page, tmp_path, "perform_confidence.png")
    page.stop()
    panel = page.puppet_panel
    panel.blink_check.setChecked(True)
    assert puppet_of(window)["auto_blink"]["enabled"] is True
    panel.idle_check.setChecked(True)
    assert puppet_of(window)["idle"] == {"enabled": True}
    panel.head_gain["roll"].setValue(0.5)
    panel.head_check.setChecked(True)
    assert puppet_of(window)["head"]["enabled"] is True
    assert puppet_of(window)["head"]["gain"]["roll"] == 0.5
    shown = []
    original = page.show_result
    page.show_result = lambda result: (shown.append(result), original(result))
    play_fast(qtbot, page, 15)           # the chain moves the character with the head
    page.stop()
    page.show_result = original
    from app.pages.character_commands import library_for
    from model.compositor import Compositor
    still = Compositor(library_for(window.project).get("actor"))
    assert any((r.composite != still.composite(r.state)).any() for r in shown[5:])
    for _ in range(3):
        window.undo_stack.undo()
    assert puppet_of(window)["auto_blink"]["enabled"] is False
    assert not panel.blink_check.isChecked() and not panel.head_check.isChecked()


def test_a_swap_trigger_shows_the_characters_swap_set_live_and_in_the_replay(qtbot, window, tmp_path):
    """Swap sets (issue 16 §1): the performing character gets a magenta "surprised" set for
    CR3; B forces CR3's blink (hold), S latches the set: while S is on the composite shows the
    set's sample in CR3, and the take's replay shows it in the same frames."""
    from model.behaviours import Trigger
    from app.pages.character_commands import library_for
    page = page_of(window)
    actor = library_for(window.project).get("actor")
    actor.add_swap_set("surprised", ["CR3"])
    x, y, w, h = actor.rects["CR3"]
    magenta = np.zeros((h, w, 4), np.uint8)
    magenta[...] = (255, 0, 255, 255)
    for region, muscle, level in actor.states("CR3"):
        actor.set_swap_sample("surprised", region, muscle, level, magenta)
    page.refresh()
    panel = page.puppet_panel
    panel.setCurrentIndex(panel.indexOf(panel.trigger_list.parentWidget()))
    assert panel.trigger_swap.findData("surprised") >= 0
    panel.trigger_key.setText("b")
    panel.trigger_region.setCurrentIndex(panel.trigger_region.findData("CR3"))
    panel.trigger_muscle.setCurrentIndex(panel.trigger_muscle.findData("palpebral_left"))
    panel.trigger_mode.setCurrentText("hold")
    panel.add_trigger_button.click()
    panel.trigger_key.setText("s")
    panel.trigger_swap.setCurrentIndex(panel.trigger_swap.findData("surprised"))
    assert panel.trigger_region.currentData() == "" and not panel.trigger_muscle.isEnabled()
    panel.trigger_mode.setCurrentText("latch")
    panel.add_trigger_button.click()
    triggers = [Trigger.from_dict(t) for t in puppet_of(window)["triggers"]]
    assert triggers[1] == Trigger("S", "", -1, 0.0, "latch", swap="surprised")
    assert panel.trigger_list.item(1).text() == "S → swap set surprised on its CRs (latch)"
    window.undo_stack.undo()
    assert len(puppet_of(window)["triggers"]) == 1
    window.undo_stack.redo()
    shoot(page, tmp_path, "perform_swap_trigger.png")

    def centre(result):
        return tuple(result.composite[y + h // 2, x + w // 2, :3].tolist())

    play_fast(qtbot, page, 5)
    page.setFocus()
    qtbot.keyPress(page, Qt.Key.Key_B)
    qtbot.waitUntil(lambda: page.last_result.state[6] == 1.0, timeout=10000)
    assert centre(page.last_result) != (255, 0, 255)          # the base sample
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    page.setFocus()
    qtbot.keyPress(page, Qt.Key.Key_S)
    qtbot.keyRelease(page, Qt.Key.Key_S)
    qtbot.waitUntil(lambda: centre(page.last_result) == (255, 0, 255), timeout=10000)
    assert page.last_result.triggers == ("B", "S")
    qtbot.wait(200)
    shoot(page, tmp_path, "perform_swap_live.png")
    start = page.live.processed
    qtbot.waitUntil(lambda: page.live.processed >= start + RECORDED_FRAMES, timeout=10000)
    qtbot.keyPress(page, Qt.Key.Key_S)                        # latched off again
    qtbot.keyRelease(page, Qt.Key.Key_S)
    qtbot.waitUntil(lambda: page.last_result.triggers == ("B",), timeout=10000)
    assert centre(page.last_result) != (255, 0, 255)
    qtbot.mouseClick(page.record_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.takes_list.count() == 1, timeout=10000)
    qtbot.keyRelease(page, Qt.Key.Key_B)
    page.stop()
    (info,) = list_takes(window.project)
    take = load_take(window.project, info.id)
    swapped = np.array(["S" in take.triggers_at(i) for i in range(len(take))])
    assert swapped.sum() >= RECORDED_FRAMES and (~swapped).any()

    shown = replay_first_take(qtbot, page, info.id)
    for result in shown:
        assert (centre(result) == (255, 0, 255)) == bool(swapped[result.index]), result.index


def replay_first_take(qtbot, page, take_id) -> list:
    """Replay the first take by its button, as fast as possible; the results it showed."""
    shown = []
    original = page.show_result
    page.show_result = lambda result: (shown.append(result), original(result))
    page.set_speed(None)
    page.takes_list.setCurrentRow(0)
    qtbot.mouseClick(page.replay_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: page.replaying == take_id, timeout=5000)
    qtbot.waitUntil(lambda: page.live is None, timeout=10000)
    assert shown
    return shown
