"""Issue 13 item 4: models trained on labels or LEDs that have changed since are stale (the
model's rule, Project.stale_regions), shown on the Train page and its sidebar badge; the report
gives per-muscle recall and precision beside the overall accuracy."""
from __future__ import annotations

import pytest
from PySide6.QtCore import Qt

from app.pages.labels_commands import LabelsEditCommand
from app.pages.train import TrainPage, per_state_recall_precision
from model.editing import copy_labels
from model.project import TRAINED_ON_KEY
from tests.capture_train_helpers import (SMILE_REGIONS, make_smile_project, smile_session,
                                         window_on_page)

pytestmark = pytest.mark.gui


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


def test_per_state_recall_and_precision_from_the_confusion_matrix():
    # 31 risorius frames, 13 of them called neutral: the overall figure hides it.
    report = {"states": ["neutral", "risorius"], "confusion": [[200, 2], [13, 18]]}
    rows = {state: (recall, precision, n) for state, recall, precision, n
            in per_state_recall_precision(report)}
    assert rows["risorius"][0] == pytest.approx(18 / 31)
    assert rows["risorius"][1] == pytest.approx(18 / 20)
    assert rows["neutral"] == (pytest.approx(200 / 202), pytest.approx(200 / 213), 202)


def test_no_predictions_of_a_state_has_no_precision():
    report = {"states": ["neutral", "frown"], "confusion": [[5, 0], [3, 0]]}
    assert per_state_recall_precision(report)[1] == ("frown", 0.0, None, 3)


def test_trained_models_go_stale_when_their_labels_change_and_undo_makes_them_fresh(
        qtbot, window):
    page, project, stack = window.pages["train"], window.project, window.undo_stack
    qtbot.mouseClick(page.train_all_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not page.is_training(), timeout=60000)
    assert sorted(project.models) == list(SMILE_REGIONS)
    assert set(project.extra[TRAINED_ON_KEY]) == set(SMILE_REGIONS)
    assert project.stale_regions() == {} and page.needs() is None
    assert window.page_tabs["train"].badge.text() == "ready"

    # the report: per-muscle recall and precision beside the overall accuracy
    page.table.selectRow(0)
    assert "recall" in page.report_summary.text() and "precision" in page.report_summary.text()

    edited = copy_labels(project.labels)
    edited.segments[0].end += 2                   # one edge of one take moved on Labels
    stack.push(LabelsEditCommand(project, edited, "Move the end of smile take 1"))
    assert project.stale_regions() == {name: "labels changed" for name in SMILE_REGIONS}
    assert page.needs() == "2 CRs stale"
    assert window.page_tabs["train"].badge.text() == "2 CRs stale"
    assert page.table.item(0, 2).text() == "stale (labels changed): retrain"
    page.table.selectRow(0)
    assert page.report_summary.text().startswith("Stale: labels changed")

    stack.undo()
    assert project.stale_regions() == {} and page.needs() is None
    assert window.page_tabs["train"].badge.text() == "ready"


def test_models_without_a_record_are_not_stale(qtbot, window):
    page, project, stack = window.pages["train"], window.project, window.undo_stack
    qtbot.mouseClick(page.train_all_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not page.is_training(), timeout=60000)
    del project.extra[TRAINED_ON_KEY]              # a project trained before the record existed
    edited = copy_labels(project.labels)
    edited.segments[0].end += 2
    stack.push(LabelsEditCommand(project, edited, "Move an edge"))
    assert project.stale_regions() == {}


def test_the_record_survives_save_and_open(qtbot, window):
    from model.project import Project
    page, project = window.pages["train"], window.project
    qtbot.mouseClick(page.train_all_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not page.is_training(), timeout=60000)
    project.save()
    reopened = Project.open(project.path)
    try:
        assert reopened.extra[TRAINED_ON_KEY] == project.extra[TRAINED_ON_KEY]
        assert reopened.stale_regions() == {}
        reopened.led_params = type(reopened.led_params)(threshold=200)
        assert set(reopened.stale_regions().values()) == {"LED registration changed"}
    finally:
        reopened.close()
