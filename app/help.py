"""The Help menu's windows: the keyboard shortcuts, the README's walkthroughs, About with the
versions of the studio and of the libraries it runs on (app.version)."""
from __future__ import annotations

from pathlib import Path

from app.version import library_versions, studio_version

README = Path(__file__).resolve().parents[1] / "README.md"

# Keys the pages handle themselves (their widgets' key handlers), beside the menu actions.
PAGE_SHORTCUTS: tuple[tuple[str, str, str], ...] = (
    ("Capture", "Space", "Play / pause the video"),
    ("Capture", "← / →", "Previous / next frame (a focused slider moves instead)"),
    ("Regions", "Delete / Backspace", "Delete the selected vertex"),
    ("Regions", "Enter / Escape", "Close / cancel the polygon being drawn"),
    ("Character", "B", "Brush"),
    ("Character", "E", "Eraser"),
    ("Character", "I", "Colour picker"),
    ("Character", "[ / ]", "Smaller / larger brush"),
    ("Character", "Space (hold)", "Pan the canvas"),
    ("Character", "Escape", "Cancel the stroke"),
    ("Perform", "Space", "Play / pause"),
    ("Perform", "Ctrl+R", "Record / stop recording a take"),
    ("Perform", "Escape", "Leave the full-screen output"),
)


def action_shortcuts(actions) -> list[tuple[str, str, str]]:
    """(where, keys, what) for every window action that has a shortcut."""
    from PySide6.QtGui import QAction, QKeySequence
    rows = []
    for action in vars(actions).values():
        if isinstance(action, QAction) and action.shortcuts():
            keys = " / ".join(s.toString(QKeySequence.SequenceFormat.NativeText)
                              for s in action.shortcuts())
            rows.append(("Everywhere", keys, action.text().replace("&", "").rstrip("…")))
    return rows


def shortcuts_dialog(parent, actions):
    """A non-modal table of every shortcut: the menus' first, then each page's."""
    from PySide6.QtWidgets import (QAbstractItemView, QDialog, QDialogButtonBox, QHeaderView,
                                   QTableWidget, QTableWidgetItem, QVBoxLayout)
    rows = action_shortcuts(actions) + list(PAGE_SHORTCUTS)
    dialog = QDialog(parent)
    dialog.setObjectName("shortcutsDialog")
    dialog.setWindowTitle("Keyboard shortcuts")
    table = QTableWidget(len(rows), 3, dialog)
    table.setObjectName("shortcutsTable")
    table.setHorizontalHeaderLabels(["Where", "Keys", "Does"])
    table.verticalHeader().hide()
    table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
    for row, cells in enumerate(rows):
        for column, text in enumerate(cells):
            table.setItem(row, column, QTableWidgetItem(text))
    table.horizontalHeader().setSectionResizeMode(2, QHeaderView.ResizeMode.Stretch)
    table.resizeColumnsToContents()
    buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close, parent=dialog)
    buttons.rejected.connect(dialog.close)
    layout = QVBoxLayout(dialog)
    layout.addWidget(table)
    layout.addWidget(buttons)
    dialog.resize(560, 520)
    return dialog


WALKTHROUGH_HEADINGS = {"technician": "The studio: from a fresh video to trained regions",
                        "artist": "The studio: the puppet"}


def walkthrough_dialog(parent, which: str | None = None):
    """The README (its walkthroughs) in a browser window, scrolled to `which` if given."""
    from PySide6.QtWidgets import QDialog, QTextBrowser, QVBoxLayout
    dialog = QDialog(parent)
    dialog.setObjectName("walkthroughDialog")
    dialog.setWindowTitle("Walkthroughs — CoArt Studio")
    browser = QTextBrowser(dialog)
    browser.setObjectName("walkthroughText")
    browser.setOpenExternalLinks(True)
    try:
        browser.setMarkdown(README.read_text(encoding="utf-8"))
    except OSError:
        browser.setPlainText(f"The README is missing ({README}).")
    if which in WALKTHROUGH_HEADINGS and browser.find(WALKTHROUGH_HEADINGS[which]):
        cursor = browser.textCursor()
        cursor.clearSelection()
        browser.setTextCursor(cursor)
    layout = QVBoxLayout(dialog)
    layout.addWidget(browser)
    dialog.resize(760, 640)
    return dialog


def about_text() -> str:
    versions = "".join(f"<tr><td>{name}</td><td>{version}</td></tr>"
                       for name, version in library_versions().items())
    return (f"<h3>CoArt Studio {studio_version()}</h3>"
            "<p>An actor's face performance drives a flip-book 2D character.</p>"
            f"<table>{versions}</table>")
