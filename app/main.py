"""Start the studio: QApplication, style sheet, settings, the project (or the bundled demo), the
page, the crash handler — and, for documentation and checks, an offscreen screenshot.

Called by app/cli.py as run_gui(project=, demo=, page=, screenshot=) -> exit code.
"""
from __future__ import annotations

import sys
import traceback
from pathlib import Path
from types import TracebackType
from typing import Any

import shiboken6
from PySide6.QtCore import QElapsedTimer, QEventLoop, QTimer
from PySide6.QtWidgets import QApplication, QMessageBox

from app.window import APP_NAME, Dialogs, MainWindow
from app.workers import Worker, run_with_progress
from model.errors import CoartError
from model.settings import load_settings

STYLE_SHEET = Path(__file__).resolve().parents[1] / "resources" / "style.qss"
# Long enough for queued layout, pyqtgraph's deferred range updates and first paints.
SCREENSHOT_SETTLE_MS = 400
# A page's background work (motion energy, thumbnails) is waited for up to this long, so the
# picture shows its result rather than a progress bar.
SCREENSHOT_WORK_TIMEOUT_MS = 60_000
POLL_MS = 50
EXIT_OK, EXIT_ERROR = 0, 1


def create_application(argv: list[str] | None = None) -> QApplication:
    app = QApplication.instance() or QApplication(argv if argv is not None else sys.argv[:1])
    app.setApplicationName(APP_NAME)
    app.setOrganizationName("CoArt")
    app.setApplicationDisplayName(APP_NAME)
    app.setStyle("Fusion")  # the style sheet is written against Fusion's metrics
    app.setPalette(dark_palette())  # widgets that paint with the palette (the state grid)
    app.setStyleSheet(STYLE_SHEET.read_text(encoding="utf-8"))
    return app


def dark_palette():
    """The style sheet's greys as a palette, for widgets that paint themselves."""
    from PySide6.QtGui import QColor, QPalette
    palette = QPalette()
    roles = QPalette.ColorRole
    for role, colour in ((roles.Window, "#2b2d31"), (roles.WindowText, "#e6e6e6"),
                         (roles.Base, "#232428"), (roles.AlternateBase, "#282a2e"),
                         (roles.Text, "#e6e6e6"), (roles.Button, "#3a3d43"),
                         (roles.ButtonText, "#e6e6e6"), (roles.Highlight, "#3d6fb6"),
                         (roles.HighlightedText, "#ffffff"), (roles.ToolTipBase, "#1f2023"),
                         (roles.ToolTipText, "#e6e6e6"), (roles.PlaceholderText, "#8a8d93")):
        palette.setColor(role, QColor(colour))
    palette.setColor(QPalette.ColorGroup.Disabled, roles.Text, QColor("#777777"))
    palette.setColor(QPalette.ColorGroup.Disabled, roles.WindowText, QColor("#777777"))
    palette.setColor(QPalette.ColorGroup.Disabled, roles.ButtonText, QColor("#777777"))
    return palette


class ScreenshotDialogs(Dialogs):
    """For --screenshot: nobody is there to answer, so errors go to stderr (and still fail the
    run) instead of blocking on a message box."""

    def show_error(self, parent, title: str, message: str) -> None:
        print(f"coart: error: {title}: {message}", file=sys.stderr)


def keep_recovery_for_later(parent, found) -> str:
    return "later"


def build_demo_project(parent=None) -> Path | None:
    """Run model.demo_project.ensure_demo_project in a worker behind a progress dialog; the
    event loop keeps running. Returns the project path, or None if cancelled or failed."""
    from model.demo_project import ensure_demo_project
    outcome: dict[str, Any] = {}
    loop = QEventLoop()
    worker = Worker(ensure_demo_project)
    worker.signals.returned.connect(lambda path: outcome.update(path=Path(path)))
    worker.signals.errored.connect(lambda err: outcome.update(error=err))
    worker.signals.finished.connect(loop.quit)
    dialog = run_with_progress(worker, "Preparing the demo project", parent)
    loop.exec()
    dialog.deleteLater()
    if "error" in outcome:
        QMessageBox.critical(parent, APP_NAME, f"Could not build the demo project: {outcome['error']}")
    return outcome.get("path")


