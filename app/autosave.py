"""Autosave and recovery on the GUI side (issue 3); the files themselves are model.recovery's.

While the document is unsaved, a QTimer writes a recovery copy into the per-user data folder
(never the project folder). A failed autosave warns once in the status bar and editing goes on;
the warning comes back only after an autosave has succeeded again. A clean save or close
discards the copy. When a project is opened, a newer recovery copy of it is offered:
Recover / Discard / Later ("later" keeps the copy for next time).

The question is asked through `prompt(parent, found) -> "recover" | "discard" | "later"`, so
tests answer it without a modal dialog. `store` is the module that writes and finds the copies,
model.recovery unless given.
"""
from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Callable

from PySide6.QtCore import QObject, QTimer, Signal, Slot
from PySide6.QtWidgets import QMessageBox, QWidget

from model.errors import CoartError

RecoveryPrompt = Callable[[QWidget, Any], str]
DEFAULT_INTERVAL_S = 120.0


def ask_recovery(parent: QWidget, found: Any) -> str:
    """The product's prompt: a message box with Recover / Discard / Later."""
    name = f"“{Path(found.project_path).stem}”" if found.project_path else "an untitled project"
    why = "saved when the studio stopped on an error" if found.kind == "emergency" else "autosaved"
    box = QMessageBox(QMessageBox.Icon.Question, "Recover unsaved work?",
                      f"A recovery copy of {name}, {why} at {found.saved_at:%Y-%m-%d %H:%M}, "
                      "is newer than the saved project.", parent=parent)
    box.setInformativeText("Recover opens the copy (save it to keep it); Discard deletes it; "
                           "Later asks again next time.")
    recover = box.addButton("Recover", QMessageBox.ButtonRole.AcceptRole)
    discard = box.addButton("Discard", QMessageBox.ButtonRole.DestructiveRole)
    box.addButton("Later", QMessageBox.ButtonRole.RejectRole)
    box.setDefaultButton(recover)
    box.exec()
    clicked = box.clickedButton()
    return "recover" if clicked is recover else "discard" if clicked is discard else "later"


class Autosaver(QObject):
    """Writes recovery copies of `get_project()` every `interval_s` while `is_dirty()`."""

    warning = Signal(str)   # one line for the status bar
    saved = Signal(object)  # the recovery copy's path

    def __init__(self, parent: QWidget, *, get_project: Callable[[], Any],
                 is_dirty: Callable[[], bool], interval_s: float = DEFAULT_INTERVAL_S,
                 prompt: RecoveryPrompt | None = None, store: Any = None):
        super().__init__(parent)
        self.store = store or importlib.import_module("model.recovery")
        self._window = parent
        self._get_project = get_project
        self._is_dirty = is_dirty
        self._prompt = prompt or ask_recovery
        self._warned = False
        self._kept_for_later = False
        self.interval_s = interval_s
        self.timer = QTimer(self)
        self.timer.setInterval(max(1, int(interval_s * 1000)))
        self.timer.timeout.connect(self.autosave_now)

    def restart(self) -> None:
        """(Re)start the timer for a newly shown document; an interval of 0 means no autosave."""
        self._warned = False
        if self.interval_s > 0:
            self.timer.start()

    def stop(self) -> None:
        self.timer.stop()

    @Slot()
    def autosave_now(self) -> bool:
        """Write a recovery copy if the document is unsaved; True if one was written."""
        project = self._get_project()
        if project is None or not self._is_dirty():
            return False
        try:
            path = self.store.write_recovery(project)
        except CoartError as err:  # model.recovery turns every I/O failure into RecoveryError
            if not self._warned:
                self._warned = True
                self.warning.emit(f"Autosave failed ({err}); your work is only in memory — "
                                  "save it when you can.")
            return False
        self._warned = False
        self._kept_for_later = False  # the copy now holds this session's work
        self.saved.emit(path)
        return True

    def discard_recovery(self, *, saved: bool = False) -> None:
        """The document is saved (`saved`) or closed clean: its recovery copy goes — unless the
        user chose Later for it and nothing has replaced it since."""
        project = self._get_project()
        if project is None or (self._kept_for_later and not saved):
            return
        self._kept_for_later = False
        self.store.discard(project)

    def offer_recovery(self, project_path: Path) -> Any:
        """Ask about a recovery copy of `project_path` newer than the project; return the
        recovered project if the user chose Recover, else None. A copy that cannot be opened
        raises ProjectLoadError (the saved project is still there)."""
        found = self.store.find_recovery(project_path)
        if found is None:
            return None
        answer = self._prompt(self._window, found)
        if answer == "recover":
            return self.store.load_recovery(found)
        if answer == "discard":
            self.store.discard_found(found)
        else:
            self._kept_for_later = True
        return None
