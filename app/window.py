"""The studio's main window: six pages in workflow order, File/Edit menus, undo history, the
unsaved-changes mark, the close prompt, recent files and geometry, autosave.

Unsaved = the document's own ``dirty`` (one source of truth): every edit gives the project a
new revision, and undo/redo restore the revision of the state they return to, so undoing back
to the saved state clears the mark, as in every editor. Pages refresh themselves from the
document's change events (app.pages.base); the window only updates the title and the badges.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Callable

from PySide6.QtCore import QByteArray, Qt, Signal, Slot
from PySide6.QtGui import QCloseEvent, QGuiApplication, QUndoStack
from PySide6.QtWidgets import (QDockWidget, QFileDialog, QFrame, QHBoxLayout, QLabel,
                               QListWidget, QListWidgetItem, QMainWindow, QMessageBox,
                               QScrollArea, QStackedWidget, QStatusBar, QUndoView,
                               QVBoxLayout, QWidget)

from app import actions as app_actions
from app.autosave import Autosaver, RecoveryPrompt
from app.pages import PAGE_KEYS, PAGES, Page, installed_page_keys, page_class, page_key
from app.workers import Worker, run_with_progress, while_alive
from model.errors import CoartError
from model.settings import AppSettings, save_settings

APP_NAME = "CoArt Studio"
SIDEBAR_WIDTH = 176   # with the pages scrolling below their minimum, the window fits 1280x800
NO_PROJECT = "no project"
PROJECT_SUFFIX = ".coart"
LABELS_FILTER = "Labels (*.json)"
TEMPLATE_FILTER = "CR templates (*.json)"
VIDEO_FILTER = "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"
REGISTRATION_CHOICES = {   # model.registration's methods, as the New Project dialog offers them
    "LED glasses (the four IR LEDs)": "leds",
    "No glasses (markerless: the face alone, any webcam)": "markerless",
}


class Dialogs:
    """Every question the window asks the user, in one replaceable object (tests substitute
    answers; the product asks with the standard Qt dialogs)."""

    def ask_save_changes(self, parent: QWidget, name: str) -> str:
        """"save", "discard" or "cancel"."""
        box = QMessageBox(QMessageBox.Icon.Warning, APP_NAME,
                          f"“{name}” has unsaved changes.", parent=parent)
        box.setInformativeText("Save them before going on?")
        box.setStandardButtons(QMessageBox.StandardButton.Save | QMessageBox.StandardButton.Discard
                               | QMessageBox.StandardButton.Cancel)
        box.setDefaultButton(QMessageBox.StandardButton.Save)
        answer = box.exec()
        return {QMessageBox.StandardButton.Save: "save",
                QMessageBox.StandardButton.Discard: "discard"}.get(
                    QMessageBox.StandardButton(answer), "cancel")

    def open_project_path(self, parent: QWidget, start: str) -> Path | None:
        folder = QFileDialog.getExistingDirectory(parent, "Open project (a .coart folder)", start)
        return Path(folder) if folder else None

    def save_project_path(self, parent: QWidget, start: str) -> Path | None:
        path, _ = QFileDialog.getSaveFileName(parent, "Save project as", start,
                                              f"CoArt projects (*{PROJECT_SUFFIX})")
        if not path:
            return None
        path = Path(path)
        return path if path.suffix == PROJECT_SUFFIX else path.with_name(path.name + PROJECT_SUFFIX)

    def open_file(self, parent: QWidget, title: str, file_filter: str) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(parent, title, "", file_filter)
        return Path(path) if path else None

    def choose_registration(self, parent: QWidget) -> str | None:
        """How a new project registers its frames: "leds", "markerless" or None (cancelled)."""
        from PySide6.QtWidgets import QInputDialog
        labels = list(REGISTRATION_CHOICES)
        item, ok = QInputDialog.getItem(parent, "New project", "Register the face with:", labels,
                                        0, False)
        return REGISTRATION_CHOICES[item] if ok else None

    def save_file(self, parent: QWidget, title: str, file_filter: str) -> Path | None:
        path, _ = QFileDialog.getSaveFileName(parent, title, "", file_filter)
        return Path(path) if path else None

    def show_error(self, parent: QWidget, title: str, message: str) -> None:
        QMessageBox.critical(parent, title, message)

    def ask_open_read_only(self, parent: QWidget, name: str, holder: str) -> bool:
        """The project is being written by another program: open it read-only?"""
        answer = QMessageBox.question(
            parent, APP_NAME, f"“{name}” is in use by {holder}.\n\nOpen it read-only? "
            "(You can look and edit, and Save As elsewhere.)",
            QMessageBox.StandardButton.Open | QMessageBox.StandardButton.Cancel,
            QMessageBox.StandardButton.Open)
        return answer == QMessageBox.StandardButton.Open


class PageTab(QWidget):
    """One sidebar entry: the page's title and, under it, what the page still needs."""

    def __init__(self, title: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.title_label = QLabel(title)
        self.title_label.setObjectName("pageTitle")
        self.badge = QLabel()
        self.badge.setObjectName("pageBadge")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(12, 6, 12, 6)
        layout.setSpacing(1)
        layout.addWidget(self.title_label)
        layout.addWidget(self.badge)
        self.set_needs(None)

    def set_needs(self, needs: str | None) -> None:
        self.badge.setText(needs or "ready")
        self.badge.setProperty("ready", needs is None)
        self.badge.style().unpolish(self.badge)  # re-apply the style sheet for the property
        self.badge.style().polish(self.badge)


class PageUndoStack(QUndoStack):
    """The window's history: each pushed command remembers the page it was made on
    (`origin_page`), so undo can show that page and name the step."""

    def __init__(self, window: "MainWindow"):
        super().__init__(window)
        self._window = window

    def push(self, command) -> None:
        if getattr(command, "origin_page", None) is None:
            command.origin_page = self._window.current_page_key()
        super().push(command)


class MainWindow(QMainWindow):
    """The frame every page lives in. `settings` holds recent files, geometry, the autosave
    interval and the last page; `page_factory(key)` builds a page (tests inject stand-ins)."""

    project_changed = Signal()

    def __init__(self, settings: AppSettings, *, page_factory: Callable[[str], Page] | None = None,
                 dialogs: Dialogs | None = None,
                 recovery_prompt: RecoveryPrompt | None = None, recovery_store: Any = None):
        super().__init__()
        self.settings = settings
        self.dialogs = dialogs or Dialogs()
        self.project: Any = None
        self._switching_project = False
        self.undo_stack = PageUndoStack(self)
        self.setObjectName("MainWindow")
        self.setStatusBar(QStatusBar(self))

        self.pages: dict[str, Page] = {}
        self.page_tabs: dict[str, PageTab] = {}
        if page_factory is None:
            self._build_pages(installed_page_keys(), lambda key: page_class(key)())
        else:
            self._build_pages(PAGE_KEYS, page_factory)
        self._build_history_dock()
        self.actions = app_actions.create_actions(self, self.undo_stack,
                                                  self.history_dock.toggleViewAction())
        app_actions.build_menus(self.menuBar(), self.actions)
        self.autosaver = Autosaver(self, get_project=lambda: self.project,
                                   is_dirty=self.is_dirty,
                                   interval_s=settings.autosave_interval_s,
                                   prompt=recovery_prompt, store=recovery_store)
        self.autosaver.warning.connect(lambda text: self.statusBar().showMessage(text))

        self.undo_stack.cleanChanged.connect(self.update_title)
        self._rebuild_recent_menu()
        self.show_start_screen()
        self._restore_geometry()
        self._set_project_actions_enabled(False)
        self.update_title()
        self.update_badges()
        if self.settings.last_page in self.pages:
            self.show_page(self.settings.last_page)
        self.show_start_screen()  # showing the last page must not hide it
        if self.settings.set_aside:
            self.statusBar().showMessage(
                f"The settings file was unreadable; it was moved to {self.settings.set_aside} "
                "and defaults are used.")

    # -- construction -----------------------------------------------------------------------
    def _build_pages(self, keys: tuple[str, ...], page_factory: Callable[[str], Page]) -> None:
        self.sidebar = QListWidget()
        self.sidebar.setObjectName("pageList")
        self.sidebar.setFixedWidth(SIDEBAR_WIDTH)
        self.stack = QStackedWidget()
        self.stack.setObjectName("pageStack")
        # Each page in its own scroll area: a page wider or taller than the window scrolls
        # instead of widening the window past the screen, and no page's size affects another's.
        self.page_scrolls: dict[str, QScrollArea] = {}
        titles = dict(PAGES)
        for key in keys:
            page = page_factory(key)
            page.setObjectName(f"page_{key}")
            page.project_modified.connect(self._on_page_modified_project)
            page.needs_changed.connect(self.update_badges)
            page.status_message.connect(lambda text: self.statusBar().showMessage(text, 5000))
            page.error_raised.connect(self.show_exception)
            self.pages[key] = page
            scroll = QScrollArea()
            scroll.setObjectName("pageScroll")
            scroll.setWidgetResizable(True)
            scroll.setFrameShape(QFrame.Shape.NoFrame)
            scroll.setWidget(page)
            self.page_scrolls[key] = scroll
            self.stack.addWidget(scroll)
            tab = PageTab(page.title or titles[key])
            item = QListWidgetItem(app_actions.resource_icon(key), "")
            item.setData(Qt.ItemDataRole.UserRole, key)
            item.setSizeHint(tab.sizeHint())
            self.sidebar.addItem(item)
            self.sidebar.setItemWidget(item, tab)
            self.page_tabs[key] = tab
        self.sidebar.currentRowChanged.connect(self._on_sidebar_row)

        central = QWidget()
        layout = QHBoxLayout(central)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.setSpacing(0)
        layout.addWidget(self.sidebar)
        # While no project is open the page area shows the start screen instead.
        from widgets.start_screen import StartScreen
        self.start_screen = StartScreen()
        self.start_screen.new_requested.connect(self.new_project)
        self.start_screen.open_requested.connect(self.open_project_dialog)
        self.start_screen.demo_requested.connect(self.open_demo)
        self.start_screen.recent_chosen.connect(self.open_project)
        self.start_screen.walkthrough_requested.connect(self.show_walkthrough)
        self.content = QStackedWidget()
        self.content.setObjectName("content")
        self.content.addWidget(self.start_screen)
        self.content.addWidget(self.stack)
        layout.addWidget(self.content, 1)
        self.setCentralWidget(central)
        missing = [titles[key] for key, _ in PAGES if key not in self.pages]
        if missing:
            self.statusBar().showMessage("Pages not installed: " + ", ".join(missing))
        if self.pages:
            self.sidebar.setCurrentRow(0)

    def _build_history_dock(self) -> None:
        self.history_dock = QDockWidget("History", self)
        self.history_dock.setObjectName("historyDock")
        view = QUndoView(self.undo_stack)
        view.setEmptyLabel("Opened")
        view.setCleanIcon(app_actions.resource_icon("save"))  # marks the saved state
        self.history_dock.setWidget(view)
        view.setMinimumWidth(200)  # wide enough to read "Move vertex 3 of CR5"
        self.history_dock.setAllowedAreas(Qt.DockWidgetArea.RightDockWidgetArea
                                          | Qt.DockWidgetArea.LeftDockWidgetArea)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, self.history_dock)
        self.history_dock.hide()

    # -- pages ------------------------------------------------------------------------------
    def show_start_screen(self) -> None:
        """Recent projects, New, Open, the demo and the walkthroughs (File ▸ Start Screen)."""
        self.start_screen.set_recent(self.settings.recent_files)
        self.content.setCurrentWidget(self.start_screen)

    def start_screen_shown(self) -> bool:
        return self.content.currentWidget() is self.start_screen

    def current_page(self) -> Page | None:
        key = self.current_page_key()
        return self.pages.get(key) if key else None

    def current_page_key(self) -> str | None:
        item = self.sidebar.currentItem()
        return item.data(Qt.ItemDataRole.UserRole) if item else None

    def show_page(self, name: str) -> None:
        """Switch to a page by key or title (`--page Regions`); KeyError names the choices."""
        key = page_key(name)
        if key not in self.pages:
            raise KeyError(f"page {name!r} is not installed")
        self.sidebar.setCurrentRow(list(self.pages).index(key))

    @Slot(int)
    def _on_sidebar_row(self, row: int) -> None:
        if row < 0:
            return
        self.content.setCurrentWidget(self.stack)
        key = self.sidebar.item(row).data(Qt.ItemDataRole.UserRole)
        self.stack.setCurrentWidget(self.page_scrolls[key])
        self.pages[key].on_activated()

    @Slot()
    def update_badges(self) -> None:
        for key, page in self.pages.items():
            needs = page.needs() if self.project is not None else NO_PROJECT
            self.page_tabs[key].set_needs(needs)

    # -- undo with feedback -----------------------------------------------------------------
    def undo_step(self) -> None:
        """Undo the last step, show the page it was made on and name it in the status bar."""
        self._step(self.undo_stack.index() - 1, self.undo_stack.undo, "Undid")

    def redo_step(self) -> None:
        self._step(self.undo_stack.index(), self.undo_stack.redo, "Redid")

    def _step(self, index: int, run: Callable[[], None], verb: str) -> None:
        command = self.undo_stack.command(index) if 0 <= index < self.undo_stack.count() else None
        if command is None:
            self.statusBar().showMessage(
                "Nothing to undo" if verb == "Undid" else "Nothing to redo", 3000)
            return
        page = getattr(command, "origin_page", None)
        if page in self.pages and page != self.current_page_key():
            self.show_page(page)
        run()
        where = f" on {self.page_tabs[page].title_label.text()}" if page in self.page_tabs else ""
        self.statusBar().showMessage(f"{verb}: {command.text()}{where}", 6000)

    # -- the document -----------------------------------------------------------------------
    def set_project(self, project: Any, *, unsaved: bool = False) -> None:
        """Show `project` on every page with a fresh history. `unsaved` marks a document that
        differs from its folder (a recovered copy)."""
        self._switching_project = True  # clearing the history must not refresh the old pages
        self.undo_stack.clear()
        self._switching_project = False
        if self.project is not None and self.project is not project:
            self.project.events.disconnect(self._on_document_changed)
        self.project = project
        project.events.connect(self._on_document_changed)
        if unsaved and not project.dirty:
            project.mark_dirty()
        for page in self.pages.values():
            page.set_project(project, self.undo_stack)
        self.content.setCurrentWidget(self.stack)
        self._set_project_actions_enabled(True)
        self.update_badges()
        self.update_title()
        self.autosaver.restart()

    def project_name(self) -> str:
        path = getattr(self.project, "path", None)
        return Path(path).stem if path else "Untitled"

    def is_dirty(self) -> bool:
        return self.project is not None and self.project.dirty

    @Slot()
    def update_title(self) -> None:
        if self.project is None:
            self.setWindowTitle(APP_NAME)
            return
        mark = "*" if self.is_dirty() else ""
        self.setWindowTitle(f"{self.project_name()}{mark} — {APP_NAME}")

    def _on_document_changed(self, aspects: frozenset) -> None:
        if self._switching_project:
            return
        self.update_title()
        if aspects:
            self.update_badges()

    @Slot()
    def _on_page_modified_project(self) -> None:
        """A page changed the project outside the undo stack: every aspect may have changed."""
        from model.events import ASPECTS
        self.project.mark_dirty(*ASPECTS)
        self.project_changed.emit()

    def _set_project_actions_enabled(self, enabled: bool) -> None:
        for action in self.actions.project_actions():
            action.setEnabled(enabled)

    def _mark_saved(self) -> None:
        self.undo_stack.setClean()   # the history's saved mark; the document knows it is clean
        self.autosaver.discard_recovery(saved=True)
        self.update_title()

    # -- file actions -----------------------------------------------------------------------
    def open_project(self, path: str | Path) -> bool:
        """Open the project folder at `path` (after the unsaved-changes prompt); True if
        opened. A newer recovery copy of it is offered first."""
        if not self.maybe_save_changes():
            return False
        from model import lock
        from model.project import Project
        path = Path(path)
        holder = lock.holder(path)
        if holder is not None and not self.dialogs.ask_open_read_only(self, path.name, holder):
            return False
        try:
            project = Project.open(path, read_only=holder is not None)
        except CoartError as err:
            if not path.exists():  # a recent entry that has gone: forget it
                self.settings.remove_recent(path)
                self._save_settings()
                self._rebuild_recent_menu()
            self.show_error("Cannot open project", err)
            return False
        try:
            recovered = self.autosaver.offer_recovery(path)
        except CoartError as err:
            self.show_error("Cannot recover", err)  # the saved project opens instead
            recovered = None
        if recovered is not None:
            recovered.read_only = project.read_only
        self.set_project(recovered or project, unsaved=recovered is not None)
        self._remember_recent(path)
        self.statusBar().showMessage(f"Opened {path}" + (" read-only" if holder else ""), 5000)
        return True

    def open_project_dialog(self) -> None:
        path = self.dialogs.open_project_path(self, self.settings.last_folder)
        if path is not None:
            self.open_project(path)

    def open_demo(self) -> bool:
        """Build the bundled demo project if needed (behind a progress dialog) and open it."""
        from app.main import build_demo_project
        path = build_demo_project(self)
        return path is not None and self.open_project(path)

    def new_project(self) -> None:
        if not self.maybe_save_changes():
            return
        video = self.dialogs.open_file(self, "Calibration video for the new project", VIDEO_FILTER)
        if video is None:
            return
        registration = self.dialogs.choose_registration(self)
        if registration is None:
            return
        target = self.dialogs.save_project_path(self, str(video.with_suffix(PROJECT_SUFFIX)))
        if target is None:
            return
        from model.project import Project
        # Always created: when the neutral frame's LEDs are not found, Capture asks for them.
        worker = Worker(Project.create, target, video, registration=registration, callbacks=False,
                        require_leds=False)
        worker.signals.returned.connect(while_alive(
                self, lambda project: self._on_created(project, target)))
        worker.signals.errored.connect(while_alive(
                self, lambda err: self.show_exception("Cannot create project", err)))
        run_with_progress(worker, f"Creating {target.name}", self)

    def _on_created(self, project: Any, path: Path) -> None:
        self.set_project(project)
        self._remember_recent(path)
        if getattr(project, "led_reference", None) is None and "capture" in self.pages:
            self.show_page("capture")
            self.pages["capture"].ask_for_leds()

    def save(self) -> bool:
        if self.project is None:
            return False
        if getattr(self.project, "path", None) is None:
            return self.save_as()
        return self._save_to(None)

    def save_as(self) -> bool:
        if self.project is None:
            return False
        target = self.dialogs.save_project_path(self, self.project_name() + PROJECT_SUFFIX)
        return target is not None and self._save_to(target)

    def _save_to(self, target: Path | None) -> bool:
        QGuiApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
        try:
            self.project.save(target)
        except CoartError as err:
            self.show_error("Save failed", err)  # the document stays unsaved
            return False
        finally:
            QGuiApplication.restoreOverrideCursor()
        self._mark_saved()
        self._remember_recent(Path(self.project.path))
        self.statusBar().showMessage(f"Saved {self.project.path}", 5000)
        return True

    def maybe_save_changes(self) -> bool:
        """Ask Save/Discard/Cancel when there are unsaved changes; False means stay."""
        if not self.is_dirty():
            return True
        answer = self.dialogs.ask_save_changes(self, self.project_name())
        if answer == "save":
            return self.save()
        if answer == "discard":
            self.autosaver.discard_recovery()
            return True
        return False

    def import_labels(self) -> None:
        from model.labels import Labels
        self._import_document("labels", "Import labels", LABELS_FILTER, Labels.load)

    def import_template(self) -> None:
        from model.regions import Template
        self._import_document("template", "Import CR template", TEMPLATE_FILTER, Template.load)

    def _import_document(self, attribute: str, title: str, file_filter: str,
                         load: Callable[[Path], Any]) -> None:
        """Replace project.<attribute> with a loaded file, as one undoable command."""
        path = self.dialogs.open_file(self, title, file_filter)
        if path is None:
            return
        try:
            new = load(path)
        except CoartError as err:
            self.show_error(title, err)
            return
        self.undo_stack.push(self._replace_command(attribute, new, f"{title} {path.name}"))

    def _replace_command(self, attribute: str, new: Any, text: str):
        """One undoable command replacing the labels or the template through the model's rule
        (a loaded template keeps the models of the CRs it leaves unchanged)."""
        if attribute == "template":
            from app.pages.regions_commands import TemplateEditCommand
            return TemplateEditCommand(self.project, new, text)
        from app.pages.labels_commands import LabelsEditCommand
        return LabelsEditCommand(self.project, new, text)

    def export_labels(self) -> None:
        if self.project.labels is None:
            self.show_error("Export labels", CoartError("the project has no labels yet"))
            return
        self._export_document(self.project.labels, "Export labels", LABELS_FILTER)

    def export_template(self) -> None:
        self._export_document(self.project.template, "Export CR template", TEMPLATE_FILTER)

    def _export_document(self, document: Any, title: str, file_filter: str) -> None:
        path = self.dialogs.save_file(self, title, file_filter)
        if path is None:
            return
        try:
            document.save(path)
        except (CoartError, OSError) as err:
            self.show_error(title, err)
            return
        self.statusBar().showMessage(f"Wrote {path}", 5000)

    def show_error(self, title: str, err: BaseException) -> None:
        """One message box for one model error; also noted in the status bar."""
        self.statusBar().showMessage(f"{title}: {err}", 10000)
        self.dialogs.show_error(self, title, str(err))

    def show_exception(self, title: str, err: BaseException) -> None:
        """A model error in one message box; anything else is a bug for the crash handler."""
        if isinstance(err, CoartError):
            self.show_error(title, err)
        else:
            sys.excepthook(type(err), err, err.__traceback__)

    # -- help -------------------------------------------------------------------------------
    def show_shortcuts(self) -> None:
        from app.help import shortcuts_dialog
        self._help_window = shortcuts_dialog(self, self.actions)
        self._help_window.show()

    def show_walkthrough(self, which: str | None = None) -> None:
        """The README's walkthroughs; `which` ("technician", "artist") scrolls to that one."""
        from app.help import walkthrough_dialog
        self._help_window = walkthrough_dialog(self, which)
        self._help_window.show()

    def show_about(self) -> None:
        from app.help import about_text
        box = QMessageBox(QMessageBox.Icon.NoIcon, f"About {APP_NAME}", about_text(), parent=self)
        box.setObjectName("aboutBox")
        box.open()
        self._help_window = box

    # -- recent files and geometry ----------------------------------------------------------
    def _remember_recent(self, path: Path) -> None:
        self.settings.add_recent(path)
        self.settings.last_folder = str(Path(path).parent)
        self._save_settings()
        self._rebuild_recent_menu()

    def _rebuild_recent_menu(self) -> None:
        menu = self.actions.recent_menu
        menu.clear()
        for path in self.settings.recent_files:
            action = menu.addAction(path)
            action.triggered.connect(lambda _checked=False, p=path: self.open_project(p))
        menu.setEnabled(not menu.isEmpty())
        if hasattr(self, "start_screen") and self.start_screen_shown():
            self.start_screen.set_recent(self.settings.recent_files)

    def _restore_geometry(self) -> None:
        geometry, state = self.settings.window_geometry, self.settings.window_state
        if not (geometry and self.restoreGeometry(QByteArray(geometry))):
            self.resize(1280, 800)
        if state:
            self.restoreState(QByteArray(state))

    def _store_window_settings(self) -> None:
        self.settings.window_geometry = bytes(self.saveGeometry().data())
        self.settings.window_state = bytes(self.saveState().data())
        self.settings.last_page = self.current_page_key() or self.settings.last_page
        self._save_settings()

    def _save_settings(self) -> None:
        try:
            save_settings(self.settings)
        except CoartError as err:  # settings are a convenience: say so, never block the work
            self.statusBar().showMessage(str(err), 10000)

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self.maybe_save_changes():
            event.ignore()
            return
        self.autosaver.stop()
        self.autosaver.discard_recovery()
        self._store_window_settings()
        event.accept()
