"""The interface every studio page implements, so the main window can host any of them.

The window calls `set_project(project, undo_stack)` whenever the document changes (open, new,
recover). The page then subscribes to the document's change events (model.events) and calls
`refresh()` when something it shows (`aspects`) changed: at once when it is on screen, else
when it is next shown, so an edit costs the time of the visible page only. `needs()` is read
after each change for the page's badge in the sidebar.
"""
from __future__ import annotations

from typing import Any

from PySide6.QtCore import Signal
from PySide6.QtGui import QUndoStack
from PySide6.QtWidgets import QWidget
from shiboken6 import isValid

from model.events import ASPECTS


class Page(QWidget):
    """Base of the six pages. Subclasses set `title` and override refresh(), needs() and,
    where useful, on_activated()."""

    title: str = ""
    # The document aspects (model.events.ASPECTS) this page shows; a change of another one
    # does not refresh it.
    aspects: frozenset[str] = ASPECTS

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
        self._pending: set[str] = set()   # aspects that changed while the page was hidden

    @property
    def stale(self) -> bool:
        return bool(self._pending)

    def set_project(self, project: Any, undo_stack: QUndoStack) -> None:
        """Show `project`; every edit goes through `undo_stack`. Subclasses that override call
        super() first."""
        events = getattr(self.project, "events", None)
        if events is not None:
            events.disconnect(self._on_document_changed)
        self.project = project
        self.undo_stack = undo_stack
        events = getattr(project, "events", None)
        if events is not None:
            events.connect(self._on_document_changed)
        self._pending.clear()
        self.refresh()

    def _on_document_changed(self, aspects: frozenset) -> None:
        if not isValid(self):   # the page is gone (its window closed): stop listening
            self.project.events.disconnect(self._on_document_changed)
            return
        relevant = aspects & self.aspects
        if relevant:
            self.invalidate(relevant)

    def invalidate(self, aspects=ASPECTS) -> None:
        """`aspects` of what the page shows changed: refresh now if on screen, else when next
        shown."""
        self._pending |= set(aspects)
        if self.isVisible():
            self._refresh_pending()

    def _refresh_pending(self) -> None:
        pending, self._pending = frozenset(self._pending), set()
        self.refresh_for(pending)

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if self._pending:
            self._refresh_pending()

    def refresh_for(self, aspects: frozenset) -> None:
        """Bring the widgets up to date after `aspects` changed; a page that can update part
        of itself overrides this (the default refreshes everything)."""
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
