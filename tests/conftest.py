"""Shared test setup: Qt offscreen, and every per-user folder (cache, data, config) redirected to a
fresh temporary folder for the session, so no test reads or writes the user's real folders."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

# Set before anything imports Qt or model.settings: both read the environment once.
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
_SESSION_HOME = Path(tempfile.mkdtemp(prefix="coart-tests-"))
for _var, _sub in (("COART_CACHE_DIR", "cache"), ("COART_DATA_DIR", "data"),
                   ("COART_CONFIG_DIR", "config")):
    os.environ[_var] = str(_SESSION_HOME / _sub)
    (_SESSION_HOME / _sub).mkdir()


# ---- no test may wait for a person -----------------------------------------------------------
# A modal dialog nobody answers would block the suite in Qt's event loop, where pytest-timeout's
# signal cannot reach it. Every modal exec() gets a watchdog that closes the dialog after a while
# and fails the run; the static convenience dialogs (which cannot be watched) answer at once.
MODAL_WATCHDOG_MS = 15_000
unanswered_dialogs: list[str] = []


def _describe(dialog) -> str:
    text = dialog.text() if hasattr(dialog, "text") else ""
    return f"{type(dialog).__name__} {dialog.windowTitle()!r} {text!r}"


def _install_dialog_guards() -> None:
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QDialog, QFileDialog, QMessageBox

    def watched(original):
        def exec_with_watchdog(self, *args, **kwargs):
            timer = QTimer(self)
            timer.setSingleShot(True)

            def give_up():
                unanswered_dialogs.append(_describe(self))
                self.reject()
            timer.timeout.connect(give_up)
            timer.start(MODAL_WATCHDOG_MS)
            try:
                return original(self, *args, **kwargs)
            finally:
                timer.stop()
        return exec_with_watchdog

    QDialog.exec = watched(QDialog.exec)
    QMessageBox.exec = watched(QMessageBox.exec)
    for name in ("critical", "warning", "information", "question"):
        setattr(QMessageBox, name, staticmethod(
            lambda *args, _name=name, **kwargs: QMessageBox.StandardButton.NoButton))
    for name in ("getOpenFileName", "getSaveFileName"):
        setattr(QFileDialog, name, staticmethod(lambda *args, **kwargs: ("", "")))
    QFileDialog.getExistingDirectory = staticmethod(lambda *args, **kwargs: "")


_install_dialog_guards()


def pytest_sessionfinish(session, exitstatus):
    if unanswered_dialogs:
        print("\nmodal dialogs that no test answered (closed by the watchdog):", *unanswered_dialogs,
              sep="\n  ")
        session.exitstatus = 1
