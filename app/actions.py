"""The window's menu actions with their standard shortcuts (QKeySequence.StandardKey, so each
platform gets its own: Ctrl+Z / Ctrl+Shift+Z here, Cmd+Z on macOS).

Actions only trigger the window's slots; what they do lives in app.window.MainWindow.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from PySide6.QtGui import QAction, QIcon, QKeySequence, QUndoStack
from PySide6.QtWidgets import QMainWindow, QMenu, QMenuBar, QStyle

ICON_DIR = Path(__file__).resolve().parents[1] / "resources" / "icons"
StandardKey = QKeySequence.StandardKey


def resource_icon(name: str) -> QIcon:
    return QIcon(str(ICON_DIR / f"{name}.svg"))


@dataclass
class WindowActions:
    new: QAction
    open: QAction
    save: QAction
    save_as: QAction
    import_labels: QAction
    export_labels: QAction
    import_template: QAction
    export_template: QAction
    quit: QAction
    undo: QAction
    redo: QAction
    history: QAction
    recent_menu: QMenu
    shortcuts: QAction
    start_screen: QAction
    walkthrough: QAction
    about: QAction

    def project_actions(self) -> tuple[QAction, ...]:
        """Actions that need an open project."""
        return (self.save, self.save_as, self.import_labels, self.export_labels,
                self.import_template, self.export_template)


def _action(window: QMainWindow, text: str, slot: Callable[[], object], *,
            shortcut: StandardKey | str | None = None, tip: str = "",
            icon: QIcon | None = None) -> QAction:
    action = QAction(text, window)
    if shortcut is not None:
        action.setShortcut(QKeySequence(shortcut))
    if icon is not None:
        action.setIcon(icon)
    action.setStatusTip(tip)
    action.triggered.connect(lambda _checked=False: slot())
    return action


def create_actions(window, undo_stack: QUndoStack, toggle_history: QAction) -> WindowActions:
    """Actions wired to `window`'s slots; undo/redo come from the stack so their text names the
    command ("Undo Move CR5") and they enable themselves."""
    style = window.style()
    undo = undo_stack.createUndoAction(window, "&Undo")
    undo.setShortcut(QKeySequence(StandardKey.Undo))
    undo.setIcon(resource_icon("undo"))
    # The window's own slots switch to the step's page and name it in the status bar.
    undo.triggered.disconnect()
    undo.triggered.connect(lambda _checked=False: window.undo_step())
    redo = undo_stack.createRedoAction(window, "&Redo")
    # Redo's standard key is Ctrl+Y on some platforms; keep Ctrl+Shift+Z working everywhere.
    redo.setShortcuts(_unique([QKeySequence(StandardKey.Redo), QKeySequence("Ctrl+Shift+Z")]))
    redo.setIcon(resource_icon("redo"))
    redo.triggered.disconnect()
    redo.triggered.connect(lambda _checked=False: window.redo_step())
    toggle_history.setText("&History")
    toggle_history.setShortcut(QKeySequence("Ctrl+H"))
    toggle_history.setStatusTip("Show the list of edits; click one to go back to it")

    return WindowActions(
        new=_action(window, "&New Project…", window.new_project, shortcut=StandardKey.New,
                    tip="Create a project from a calibration video",
                    icon=style.standardIcon(QStyle.StandardPixmap.SP_FileIcon)),
        open=_action(window, "&Open Project…", window.open_project_dialog,
                     shortcut=StandardKey.Open, tip="Open a .coart project folder",
                     icon=style.standardIcon(QStyle.StandardPixmap.SP_DirOpenIcon)),
        save=_action(window, "&Save", window.save, shortcut=StandardKey.Save,
                     tip="Save the project", icon=resource_icon("save")),
        save_as=_action(window, "Save &As…", window.save_as, shortcut=StandardKey.SaveAs,
                        tip="Save the project under a new folder"),
        import_labels=_action(window, "Import &Labels…", window.import_labels,
                              tip="Replace the segments with a labels.json"),
        export_labels=_action(window, "Export L&abels…", window.export_labels,
                              tip="Write the segments to a labels.json"),
        import_template=_action(window, "Import CR &Template…", window.import_template,
                                tip="Replace the co-articulation regions with a regions.json"),
        export_template=_action(window, "Export CR T&emplate…", window.export_template,
                                tip="Write the co-articulation regions to a regions.json"),
        quit=_quit_action(window),
        undo=undo, redo=redo, history=toggle_history,
        recent_menu=QMenu("Open &Recent", window),
        start_screen=_action(window, "Start Scree&n", window.show_start_screen,
                             tip="Recent projects, New, Open, the demo and the walkthroughs"),
        shortcuts=_action(window, "&Keyboard Shortcuts…", window.show_shortcuts,
                          shortcut="Ctrl+/", tip="Every keyboard shortcut of the studio"),
        walkthrough=_action(window, "&Walkthroughs…", window.show_walkthrough,
                            shortcut=StandardKey.HelpContents,
                            tip="The README's technician and artist walkthroughs"),
        about=_action(window, "&About CoArt Studio", window.show_about,
                      tip="Version of the studio and of the libraries it runs on"),
    )


def _quit_action(window: QMainWindow) -> QAction:
    action = _action(window, "&Quit", window.close, tip="Close the studio")
    # StandardKey.Quit is empty on some Linux desktops; Ctrl+Q is what users expect there.
    action.setShortcuts(_unique([QKeySequence(StandardKey.Quit), QKeySequence("Ctrl+Q")]))
    return action


def _unique(sequences: list[QKeySequence]) -> list[QKeySequence]:
    seen: list[QKeySequence] = []
    for seq in sequences:
        if not seq.isEmpty() and seq not in seen:
            seen.append(seq)
    return seen


def build_menus(menubar: QMenuBar, actions: WindowActions) -> None:
    file_menu = menubar.addMenu("&File")
    file_menu.addActions([actions.new, actions.open])
    file_menu.addMenu(actions.recent_menu)
    file_menu.addAction(actions.start_screen)
    file_menu.addSeparator()
    file_menu.addActions([actions.save, actions.save_as])
    file_menu.addSeparator()
    file_menu.addActions([actions.import_labels, actions.export_labels])
    file_menu.addActions([actions.import_template, actions.export_template])
    file_menu.addSeparator()
    file_menu.addAction(actions.quit)

    edit_menu = menubar.addMenu("&Edit")
    edit_menu.addActions([actions.undo, actions.redo])
    edit_menu.addSeparator()
    edit_menu.addAction(actions.history)

    help_menu = menubar.addMenu("&Help")
    help_menu.addActions([actions.walkthrough, actions.shortcuts])
    help_menu.addSeparator()
    help_menu.addAction(actions.about)
