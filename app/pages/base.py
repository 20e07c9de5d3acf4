"""The interface every studio page implements, so the main window can host any of them.

The window calls `set_project(project, undo_stack)` whenever the document changes (open, new,
recover) and `refresh()` whenever the project changed under the page: an undo-stack step (every
edit on every page is a command), or a change made outside the stack that a page announced with
`announce_project_modified()` (e.g. training finished). `needs()` is read after each refresh for
the page's badge in the sidebar.
"""
from __future__ import annotations

from typing import Any

from PySide6.QtCore import Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QWidget


class Page(QWidget):
    """Base of the six pages. Subclasses set `title` and override refresh(), needs() and,
    where useful, on_activated()."""

    title: str = ""

    # The page changed the project without an undo command (training results, a recording):
    # the window marks the document unsaved and refreshes every page.
    project_modified = Signal()
    # The page's own state changed what needs() returns (without the project changing).
    needs_changed = Signal()
    # A line for the window's status bar.
    status_message = Signal(str)
    # (title, exception): the window shows a model error in one message box; any other
    # exception is a bug and goes to the crash handler (emergency copy first).
    error_raised = Signal(str, object)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.project: Any = None
        self.undo_stack: QUndoStack | None = None

    def set_project(self, project: Any, undo_stack: QUndoStack) -> None:
        """Show `project`; every edit goes through `undo_stack`. Subclasses that override call
        super() first."""
        self.project = project
        self.undo_stack = undo_stack
        self.refresh()

    def refresh(self) -> None:
        """Bring the widgets up to date with self.project (called after every change)."""

    def needs(self) -> str | None:
        """What this page still needs before the workflow can go on, e.g. "3 CRs untrained";
        None when it has what it needs."""
        return None

    def on_activated(self) -> None:
        """The user switched to this page."""

    def announce_project_modified(self) -> None:
        self.project_modified.emit()

    def report_error(self, title: str, err: BaseException) -> None:
        """For a worker's `errored` or a caught CoartError: shown by the window."""
        self.error_raised.emit(title, err)
