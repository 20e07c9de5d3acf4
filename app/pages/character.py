"""Character page: paint the puppet — the grid of CR states, a paint canvas, the CR rectangles.

Left, the grid of the character's states (region → muscle → level) with thumbnails and the fill
count per CR; select a state to paint it. Middle, the paint canvas (Krita keys: B brush,
E eraser, I picker or Ctrl-click, [ and ] size, wheel zoom, space/middle-drag pan; tablet
pressure, stroke smoothing) fitted to the state's rectangle, at the drawing's resolution, with onion
skins under the sample — the neutral drawing cut to the CR's rectangle, the actor's
pose-normalised training frame for that state (computed in a worker, cached), the
neighbouring level — each with its own opacity; or, on the second tab, each CR's rectangle on
the neutral drawing (drag to move/resize). "Neutral" puts the neutral drawing
itself on the canvas. Right, the panels (widgets/paint_panels.py, widgets/composite_panel.py):
the brush, the onion opacities, import (file, drag a file onto a grid cell, or paste) with scale
and offset, and the live composite you can drive: the selected state's intensity on a slider,
plus states pinned in other CRs.

A character's resolution is its own: New ▸ Blank asks for the drawing's size (default 1024 px
high, the template's aspect), and each CR's rectangle is mapped from the analysis frame onto
the drawing (model.character.scaled_template_rects; also "Reset from the template" on the
rectangles view).

Swap sets (issue 16 §1): above the grid, the panel choosing which samples the grid and canvas
edit — the base samples or a swap set (an alternative set for some CRs, e.g. "surprised" eyes,
shown while a swap trigger is held) — and creating, renaming, deleting sets and choosing their
CRs. While a set is shown the page edits it through `Character.swap_view` (the set seen as a
character), so painting, importing and clearing work as for base samples, each one undo step.

Characters: the project's own (``PROJECT/characters/``) and the bundled ones (copied into the
project when chosen); new (from an image or blank), duplicate, rename, populate from the
training video (a worker with progress and Cancel; populating over an existing character asks
first and is one undo step). Every edit is one undo command (app/pages/character_commands.py);
characters are a sub-document of the project, saved by File ▸ Save in the project's own
transaction.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import Qt, Slot
from PySide6.QtGui import QColor, QImage, QKeySequence, QShortcut
from PySide6.QtWidgets import (QApplication, QButtonGroup, QColorDialog, QDialog, QFileDialog,
                               QHBoxLayout, QInputDialog, QLabel, QMessageBox, QPushButton,
                               QSizePolicy, QSplitter, QStackedWidget, QTabWidget, QVBoxLayout,
                               QWidget)

from app.pages.base import Page
from app.pages.character_commands import (NEUTRAL_TARGET, CharacterLibrary, PaintStrokeCommand,
                                          SetRectCommand, SetSampleCommand, describe_target,
                                          library_for, target_image)
from app.pages.character_library import CharacterLibraryBar
from app.pages.character_swaps import CharacterSwapSets
from app.workers import Worker, while_alive
from model.character import Character, State, read_png_rgba, scaled_template_rects
from model.character_editing import actor_training_frame, neighbour_level, sample_for_import
from model.compositor import feather_of
from model.errors import CoartError
from widgets.canvas_size_dialog import CanvasSizeDialog
from widgets.common import CHECKED_BUTTON_STYLE
from widgets.composite_panel import LiveCompositePanel
from widgets.paint_canvas import PaintCanvas
from widgets.paint_panels import BrushPanel, ImportPanel, OnionPanel
from widgets.rect_editor import RectEditor
from widgets.state_grid import StateGrid
from widgets.swap_sets import SwapSetPanel

IMAGE_FILTER = "Images (*.png *.jpg *.jpeg *.bmp *.tif *.tiff);;All files (*)"
ONIONS = (("neutral", "Neutral drawing", 40, "Opacity of the neutral drawing under the sample"),
          ("actor", "Actor's training frame", 35,
           "Opacity of the actor's pose-normalised training frame for this state"),
          ("neighbour", "Neighbouring level", 25,
           "Opacity of the level below (else above), if painted"))


def qimage_to_rgba(image: QImage) -> np.ndarray:
    converted = image.convertToFormat(QImage.Format.Format_RGBA8888)
    h, w = converted.height(), converted.width()
    buffer = np.frombuffer(converted.constBits(), np.uint8, count=converted.sizeInBytes())
    return buffer.reshape(h, converted.bytesPerLine())[:, :w * 4].reshape(h, w, 4).copy()


class CharacterDialogs:
    """The questions the page asks (tests substitute answers)."""

    def ask_text(self, parent: QWidget, title: str, label: str, default: str) -> str | None:
        text, ok = QInputDialog.getText(parent, title, label, text=default)
        return text.strip() if ok and text.strip() else None

    def confirm(self, parent: QWidget, title: str, question: str) -> bool:
        answer = QMessageBox.question(parent, title, question,
                                      QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
                                      QMessageBox.StandardButton.No)
        return answer == QMessageBox.StandardButton.Yes

    def open_image(self, parent: QWidget, title: str) -> Path | None:
        path, _ = QFileDialog.getOpenFileName(parent, title, "", IMAGE_FILTER)
        return Path(path) if path else None

    def ask_drawing_size(self, parent: QWidget, default: tuple[int, int],
                         aspect: float) -> tuple[int, int] | None:
        """(width, height) of a new blank drawing, or None (cancelled)."""
        dialog = CanvasSizeDialog(default, aspect, parent)
        return dialog.drawing_size() if dialog.exec() == QDialog.DialogCode.Accepted else None

    def pick_colour(self, parent: QWidget, current: QColor) -> QColor | None:
        colour = QColorDialog.getColor(current, parent, "Brush colour",
                                       QColorDialog.ColorDialogOption.ShowAlphaChannel)
        return colour if colour.isValid() else None


# ---- the page -------------------------------------------------------------------------------

class CharacterPage(CharacterLibraryBar, CharacterSwapSets, Page):
    title = "Character"
    aspects = frozenset({"characters", "template", "models", "video", "leds"})

    def __init__(self, parent: QWidget | None = None, dialogs: CharacterDialogs | None = None):
        super().__init__(parent)
        self.dialogs = dialogs or CharacterDialogs()
        self.library: CharacterLibrary | None = None
        self.character_name: str | None = None
        self.target: State | str | None = None      # what the canvas paints
        self._canvas_source: tuple | None = None    # (character, target, image object) shown
        self._thumb_sources: dict[State, np.ndarray] = {}
        self._thumb_owner: Character | None = None    # whose thumbnails the grid shows
        self._grid_layout: tuple | None = None
        self._actor_frames: dict[State, np.ndarray | None] = {}
        self._actor_worker: Worker | None = None
        self._populate_worker: Worker | None = None
        self.swap_name: str | None = None           # the swap set the grid edits (None: base)
        self._build()

    # -- construction -----------------------------------------------------------------------
    def _build(self) -> None:
        bar = self._build_character_bar()

        self.grid = StateGrid()
        self.grid.set_cell_size(52, 40)
        self.grid.setToolTip("Every CR state (region, muscle, level): click to paint it, arrows "
                             "to move, drop an image file on a cell to import it")
        self.grid.stateSelected.connect(self._on_state_selected)
        self.grid.stateActivated.connect(self._on_state_selected)
        self.grid.fileDropped.connect(self._on_file_dropped)

        self.canvas = PaintCanvas()
        self._install_paint_shortcuts()
        self.canvas.strokeCommitted.connect(self._on_stroke)
        self.target_label = QLabel()
        self.target_label.setObjectName("paintTarget")
        # May be cut rather than widen the page past a 1280 px screen (its tooltip has it all).
        self.target_label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.target_label.setMinimumWidth(60)
        self.neutral_button = QPushButton("Neutral")
        self.neutral_button.setCheckable(True)
        self.neutral_button.setToolTip("Edit the neutral drawing itself instead of a state")
        self.neutral_button.toggled.connect(self._on_neutral_toggled)
        self.fit_button = QPushButton("Fit")
        self.fit_button.setToolTip("Zoom to fit the state's rectangle in the canvas — key F "
                                   "anywhere on this page")
        self.fit_button.clicked.connect(self.canvas.fit_view)
        paint_head = QHBoxLayout()
        paint_head.addWidget(self.target_label, 1)
        paint_tab = QWidget()
        paint_layout = QVBoxLayout(paint_tab)
        paint_layout.setContentsMargins(0, 4, 0, 0)
        paint_layout.addLayout(paint_head)
        paint_layout.addWidget(self.canvas, 1)

        self.rect_editor = RectEditor()
        self.rect_editor.setToolTip("Each CR's rectangle on the neutral drawing: drag to move, "
                                    "drag an edge to resize, Esc cancels the drag")
        self.rect_editor.rectChanged.connect(self._on_rect_changed)
        self.reset_rects_button = QPushButton("Reset from the template")
        self.reset_rects_button.setToolTip("Place every CR's rectangle where the template's CR "
                                           "lies, mapped from the analysis frame onto this "
                                           "drawing (one undo step)")
        self.reset_rects_button.clicked.connect(self.reset_rects)
        rects_tab = QWidget()
        rects_layout = QVBoxLayout(rects_tab)
        rects_layout.setContentsMargins(0, 4, 0, 0)
        rects_head = QHBoxLayout()
        rects_head.addStretch(1)
        rects_head.addWidget(self.reset_rects_button)
        rects_layout.addLayout(rects_head)
        rects_layout.addWidget(self.rect_editor, 1)
        # Two views of the middle pane; plain checkable buttons read well on the dark theme.
        self.views = QStackedWidget()
        self.views.addWidget(paint_tab)
        self.views.addWidget(rects_tab)
        self.view_buttons = []
        view_group = QButtonGroup(self)
        view_bar = QHBoxLayout()
        for index, (text, tip) in enumerate((
                ("Paint", "Paint the selected state (or the neutral drawing): B brush, "
                          "E eraser, I picker (Ctrl-click), [ ] size, wheel zoom, F fit, "
                          "space- or middle-drag pan, Esc cancels the stroke"),
                ("Rectangles", "Place each CR's rectangle on the neutral drawing"))):
            button = QPushButton(text)
            button.setToolTip(tip)
            button.setCheckable(True)
            button.setChecked(index == 0)
            button.clicked.connect(lambda _=False, i=index: self.show_view(i))
            view_group.addButton(button)
            view_bar.addWidget(button)
            self.view_buttons.append(button)
        view_bar.addStretch(1)
        view_bar.addWidget(self.neutral_button)
        view_bar.addWidget(self.fit_button)
        middle = QWidget()
        middle_layout = QVBoxLayout(middle)
        middle_layout.setContentsMargins(0, 0, 0, 0)
        middle_layout.addLayout(view_bar)
        middle_layout.addWidget(self.views, 1)

        side = QWidget()
        side_layout = QVBoxLayout(side)
        side_layout.setContentsMargins(4, 0, 4, 0)
        self.brush_panel = BrushPanel(self.canvas)
        self.brush_panel.colourRequested.connect(self._choose_colour)
        self.tool_buttons = self.brush_panel.tool_buttons
        self.onion_panel = OnionPanel(ONIONS)
        self.onion_panel.opacityChanged.connect(self._on_onion_opacity)
        self.onion_sliders = self.onion_panel.sliders
        self.import_panel = ImportPanel()
        self.import_panel.fileRequested.connect(self.import_from_file)
        self.import_panel.pasteRequested.connect(self.import_from_clipboard)
        self.import_panel.clearRequested.connect(self.clear_state)
        self.import_scale = self.import_panel.scale_spin
        self.import_file_button = self.import_panel.file_button
        self.paste_button = self.import_panel.paste_button
        self.clear_button = self.import_panel.clear_button
        self.composite_panel = LiveCompositePanel()
        self.preview = self.composite_panel.preview
        # The settings panels share one tab widget so the live composite keeps its height on
        # a 1280 x 800 screen.
        self.panel_tabs = QTabWidget()
        for panel, title, tip in (
                (self.brush_panel, "Brush", "Tool, size, hardness, opacity, smoothing, pressure"),
                (self.onion_panel, "Onion skin", "What is shown under the sample"),
                (self.import_panel, "Import", "Import a picture into the selected state")):
            panel.setTitle("")
            panel.setFlat(True)
            index = self.panel_tabs.addTab(panel, title)
            self.panel_tabs.setTabToolTip(index, tip)
        self.panel_tabs.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)
        side_layout.addWidget(self.panel_tabs)
        side_layout.addWidget(self.composite_panel, 1)

        splitter = QSplitter(Qt.Orientation.Horizontal)
        splitter.addWidget(self._grid_column())
        splitter.addWidget(middle)
        splitter.addWidget(side)
        splitter.setStretchFactor(1, 1)
        splitter.setSizes([self.grid.surface.sizeHint().width() + 24, 560, 280])
        layout = QVBoxLayout(self)
        layout.addLayout(bar)
        layout.addWidget(splitter, 1)
        self.setStyleSheet(CHECKED_BUTTON_STYLE)

    def _grid_column(self) -> QWidget:
        """The swap-set panel above the state grid."""
        self.swap_panel = SwapSetPanel()
        self.swap_panel.editingChanged.connect(self.edit_swap_set)
        self.swap_panel.createRequested.connect(self.new_swap_set)
        self.swap_panel.renameRequested.connect(self.rename_swap_set)
        self.swap_panel.deleteRequested.connect(self.delete_swap_set)
        self.swap_panel.regionsRequested.connect(self.set_swap_regions)
        self.swap_panel.copyBaseRequested.connect(self.copy_base_sample)
        column = QWidget()
        layout = QVBoxLayout(column)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.swap_panel)
        layout.addWidget(self.grid, 1)
        return column

    def _install_paint_shortcuts(self) -> None:
        """Krita's paint keys wherever the focus is while this page is shown (a window
        shortcut of a hidden widget does not fire; a text field still takes its letters)."""
        def toggle_eraser() -> None:
            self.canvas.set_tool("brush" if self.canvas.tool() == "eraser" else "eraser")
        self.paint_shortcuts: dict[str, QShortcut] = {}
        for key, action in (("B", lambda: self.canvas.set_tool("brush")), ("E", toggle_eraser),
                            ("I", lambda: self.canvas.set_tool("picker")),
                            ("[", self.canvas.shrink_brush), ("]", self.canvas.grow_brush),
                            ("F", self.canvas.fit_view)):
            shortcut = QShortcut(QKeySequence(key), self)
            shortcut.setContext(Qt.ShortcutContext.WindowShortcut)
            shortcut.activated.connect(action)
            self.paint_shortcuts[key] = shortcut

    # -- the document -----------------------------------------------------------------------
    def set_project(self, project, undo_stack) -> None:
        self.library = library_for(project) if project is not None else None
        self.character_name = None
        self.target = None
        self._actor_frames.clear()
        super().set_project(project, undo_stack)

    def character(self) -> Character | None:
        """The character the grid edits: the project's, or its swap set shown (a view)."""
        if self.library is None or self.character_name not in self.library:
            return None
        return self._editing(self.library.get(self.character_name))

    def base_character(self) -> Character | None:
        character = self.character()
        return getattr(character, "base", character)

    def _editing(self, character: Character):
        if self.swap_name is not None and self.swap_name not in character.swap_sets:
            self.swap_name = None          # deleted or renamed by undo: back to the base
            self.target = None
        return character if self.swap_name is None else character.swap_view(self.swap_name)

    def needs(self) -> str | None:
        if self.library is None:
            return "no project"
        if not self.library.names():
            return "no character yet"
        return None

    def refresh(self) -> None:
        if self.library is None:
            return
        names = self.library.names()
        if self.character_name not in names:
            self.character_name = names[0] if names else None
            self.target = None
        self._fill_character_combo(names)
        character = self._current_or_report()
        enabled = character is not None
        for w in (self.duplicate_button, self.rename_button, self.grid, self.views,
                  self.import_panel, self.composite_panel):
            w.setEnabled(enabled)
        self._refresh_swaps(getattr(character, "base", character))
        if character is None:
            self.info_label.setText("No character yet: populate one from the training video, "
                                    "choose a bundled one, or start a new one.")
            self.grid.set_states([], 1)
            self.composite_panel.set_character(None)
            return
        self._refresh_grid(character)
        self._refresh_rects(character)
        self.composite_panel.set_character(character, feather_of(self.project))
        if self.target is None or (self.target != NEUTRAL_TARGET
                                   and self.target not in character.states()):
            first = character.states()[0] if character.states() else None
            self.target = first
        if self.target not in (None, NEUTRAL_TARGET):
            self.grid.select(*self.target)
        self._show_target(character)
        filled = sum(character.fill_count(r.name)[0] for r in character.regions)
        unsaved = " — unsaved" if self.character_name in self.library.unsaved() else ""
        w, h = character.size
        self.info_label.setText(f"{w}×{h}, {character.levels} levels, {filled}/"
                                f"{len(character.states())} states painted{unsaved}")

    def _current_or_report(self) -> Character | None:
        try:
            return self.character()
        except CoartError as err:
            self.report_error(f"Cannot load character {self.character_name}", err)
            self.character_name = None
            return None

    def _refresh_grid(self, character: Character) -> None:
        layout = (tuple((r.name, r.slots) for r in character.regions), character.levels)
        if layout != self._grid_layout or self._thumb_owner is not character:
            self.grid.set_states(*layout)
            # As wide as its cells (no sideways scrolling); the canvas takes what is left.
            self.grid.setMinimumWidth(min(520, self.grid.surface.sizeHint().width()
                                          + self.grid.verticalScrollBar().sizeHint().width() + 4))
            self.grid.clear_thumbnails()
            self._thumb_sources = {}
            self._grid_layout = layout
        for state in character.states():
            sample = character.samples.get(state)
            if self._thumb_sources.get(state) is not sample:
                self.grid.set_thumbnail(*state, sample)
                if sample is None:
                    self._thumb_sources.pop(state, None)
                else:
                    self._thumb_sources[state] = sample
        self._thumb_owner = character

    def _refresh_rects(self, character: Character) -> None:
        self.rect_editor.set_image(character.neutral)
        self.rect_editor.set_rects(character.rects)

    def show_view(self, index: int) -> None:
        """0: paint the selected state; 1: place the CR rectangles."""
        self.views.setCurrentIndex(index)
        self.view_buttons[index].setChecked(True)

    # -- the canvas -------------------------------------------------------------------------
    def _show_target(self, character: Character) -> None:
        target = self.target
        image = target_image(character, target)
        source = (character, target, image)
        if self._canvas_source is None or any(a is not b for a, b in zip(source, self._canvas_source)):
            self.canvas.set_layer(image)
            self._canvas_source = source
        self.neutral_button.blockSignals(True)
        self.neutral_button.setChecked(target == NEUTRAL_TARGET)
        self.neutral_button.blockSignals(False)
        if target == NEUTRAL_TARGET:
            self.target_label.setText("Painting the neutral drawing")
            for name, *_ in ONIONS:
                self.canvas.set_onion_layer(name, None)
            self.canvas.set_context(None)
            self.composite_panel.set_selected(None)
            return
        filled = "" if target in character.samples else " — empty: paint or import"
        swap = f"swap set {self.swap_name}: " if self.swap_name is not None else ""
        self.target_label.setText(f"{swap}{describe_target(target)}{filled}")
        self.target_label.setToolTip(self.target_label.text())
        x, y, w, h = character.rects[target[0]]
        self.canvas.set_context(character.neutral, x, y)      # the face around the rectangle
        self._set_onion("neutral", character.neutral[y:y + h, x:x + w])
        self._set_onion("neighbour", neighbour_level(character, target))
        self._set_onion("actor", self._actor_frames.get(target))
        if target not in self._actor_frames:
            self._request_actor_frame(character.levels, target)
        if self.composite_panel.selected != target:
            self.composite_panel.set_selected(target)
        else:
            self.composite_panel.refresh()

    def _set_onion(self, name: str, image: np.ndarray | None) -> None:
        self.canvas.set_onion_layer(name, image, self.onion_panel.opacity(name))

    @Slot(str, float)
    def _on_onion_opacity(self, name: str, opacity: float) -> None:
        if name in self.canvas.onion_names():
            self.canvas.set_onion_opacity(name, opacity)

    def _request_actor_frame(self, levels: int, state: State) -> None:
        if self._actor_worker is not None or self.project is None:
            return
        worker = Worker(actor_training_frame, self.project, levels, state, callbacks=False)
        worker.signals.returned.connect(while_alive(
                self, lambda image, s=state: self._on_actor_frame(s, image)))
        worker.signals.errored.connect(while_alive(
                self, lambda err, s=state: self._on_actor_failed(s, err)))
        worker.signals.finished.connect(self._on_actor_worker_finished)
        self._actor_worker = worker.start()

    def _on_actor_frame(self, state: State, image: np.ndarray | None) -> None:
        self._actor_frames[state] = image
        if state == self.target:
            self._set_onion("actor", image)

    def _on_actor_failed(self, state: State, err: BaseException) -> None:
        self._actor_frames[state] = None
        if isinstance(err, CoartError):   # no video, unreadable frame: just no onion skin
            self.status_message.emit(f"No actor frame for {describe_target(state)}: {err}")
        else:
            self.report_error("Actor frame", err)

    def _on_actor_worker_finished(self) -> None:
        self._actor_worker = None
        character = self.character()
        if character is not None and self.target not in (None, NEUTRAL_TARGET) \
                and self.target not in self._actor_frames:
            self._request_actor_frame(character.levels, self.target)

    @Slot(int, int, object, object)
    def _on_stroke(self, x0: int, y0: int, old: np.ndarray, new: np.ndarray) -> None:
        character = self.character()
        if character is None or self.target is None:
            return
        command = PaintStrokeCommand(self.project, character, self.target, x0, y0, old, new)
        self._push(command)
        # The canvas already shows the stroke: remember the stored image as what it shows.
        self._canvas_source = (character, self.target, target_image(character, self.target))

    def _push(self, command) -> None:
        self.undo_stack.push(command)

    @Slot(str, int, int)
    def _on_state_selected(self, region: str, muscle: int, level: int) -> None:
        self.target = (region, muscle, level)
        self.show_view(0)
        character = self.character()
        if character is not None:
            self._show_target(character)

    @Slot(bool)
    def _on_neutral_toggled(self, checked: bool) -> None:
        character = self.character()
        if character is None:
            return
        self.target = NEUTRAL_TARGET if checked else (self.grid.selected() or character.states()[0])
        self._show_target(character)

    def _choose_colour(self) -> None:
        colour = self.dialogs.pick_colour(self, self.canvas.colour())
        if colour is not None:
            self.canvas.set_colour(colour)

    # -- rectangles -------------------------------------------------------------------------
    @Slot(str, object, object)
    def _on_rect_changed(self, region: str, old, new) -> None:
        character = self.character()
        if character is not None:
            self._push(SetRectCommand(self.project, character, region, old, new))

    def reset_rects(self) -> None:
        """Every CR's rectangle where the template puts it, scaled onto this drawing: one undo
        step (a macro of the per-CR moves)."""
        character = self.character()
        if character is None:
            return
        wanted = scaled_template_rects(self.project.template, *character.size)
        moves = [(r.name, character.rects[r.name], wanted[r.name]) for r in character.regions
                 if r.name in wanted and tuple(wanted[r.name]) != tuple(character.rects[r.name])]
        if not moves:
            self.status_message.emit("The rectangles already follow the template")
            return
        self.undo_stack.beginMacro(f"Reset {len(moves)} CR rectangles from the template")
        for region, old, new in moves:
            self._push(SetRectCommand(self.project, character, region, old, new))
        self.undo_stack.endMacro()

    # -- import -----------------------------------------------------------------------------
    def _selected_state(self) -> State | None:
        return self.target if self.target not in (None, NEUTRAL_TARGET) else None

    def import_image(self, state: State, image: np.ndarray, what: str) -> None:
        """One undoable import of `image` into `state`, with the page's scale and offset."""
        character = self.character()
        if character is None:
            return
        try:
            sample = sample_for_import(character, state, image, self.import_panel.scale(),
                                       self.import_panel.offset())
        except CoartError as err:
            self.report_error("Import", err)
            return
        self.target = state
        self._push(SetSampleCommand(self.project, character, state, sample,
                                    f"Import {what} into {describe_target(state)}"))

    def import_file(self, state: State, path: str | Path) -> None:
        try:
            image = read_png_rgba(Path(path))
        except CoartError as err:
            self.report_error("Import", err)
            return
        self.import_image(state, image, Path(path).name)

    def import_from_file(self) -> None:
        state = self._selected_state()
        if state is None:
            return
        path = self.dialogs.open_image(self, f"Import into {describe_target(state)}")
        if path is not None:
            self.import_file(state, path)

    @Slot(str, int, int, str)
    def _on_file_dropped(self, region: str, muscle: int, level: int, path: str) -> None:
        self.import_file((region, muscle, level), path)

    def import_from_clipboard(self) -> None:
        state = self._selected_state()
        image = QApplication.clipboard().image()
        if state is None:
            return
        if image.isNull():
            self.status_message.emit("The clipboard holds no image")
            return
        self.import_image(state, qimage_to_rgba(image), "the clipboard")

    def clear_state(self) -> None:
        state, character = self._selected_state(), self.character()
        if state is not None and character is not None:
            self._push(SetSampleCommand(self.project, character, state, None,
                                        f"Clear {describe_target(state)}"))
