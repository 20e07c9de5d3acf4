"""Train page, driven as a user would: train every CR in the background while the event loop
keeps answering (its stalls are measured in tests/bench_gui.py), read the cross-validation report, cancel, train one CR with another method,
undo and redo the models."""
from __future__ import annotations

import pytest
from PySide6.QtCore import QTimer, Qt

from app.pages.train import REPORTS_KEY, TrainPage
from tests.capture_train_helpers import window_on_page, SMILE_REGIONS, make_smile_project, smile_session

@pytest.fixture(scope="module")
def session():
    return smile_session()


@pytest.fixture
def window(qtbot, tmp_path, session):
    project = make_smile_project(tmp_path, *session)
    win = window_on_page(qtbot, project, "train", TrainPage)
    yield win
    page = win.pages["train"]
    if page.worker is not None:
        page.cancel_training()
        qtbot.waitUntil(lambda: page.worker is None, timeout=30000)


def cell(page, row, col):
    return page.table.item(row, col).text()


def test_train_all_in_background_stays_responsive_and_reports(qtbot, window):
    page, project, stack = window.pages["train"], window.project, window.undo_stack
    assert page.needs() == "2 CRs untrained"
    ticks = []
    timer = QTimer()
    timer.setInterval(10)
    timer.timeout.connect(lambda: ticks.append(page.is_training()))
    timer.start()
    qtbot.mouseClick(page.train_all_button, Qt.MouseButton.LeftButton)
    assert page.is_training() and page.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: not page.is_training(), timeout=60000)
    timer.stop()
    # The event loop answered while the worker trained (how promptly: tests/bench_gui.py).
    assert any(ticks)
    assert sorted(project.models) == list(SMILE_REGIONS) and page.needs() is None
    assert stack.count() == 1
    for row, name in enumerate(SMILE_REGIONS):
        report = project.extra[REPORTS_KEY][name]
        assert report["n_folds"] == 3 and 0.0 <= report["accuracy"] <= 1.0
        assert cell(page, row, 4) == f"{report['accuracy']:.0%}"
        assert cell(page, row, 5) == f"{report['intensity_mae']:.3f}"
        assert page.bars[name].value() == page.bars[name].maximum()
    page.table.selectRow(1)
    report = project.extra[REPORTS_KEY]["CR6"]
    assert f"state accuracy {report['accuracy']:.1%}" in page.report_summary.text()
    assert page.heatmap.matrix().tolist() == report["confusion"]
    assert page.heatmap.matrix().sum() == project.models["CR6"].muscle.size
    assert len(page.scatter.scatter.data) == project.models["CR6"].muscle.size
    page.grab().save(str(window.project.path.parent / "page_train.png"))
    trained = dict(project.models)
    stack.undo()
    assert project.models == {} and REPORTS_KEY not in project.extra
    assert page.needs() == "2 CRs untrained" and cell(page, 0, 4) == "—"
    stack.redo()
    assert project.models == trained


def test_cancel_stops_training_and_keeps_the_models(qtbot, window):
    page, project, stack = window.pages["train"], window.project, window.undo_stack
    qtbot.mouseClick(page.train_all_button, Qt.MouseButton.LeftButton)
    worker = page.worker
    with qtbot.waitSignal(worker.signals.cancelled, timeout=30000):
        qtbot.mouseClick(page.cancel_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not page.is_training(), timeout=10000)
    assert project.models == {} and stack.count() == 0
    assert "cancelled" in page.status_label.text()
    assert page.bars["CR5"].format() == "cancelled" and page.train_all_button.isEnabled()


def test_one_cr_with_another_method_then_undo(qtbot, window):
    page, project, stack = window.pages["train"], window.project, window.undo_stack
    page.method_combo.setFocus()
    qtbot.keyClick(page.method_combo, Qt.Key.Key_Down)   # ica -> pca
    assert project.settings["method"] == "pca" and stack.count() == 1
    row = page.table.visualItemRect(page.table.item(1, 0)).center()
    qtbot.mouseClick(page.table.viewport(), Qt.MouseButton.LeftButton, pos=row)
    assert page.selected_region() == "CR6"
    qtbot.mouseClick(page.train_one_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not page.is_training(), timeout=60000)
    assert list(project.models) == ["CR6"] and project.models["CR6"].method == "pca"
    assert page.needs() == "1 CR untrained"
    assert cell(page, 1, 2).startswith("pca") and cell(page, 0, 2) == "untrained"
    stack.undo()
    assert project.models == {}
    stack.undo()
    assert project.settings["method"] == "ica" and page.method() == "ica"
