"""The application shell, driven as a user would (real key and mouse events, offscreen):
unsaved mark and undo/redo, the close prompt, autosave and recovery, the crash handler,
the offscreen screenshot."""
from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QApplication, QMessageBox, QPushButton, QSpinBox, QVBoxLayout

from app.commands import SetValueCommand, new_interaction_key
from app.pages import PAGE_KEYS, Page
from app.window import Dialogs, MainWindow
from model.errors import ProjectSaveError
from model.settings import AppSettings, load_settings

pytestmark = pytest.mark.gui
ROOT = Path(__file__).resolve().parents[1]


# -- the document is the real Project; the pages edit one number kept in its `extra` -------------
def brightness(project) -> int:
    return project.extra.get("brightness", 0)


class StandInRecovery:
    """model.recovery's functions, writing into a folder of the test."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.fail_with: Exception | None = None
        self.writes = 0
        self.emergencies = 0

    def copy_path(self, project) -> Path:
        return self.folder / f"{Path(project.path or 'untitled').stem}.recovery.json"

    def write_recovery(self, project) -> Path:
        if self.fail_with:
            raise self.fail_with
        self.writes += 1
        path = self.copy_path(project)
        path.write_text(json.dumps({"brightness": brightness(project)}))
        return path

    def write_emergency(self, project) -> Path:
        self.emergencies += 1
        return self.write_recovery(project)

    def discard(self, project) -> None:
        self.copy_path(project).unlink(missing_ok=True)


class BrightnessPage(Page):
    """A page with one undoable edit: a spin box whose changes are SetValueCommands."""

    def __init__(self, key: str):
        super().__init__()
        self.title = key.capitalize()
        self.spin = QSpinBox()
        self.spin.setRange(0, 100)
        self.spin.setObjectName("brightness")
        self.activations = 0
        layout = QVBoxLayout(self)
        layout.addWidget(self.spin)
        self.spin.valueChanged.connect(self._on_spin)
        self._drag_key = new_interaction_key("brightness")

    def brightness(self) -> int:
        """The edited value; a document opened from disk has none yet."""
        return brightness(self.project)

    def _on_spin(self, value: int) -> None:
        if self.project is None or value == self.brightness():
            return
        project = self.project
        self.undo_stack.push(SetValueCommand(
            project, lambda v: project.extra.__setitem__("brightness", v), self.brightness(),
            value, "Set brightness", merge_key=self._drag_key))

    def refresh(self) -> None:
        if self.project is not None:
            self.spin.blockSignals(True)
            self.spin.setValue(self.brightness())
            self.spin.blockSignals(False)

    def needs(self) -> str | None:
        return "brightness unset" if self.brightness() == 0 else None

    def on_activated(self) -> None:
        self.activations += 1


class ScriptedDialogs(Dialogs):
    # "discard" by default, so that qtbot's closing of a dirty window at teardown succeeds
    def __init__(self, answer: str = "discard"):
        self.answer = answer
        self.asked = 0
        self.errors: list[str] = []

    def ask_save_changes(self, parent, name):
        self.asked += 1
        return self.answer

    def show_error(self, parent, title, message):
        self.errors.append(f"{title}: {message}")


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


def show_active(qtbot, win: MainWindow) -> None:
    """Shown and active, so that window shortcuts (Ctrl+Z, Ctrl+S) reach it."""
    qtbot.addWidget(win)
    win.show()
    win.activateWindow()
    qtbot.waitUntil(lambda: QApplication.activeWindow() is win, timeout=2000)


@pytest.fixture
def project(tmp_path):
    """A real, never saved project that will be saved to actor.coart."""
    from model.project import Project
    from model.regions import load_default_template
    project = Project(load_default_template())
    project.path = tmp_path / "actor.coart"
    return project


def page_spin(window) -> QSpinBox:
    return window.stack.currentWidget().findChild(QSpinBox, "brightness")


def type_up(qtbot, window, times: int = 1) -> None:
    spin = page_spin(window)
    spin.setFocus()
    for _ in range(times):
        qtbot.keyClick(spin, Qt.Key.Key_Up)


# -- the frame --------------------------------------------------------------------------------
def test_window_lists_six_pages_in_workflow_order(window):
    assert list(window.pages) == list(PAGE_KEYS)
    titles = [window.page_tabs[k].title_label.text() for k in PAGE_KEYS]
    assert titles == ["Capture", "Labels", "Regions", "Train", "Character", "Perform"]


def test_badges_show_what_each_page_needs(window, project, qtbot):
    window.set_project(project)
    assert window.page_tabs["capture"].badge.text() == "brightness unset"
    type_up(qtbot, window)
    assert window.page_tabs["train"].badge.text() == "ready"


def test_clicking_a_page_in_the_sidebar_switches_to_it(window, qtbot):
    row = PAGE_KEYS.index("labels")
    rect = window.sidebar.visualItemRect(window.sidebar.item(row))
    qtbot.mouseClick(window.sidebar.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert window.current_page_key() == "labels"
    assert window.current_page() is window.pages["labels"]
    assert window.pages["labels"].activations == 1
    window.show_page("Perform")
    assert window.current_page_key() == "perform"


# -- unsaved mark, undo, redo ------------------------------------------------------------------
def test_title_marks_unsaved_after_edit_and_not_after_undo_to_clean(window, project, qtbot):
    window.set_project(project)
    assert window.windowTitle() == "actor — CoArt Studio"
    type_up(qtbot, window)
    assert brightness(project) == 1 and project.dirty
    assert window.windowTitle() == "actor* — CoArt Studio"
    qtbot.keyClick(window, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert brightness(project) == 0
    assert window.windowTitle() == "actor — CoArt Studio"
    qtbot.keyClick(window, Qt.Key.Key_Z,
                   Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert brightness(project) == 1
    assert window.windowTitle() == "actor* — CoArt Studio"
    assert page_spin(window).value() == 1  # the page refreshed from the undo stack


def test_one_drag_is_one_undo_step(window, project, qtbot):
    window.set_project(project)
    type_up(qtbot, window, times=5)
    assert brightness(project) == 5
    assert window.undo_stack.count() == 1
    window.undo_stack.undo()
    assert brightness(project) == 0


def test_save_makes_the_title_clean_and_remembers_the_project(window, project, qtbot):
    window.set_project(project)
    type_up(qtbot, window)
    qtbot.keyClick(window, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)
    assert (project.path / "project.json").is_file()
    assert window.windowTitle() == "actor — CoArt Studio"
    assert window.settings.recent_files == [str(project.path.resolve())]
    assert [a.text() for a in window.actions.recent_menu.actions()] == [str(project.path.resolve())]
    assert load_settings().recent_files[0] == str(project.path.resolve())


def test_page_change_outside_the_stack_marks_unsaved_until_saved(window, project):
    window.set_project(project)
    window.pages["train"].announce_project_modified()
    assert window.is_dirty() and window.windowTitle().startswith("actor*")
    window.save()
    assert not window.is_dirty()


# -- close prompt ------------------------------------------------------------------------------
def test_close_with_unsaved_changes_prompts_and_cancel_keeps_the_window(window, project, qtbot):
    window.set_project(project)
    type_up(qtbot, window)
    window.dialogs.answer = "cancel"
    assert not window.close()
    assert window.dialogs.asked == 1 and window.isVisible()
    window.dialogs.answer = "save"
    assert window.close()
    assert (project.path / "project.json").is_file() and not window.isVisible()


def test_close_prompt_is_a_real_message_box_with_save_discard_cancel(qtbot, store, project):
    win = MainWindow(AppSettings(), page_factory=BrightnessPage, recovery_store=store)
    show_active(qtbot, win)
    win.set_project(project)
    type_up(qtbot, win)
    seen = {}

    def answer_discard():
        box = QApplication.activeModalWidget()
        seen["buttons"] = sorted(b.text().replace("&", "") for b in box.findChildren(QPushButton))
        qtbot.mouseClick(box.button(QMessageBox.StandardButton.Discard), Qt.MouseButton.LeftButton)

    QTimer.singleShot(50, answer_discard)
    assert win.close()
    assert seen["buttons"] == ["Cancel", "Discard", "Save"]
    assert not project.path.exists()


def test_clean_window_closes_without_prompt_and_stores_geometry_and_page(window, project, store):
    window.set_project(project)
    window.resize(760, 560)  # inside the offscreen screen (800x600)
    window.show_page("train")
    assert window.close()
    assert window.dialogs.asked == 0
    stored = load_settings()
    assert stored.window_geometry and stored.last_page == "train"
    reopened = MainWindow(stored, page_factory=BrightnessPage, dialogs=ScriptedDialogs(),
                          recovery_store=store)
    assert reopened.size().toTuple() == (760, 560)
    assert reopened.current_page_key() == "train"
    reopened.deleteLater()


# -- autosave and recovery ---------------------------------------------------------------------
def test_autosave_writes_a_recovery_copy_and_not_the_project(window, project, store, qtbot):
    window.set_project(project)
    window.autosaver.timer.setInterval(20)
    window.autosaver.restart()
    type_up(qtbot, window)
    with qtbot.waitSignal(window.autosaver.saved, timeout=2000):
        pass
    assert json.loads(store.copy_path(project).read_text()) == {"brightness": 1}
    assert not project.path.exists()
    assert window.is_dirty()
    window.save()
    assert not store.copy_path(project).exists()


def test_autosave_does_nothing_while_clean(window, project, store):
    window.set_project(project)
    assert not window.autosaver.autosave_now()
    assert store.writes == 0


def test_failed_autosave_warns_once_and_editing_goes_on(window, project, store, qtbot):
    window.set_project(project)
    type_up(qtbot, window)
    store.fail_with = ProjectSaveError("recovery copy not written: No space left on device")
    warnings = []
    window.autosaver.warning.connect(warnings.append)
    assert not window.autosaver.autosave_now()
    assert not window.autosaver.autosave_now()
    assert len(warnings) == 1 and "No space left" in warnings[0]
    assert "Autosave failed" in window.statusBar().currentMessage()
    type_up(qtbot, window)
    assert brightness(project) == 2


# -- crash handler -----------------------------------------------------------------------------
def test_excepthook_writes_an_emergency_copy_then_shows_the_error(window, project, store, qtbot,
                                                                 monkeypatch):
    from app import main as app_main
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    window.set_project(project)
    type_up(qtbot, window)
    app_main.install_excepthook(window)
    try:
        raise RuntimeError("boom in a slot")
    except RuntimeError:
        sys.excepthook(*sys.exc_info())
    assert store.emergencies == 1
    assert json.loads(store.copy_path(project).read_text()) == {"brightness": 1}
    box = next(w for w in QApplication.topLevelWidgets()
               if isinstance(w, QMessageBox) and w.isVisible())
    assert "boom in a slot" in box.text() and str(store.copy_path(project)) in box.informativeText()
    box.close()


# -- offscreen screenshot ----------------------------------------------------------------------
def test_grab_screenshot_saves_the_laid_out_window(window, project, tmp_path):
    from PySide6.QtGui import QImage

    from app.main import grab_screenshot
    window.set_project(project)
    window.show_page("regions")
    out = tmp_path / "shots" / "regions.png"
    assert grab_screenshot(window, out)
    image = QImage(str(out))
    assert image.size() == window.size()
    # the sidebar (dark) and the selected entry's accent bar (blue) are both painted
    row_rect = window.sidebar.visualItemRect(window.sidebar.item(PAGE_KEYS.index("regions")))
    accent = image.pixelColor(window.sidebar.mapTo(window, row_rect.topLeft()).x() + 1,
                              window.sidebar.mapTo(window, row_rect.center()).y())
    assert accent.blue() > 150 and accent.blue() > accent.red() + 80


DOCUMENT_READY = all(importlib.util.find_spec(name) for name in ("model.project", "model.recovery"))


def run_coart(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    return subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def check_screenshot(out: Path) -> None:
    from PySide6.QtGui import QImage
    image = QImage(str(out))
    assert image.width() >= 800 and image.height() >= 600
    # a window was painted, not a blank buffer: the sidebar and the page differ in colour
    assert image.pixelColor(5, image.height() // 2) != image.pixelColor(image.width() // 2, 30)


@pytest.mark.skipif(not DOCUMENT_READY, reason="model.project / model.recovery not in yet")
def test_coart_project_page_screenshot_runs_offscreen_and_exits_zero(tmp_path, real_project):
    from app.pages import installed_page_keys
    real_project.save(tmp_path / "anna.coart")
    out = tmp_path / "shot.png"
    page = installed_page_keys()[-1] if installed_page_keys() else "capture"
    run = run_coart(str(tmp_path / "anna.coart"), "--page", page, "--screenshot", str(out))
    if page not in installed_page_keys():
        assert run.returncode != 0 and "not installed" in run.stderr
        return
    assert run.returncode == 0, run.stderr
    check_screenshot(out)


@pytest.mark.slow
@pytest.mark.skipif(not DOCUMENT_READY, reason="model.project / model.recovery not in yet")
def test_coart_demo_screenshot_builds_the_demo_and_exits_zero(tmp_path):
    out = tmp_path / "demo.png"
    run = run_coart("--demo", "--page", "capture", "--screenshot", str(out), timeout=600)
    assert run.returncode == 0, run.stderr
    check_screenshot(out)


@pytest.mark.skipif(not DOCUMENT_READY, reason="model.project / model.recovery not in yet")
def test_screenshot_of_a_missing_project_fails_with_one_line(tmp_path, capsys, monkeypatch):
    from app.main import run_gui
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    out = tmp_path / "x.png"
    assert run_gui(project=str(tmp_path / "nowhere.coart"), screenshot=str(out)) != 0
    err = capsys.readouterr().err
    assert "nowhere.coart" in err and "Traceback" not in err
    assert not out.exists()
    for widget in QApplication.topLevelWidgets():
        widget.close()


def test_a_page_reports_a_model_error_in_one_message_box(window, project):
    from model.errors import TrainingError
    window.set_project(project)
    window.pages["train"].report_error("Training failed", TrainingError("CR5: no positive frames"))
    assert window.dialogs.errors == ["Training failed: CR5: no positive frames"]
    assert "CR5" in window.statusBar().currentMessage()


def test_a_bug_in_a_worker_goes_to_the_crash_handler(window, project, monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "excepthook", lambda *exc: seen.append(exc[1]))
    window.set_project(project)
    bug = ZeroDivisionError("division by zero in a page")
    window.pages["train"].report_error("Training failed", bug)
    assert seen == [bug] and window.dialogs.errors == []


# -- with the real project document ------------------------------------------------------------
class FileDialogs(ScriptedDialogs):
    """Answers the file dialogs with paths chosen by the test."""

    def __init__(self, paths: dict[str, Path]):
        super().__init__()
        self.paths = paths

    def save_project_path(self, parent, start):
        return self.paths["project"]

    def open_file(self, parent, title, file_filter):
        return self.paths["open"]

    def save_file(self, parent, title, file_filter):
        return self.paths["save"]


@pytest.fixture
def real_project():
    from model.project import Project
    from model.regions import load_default_template
    return Project(load_default_template())


def test_real_project_edit_marks_it_dirty_and_save_as_writes_the_folder(qtbot, store, tmp_path,
                                                                        real_project):
    target = tmp_path / "anna.coart"
    win = MainWindow(AppSettings(), page_factory=BrightnessPage,
                     dialogs=FileDialogs({"project": target}), recovery_store=store)
    show_active(qtbot, win)
    win.set_project(real_project)
    assert win.windowTitle() == "Untitled — CoArt Studio"
    type_up(qtbot, win)
    assert real_project.dirty and win.windowTitle() == "Untitled* — CoArt Studio"
    qtbot.keyClick(win, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)  # never saved: Save As
    assert win.dialogs.errors == []
    assert (target / "project.json").is_file()
    assert not real_project.dirty and win.windowTitle() == "anna — CoArt Studio"


def test_import_template_is_one_undoable_command(qtbot, store, tmp_path, real_project):
    from model.regions import Template
    template_file = tmp_path / "regions.json"
    smaller = Template(real_project.template.frame_size, real_project.template.regions[:3])
    smaller.save(template_file)
    win = MainWindow(AppSettings(), page_factory=BrightnessPage,
                     dialogs=FileDialogs({"open": template_file}), recovery_store=store)
    qtbot.addWidget(win)
    win.set_project(real_project)
    original = real_project.template
    win.actions.import_template.trigger()
    assert real_project.template.names() == smaller.names()
    assert win.is_dirty()
    assert win.actions.undo.text() == "&Undo Import CR template regions.json"
    win.actions.undo.trigger()
    assert real_project.template.to_dict() == original.to_dict() and not win.is_dirty()


def test_import_of_bad_labels_shows_one_error_and_changes_nothing(qtbot, store, tmp_path,
                                                                 real_project):
    bad = tmp_path / "labels.json"
    bad.write_text('{"neutral_frame": 0, "segments": [{"gesture": "yawn"')
    dialogs = FileDialogs({"open": bad})
    win = MainWindow(AppSettings(), page_factory=BrightnessPage, dialogs=dialogs,
                     recovery_store=store)
    qtbot.addWidget(win)
    win.set_project(real_project)
    win.actions.import_labels.trigger()
    assert len(dialogs.errors) == 1 and "labels.json" in dialogs.errors[0]
    assert real_project.labels is None and win.undo_stack.count() == 0


def test_export_labels_writes_the_interchange_file(qtbot, store, tmp_path, real_project):
    from model.labels import Labels, Segment
    out = tmp_path / "out" / "labels.json"
    real_project.labels = Labels(0, [Segment("smile", "positive", 10, 14)])
    win = MainWindow(AppSettings(), page_factory=BrightnessPage,
                     dialogs=FileDialogs({"save": out}), recovery_store=store)
    qtbot.addWidget(win)
    win.set_project(real_project)
    win.actions.export_labels.trigger()
    assert json.loads(out.read_text())["segments"][0] == {
        "gesture": "smile", "phase": "positive", "start": 10, "end": 14}


# -- with the real recovery store (model.recovery, in the session's COART_DATA_DIR) -------------
def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture
def saved_project(tmp_path, real_project):
    real_project.save(tmp_path / "anna.coart")
    return real_project


def real_window(qtbot, answer: str = "later") -> MainWindow:
    win = MainWindow(AppSettings(), page_factory=BrightnessPage, dialogs=ScriptedDialogs(),
                     recovery_prompt=lambda parent, found: answer)
    show_active(qtbot, win)
    return win


def edit_labels(win: MainWindow, project) -> None:
    """One undoable edit of the real document: a labels change pushed as a command."""
    from model.labels import Labels, Segment
    new = Labels(0, [Segment("smile", "positive", 3, 9)])
    win.undo_stack.push(SetValueCommand(project, lambda v: setattr(project, "labels", v),
                                        project.labels, new, "Set labels"))


def test_real_autosave_writes_a_recovery_copy_outside_the_project(qtbot, saved_project):
    from model import recovery
    before = folder_bytes(saved_project.path)
    win = real_window(qtbot)
    win.set_project(saved_project)
    edit_labels(win, saved_project)
    assert win.autosaver.autosave_now()
    copy = recovery.slot_for(saved_project.path) / "copy.coart"
    assert (copy / "project.json").is_file()
    assert copy.resolve().is_relative_to(Path(os.environ["COART_DATA_DIR"]).resolve())
    assert folder_bytes(saved_project.path) == before  # the project itself untouched
    assert saved_project.dirty and win.is_dirty()
    win.save()
    assert not copy.exists()


@pytest.mark.parametrize("answer", ["recover", "discard", "later"])
def test_recovery_is_offered_after_a_crash_and_the_answer_is_honoured(qtbot, saved_project,
                                                                     answer):
    from model import recovery
    from model.labels import Labels, Segment
    # the session that crashed: an unsaved edit, then the excepthook's emergency copy
    saved_project.labels = Labels(0, [Segment("smile", "positive", 3, 9)])
    saved_project.mark_dirty()
    recovery.write_emergency(saved_project)

    win = real_window(qtbot, answer)
    assert win.open_project(saved_project.path)
    found = recovery.find_recovery(saved_project.path)
    if answer == "recover":
        assert win.project.labels is not None and win.project.labels.segments[0].gesture == "smile"
        assert win.is_dirty() and win.windowTitle() == "anna* — CoArt Studio"
        assert Path(win.project.path) == saved_project.path
    else:
        assert win.project.labels is None and not win.is_dirty()
    if answer == "discard":
        assert found is None
    if answer == "later":
        assert found is not None
        win.close()  # a clean close keeps a copy the user put off
        assert recovery.find_recovery(saved_project.path) is not None
        recovery.discard_found(found)


def test_real_excepthook_writes_an_emergency_copy(qtbot, saved_project, monkeypatch):
    from app import main as app_main
    from model import recovery
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    win = real_window(qtbot)
    win.set_project(saved_project)
    edit_labels(win, saved_project)
    app_main.install_excepthook(win)
    try:
        raise KeyError("a bug")
    except KeyError:
        sys.excepthook(*sys.exc_info())
    found = recovery.find_recovery(saved_project.path)
    assert found is not None and found.kind == "emergency"
    for box in QApplication.topLevelWidgets():
        if isinstance(box, QMessageBox) and box.isVisible():
            assert str(found.copy_path) in box.informativeText()
            box.close()
    recovery.discard_found(found)


def test_open_recent_of_a_vanished_project_shows_one_error_and_forgets_it(qtbot, tmp_path):
    gone = tmp_path / "gone.coart"
    win = real_window(qtbot)
    win.settings.add_recent(gone)
    win._rebuild_recent_menu()
    win.actions.recent_menu.actions()[0].trigger()
    assert len(win.dialogs.errors) == 1 and "gone.coart" in win.dialogs.errors[0]
    assert win.settings.recent_files == [] and win.actions.recent_menu.isEmpty()


def test_start_reopens_the_last_project_and_offers_its_recovery_copy(qtbot, saved_project):
    from app.main import open_start_project
    from model import recovery
    from model.labels import Labels, Segment
    saved_project.labels = Labels(0, [Segment("frown", "apex", 20, 25)])
    saved_project.mark_dirty()
    recovery.write_recovery(saved_project)
    offered = []
    win = MainWindow(AppSettings(recent_files=[str(saved_project.path)]),
                     page_factory=BrightnessPage, dialogs=ScriptedDialogs(),
                     recovery_prompt=lambda parent, found: offered.append(found) or "recover")
    show_active(qtbot, win)
    assert open_start_project(win, None, demo=False)
    assert len(offered) == 1 and offered[0].project_path == saved_project.path.resolve()
    assert win.project is not saved_project and win.project.labels.segments[0].gesture == "frown"
    assert win.is_dirty() and win.windowTitle() == "anna* — CoArt Studio"


def test_opening_another_document_starts_a_fresh_history_and_refreshes_pages_once(window,
                                                                                 project, qtbot,
                                                                                 tmp_path):
    window.set_project(project)
    type_up(qtbot, window, times=2)
    from model.project import Project
    other = Project(project.template)
    other.path = tmp_path / "bob.coart"
    other.extra["brightness"] = 9
    refreshed_with = []
    page = window.pages["capture"]
    page.refresh = lambda: refreshed_with.append(page.project)
    window.set_project(other)
    assert refreshed_with == [other]
    assert window.undo_stack.count() == 0 and not window.is_dirty()
    assert window.windowTitle() == "bob — CoArt Studio"


def test_an_edit_refreshes_the_shown_page_now_and_hidden_pages_when_shown(window, project, qtbot):
    window.set_project(project)
    counts = {key: 0 for key in window.pages}
    for key, page in window.pages.items():
        original = page.refresh
        page.refresh = (lambda k=key, f=original: (counts.__setitem__(k, counts[k] + 1), f()))
    type_up(qtbot, window)                       # the Capture page is shown
    assert counts["capture"] == 1 and counts["train"] == 0
    assert window.pages["train"].stale
    window.show_page("train")
    assert counts["train"] == 1 and not window.pages["train"].stale
    assert page_spin(window).value() == 1


def test_a_page_ignores_aspects_it_does_not_show(window, project, qtbot):
    window.set_project(project)
    page = window.pages["regions"]
    page.aspects = frozenset({"template"})
    project.mark_dirty("takes")
    assert not page.stale
    project.mark_dirty("template")
    assert page.stale


def test_a_drag_back_to_where_it_started_leaves_no_step_and_no_unsaved_mark(window, project, qtbot):
    window.set_project(project)
    type_up(qtbot, window, times=2)
    spin = page_spin(window)
    for _ in range(2):
        qtbot.keyClick(spin, Qt.Key.Key_Down)
    assert brightness(project) == 0 and window.undo_stack.count() == 0
    assert not window.is_dirty() and window.windowTitle() == "actor — CoArt Studio"


def test_page_start_shows_the_start_screen_even_with_a_recent_project(tmp_path, monkeypatch):
    # The README's start-screen picture: `coart --page start --screenshot X` must not reopen the
    # last project.
    from app import main
    seen = {}
    monkeypatch.setattr(main, "grab_screenshot",
                        lambda window, path: seen.update(start=window.start_screen_shown()) or True)
    monkeypatch.setattr(main, "open_start_project",
                        lambda *a: pytest.fail("opened a project for --page start"))
    monkeypatch.setattr(sys, "excepthook", sys.excepthook)
    assert main.run_gui(page="start", screenshot=str(tmp_path / "s.png")) == 0
    assert seen == {"start": True}
    for widget in QApplication.topLevelWidgets():
        widget.close()
