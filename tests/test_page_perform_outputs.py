"""Perform page outputs for other tools: OSC out (VMC) sends the live face to a receiver on
127.0.0.1; a take exports as OpenFace action units."""
from __future__ import annotations

import json

import pytest

from app.pages.perform import EXPORTS
from model.openface import HEADER, read_openface_csv
from model.takes import list_takes
from model.vmc import ARKIT_BLENDSHAPES
from tests.test_page_perform import (choose, demo_project_path, page_of, play_fast,  # noqa: F401
                                     record, window)
from tests.test_vmc import Receiver

pytestmark = pytest.mark.gui


def test_osc_out_sends_the_live_face(qtbot, window):
    page = page_of(window)
    with Receiver() as rx:
        page.osc_host.setText("127.0.0.1")
        page.osc_port.setValue(rx.port)
        page.osc_check.setChecked(True)
        assert page.vmc_sender is not None and not page.osc_host.isEnabled()
        play_fast(qtbot, page, 10)
        qtbot.waitUntil(lambda: rx.applies >= 10, timeout=15000)
        page.osc_check.setChecked(False)
        assert page.vmc_sender is None and page.osc_host.isEnabled()
        page.stop()
        sent = rx.applies
        assert sent >= 10
        names = {n for n, _, _ in rx.values}
        assert names <= set(ARKIT_BLENDSHAPES) and len(names) == 52
        assert all(t == "float" and 0.0 <= v <= 1.0 for _, v, t in rx.values)


def test_osc_out_to_a_bad_host_is_one_message_and_unticks(qtbot, window):
    page = page_of(window)
    errors = []
    page.error_raised.disconnect()
    page.error_raised.connect(lambda title, err: errors.append((title, str(err))))
    page.osc_host.setText("no such host .invalid")
    page.osc_check.setChecked(True)
    assert errors and errors[0][0] == "OSC out" and "cannot send OSC" in errors[0][1]
    assert not page.osc_check.isChecked() and page.vmc_sender is None


def test_take_exports_as_openface(qtbot, window, tmp_path):
    assert "openface" in dict(EXPORTS)
    page = page_of(window)
    play_fast(qtbot, page, 5)
    record(qtbot, page)
    page.stop()
    (info,) = list_takes(window.project)
    worker = page.export_selected("openface")
    with qtbot.waitSignal(worker.signals.finished, timeout=20000):
        pass
    header, rows = read_openface_csv(tmp_path / "take_1_actor.openface")
    assert tuple(header) == HEADER and len(rows) == info.frames
    assert rows[:, 0].tolist() == list(range(1, info.frames + 1))
    assert ((rows[:, 3] >= 0) & (rows[:, 3] <= 1)).all()
    worker = page.export_selected("openface_json")
    with qtbot.waitSignal(worker.signals.finished, timeout=20000):
        pass
    lines = (tmp_path / "take_1_actor.openface_json").read_text().splitlines()
    assert len(lines) == info.frames and json.loads(lines[-1])["frame"] == info.frames


def test_output_window_shows_a_chroma_key_around_the_character(qtbot, window):
    from model.character import BUNDLED_DIR, load_character
    page = page_of(window)
    page.surround_combo.setCurrentIndex(page.surround_combo.findText("Green key"))
    page.output_button.setChecked(True)
    out = page.output_window
    pip = load_character(BUNDLED_DIR / "pip")
    out.set_image(pip.neutral)
    qtbot.waitExposed(out)
    shot = out.pane.grab().toImage()
    rect = out.pane.image_rect()
    corner = shot.pixelColor(int(rect.left()) + 2, int(rect.top()) + 2)   # pip's transparent corner
    centre = shot.pixelColor(int(rect.center().x()), int(rect.center().y()))
    assert (corner.red(), corner.green(), corner.blue()) == (0, 255, 0)
    assert centre.green() < 250 or centre.red() > 50                       # the face, not the key
    page.surround_combo.setCurrentIndex(page.surround_combo.findText("Checkerboard"))
    shot = out.pane.grab().toImage()
    corner = shot.pixelColor(int(rect.left()) + 2, int(rect.top()) + 2)
    assert (corner.red(), corner.green(), corner.blue()) != (0, 255, 0)
    page.output_button.setChecked(False)


def test_export_fills_the_surround_with_the_chosen_background(qtbot, window, tmp_path):
    import numpy as np
    from PIL import Image
    page = page_of(window)
    choose(page, "pip")
    qtbot.waitUntil(lambda: page._current_character() is not None
                    and page._current_character().name == "pip", timeout=10000)
    play_fast(qtbot, page, 5)
    record(qtbot, page)
    page.stop()
    from model.take_export import ExportOptions
    page.dialogs.options = ExportOptions(background="#00ff00")
    worker = page.export_selected("png")
    with qtbot.waitSignal(worker.signals.finished, timeout=20000):
        pass
    first = sorted((tmp_path / "take_1_pip").glob("*.png"))[0]
    assert tuple(np.asarray(Image.open(first))[0, 0]) == (0, 255, 0, 255)
    page.dialogs.options = ExportOptions(background="transparent")
    worker = page.export_selected("png")
    with qtbot.waitSignal(worker.signals.finished, timeout=20000):
        pass
    assert np.asarray(Image.open(first))[0, 0, 3] == 0