def install_excepthook(window: MainWindow) -> None:
    """An uncaught exception in a slot writes an emergency recovery copy, then says so."""
    def hook(exc_type: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        traceback.print_exception(exc_type, exc, tb, file=sys.stderr)
        if not shiboken6.isValid(window):  # during shutdown: nothing left to save or show
            return
        unsaved = window.is_dirty()
        # Nothing unsaved, nothing to recover: a copy would make the next start offer work
        # that does not exist.
        saved_to = write_emergency_copy(window.autosaver.store, window.project) if unsaved else None
        details = "".join(traceback.format_exception(exc_type, exc, tb))
        box = QMessageBox(QMessageBox.Icon.Critical, APP_NAME,
                          f"Something went wrong inside the studio: {exc}", parent=window)
        if not unsaved:
            box.setInformativeText("Nothing was unsaved, so no emergency copy was needed.")
        else:
            box.setInformativeText(f"An emergency copy of your work was saved to {saved_to}."
                                   if saved_to else "No emergency copy could be written.")
        box.setDetailedText(details)
        box.open()  # not exec(): the hook must return to the running event loop
    sys.excepthook = hook


def write_emergency_copy(store: Any, project: Any) -> Path | None:
    """`store.write_emergency(project)` (store: model.recovery), never raising."""
    if project is None:
        return None
    try:
        return Path(store.write_emergency(project))
    except Exception as err:  # the crash handler must never raise in turn
        print(f"coart: emergency copy failed: {err}", file=sys.stderr)
        return None


def run_event_loop_for(ms: int) -> None:
    loop = QEventLoop()
    QTimer.singleShot(ms, loop.quit)
    loop.exec()


def wait_for_background_work(timeout_ms: int) -> None:
    clock = QElapsedTimer()
    clock.start()
    while Worker.running_count() and clock.elapsed() < timeout_ms:
        run_event_loop_for(POLL_MS)


def grab_screenshot(window: MainWindow, out: str | Path) -> bool:
    """Let the pages' background work finish and layout settle (queued events, deferred
    updates), then save the window as PNG."""
    wait_for_background_work(SCREENSHOT_WORK_TIMEOUT_MS)
    run_event_loop_for(SCREENSHOT_SETTLE_MS)
    QApplication.processEvents()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return window.grab().save(str(out))


START_PAGE = "start"      # --page start: the start screen (recent projects, New, Open, demo)


def open_start_project(window: MainWindow, project: str | None, demo: bool) -> bool:
    """The project from the command line; else the demo on --demo; else the last project
    (offering its recovery copy if the last session ended badly); else, on first launch or
    when the last project is gone, the start screen (False: nothing opened)."""
    if project:
        return window.open_project(project)
    last = next((p for p in window.settings.recent_files if Path(p).is_dir()), None)
    if last and not demo:
        return window.open_project(last)
    if not demo:
        window.show_start_screen()
        return False
    return window.open_demo()


def start_demo_performance(window: MainWindow) -> None:
    """`make demo`: the Perform page playing the demo performance with the cartoon."""
    from model.demo_project import BUNDLED_CHARACTER
    window.show_page("perform")
    perform = window.pages["perform"]
    perform.select_character(f"project:{BUNDLED_CHARACTER}")
    perform.play()


def run_gui(project: str | None = None, demo: bool = False, page: str | None = None,
            screenshot: str | None = None, size: tuple[int, int] | None = None) -> int:
    app = create_application()
    try:
        if screenshot:
            window = MainWindow(load_settings(), dialogs=ScreenshotDialogs(),
                                recovery_prompt=keep_recovery_for_later)
        else:
            window = MainWindow(load_settings())
    except CoartError as err:
        print(f"coart: error: {err}", file=sys.stderr)
        return EXIT_ERROR
    install_excepthook(window)
    app.aboutToQuit.connect(Worker.stop_all)
    if size is not None:
        window.resize(*size)
    window.show()
    try:
        return show_and_run(app, window, project, demo, page, screenshot)
    finally:
        Worker.stop_all()
        sys.excepthook = sys.__excepthook__


def show_and_run(app: QApplication, window: MainWindow, project: str | None, demo: bool,
                 page: str | None, screenshot: str | None) -> int:
    if page == START_PAGE and not project and not demo:
        window.show_start_screen()          # the start screen itself, whatever was open last
        opened, page = False, None
    else:
        opened = open_start_project(window, project, demo)
    if page:
        try:
            window.show_page(page)
        except KeyError as err:
            print(f"coart: error: {err.args[0]}", file=sys.stderr)
            return EXIT_ERROR
    if not screenshot:
        if demo and opened and not page:
            start_demo_performance(window)
        return app.exec()
    if not opened and project:
        return EXIT_ERROR
    saved = grab_screenshot(window, screenshot)
    window.autosaver.stop()
    window.hide()
    if not saved:
        print(f"coart: error: could not write {screenshot}", file=sys.stderr)
    return EXIT_OK if saved else EXIT_ERROR
