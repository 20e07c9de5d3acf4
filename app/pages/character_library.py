"""Character page, the character library: the bar choosing the character (the project's own
or a bundled one, copied into the project when chosen) with New (from an image or blank),
Duplicate, Rename and Populate from the training video (a worker with progress and Cancel).
A mixin of CharacterPage: it works on the page's own attributes (library, character name,
target, dialogs, undo stack), so the page keeps every name."""
from __future__ import annotations

import numpy as np
from PySide6.QtCore import Slot
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QMenu, QPushButton

from app.pages.character_commands import (AddCharacterCommand, RenameCharacterCommand,
                                          ReplaceCharacterCommand)
from app.workers import Worker, run_with_progress, while_alive
from model.character import (BUNDLED_DIR, Character, blank_drawing, bundled_characters,
                             default_drawing_size, load_character, read_png_rgba)
from model.errors import CoartError

BUNDLED_SUFFIX = " (bundled)"
BLANK_COLOUR = (255, 255, 255)


class CharacterLibraryBar:
    """The character bar and its handlers (mixed into CharacterPage)."""

    def _build_character_bar(self) -> QHBoxLayout:
        """The character choice and New / Duplicate / Rename / Populate."""
        self.character_combo = QComboBox()
        self.character_combo.setMinimumWidth(180)
        self.character_combo.setToolTip("The character to paint: the project's own, or a "
                                        "bundled one (copied into the project when chosen)")
        self.character_combo.activated.connect(self._on_character_chosen)
        self.new_button = QPushButton("New")
        self.new_button.setToolTip("A new character: from a neutral drawing (any size), or "
                                   "blank at a size you choose (default 1024 px high)")
        new_menu = QMenu(self.new_button)
        new_menu.addAction("From a neutral image…", self.new_from_image)
        new_menu.addAction("Blank…", self.new_blank)
        self.new_button.setMenu(new_menu)
        self.duplicate_button = QPushButton("Duplicate")
        self.duplicate_button.setToolTip("A copy of this character under a new name")
        self.duplicate_button.clicked.connect(self.duplicate_character)
        self.rename_button = QPushButton("Rename")
        self.rename_button.setToolTip("Rename this character (undoable)")
        self.rename_button.clicked.connect(self.rename_character)
        self.populate_button = QPushButton("Populate from training video")
        self.populate_button.setToolTip("A character cut from the actor's own calibration "
                                        "frames (video reconstruction)")
        self.populate_button.clicked.connect(self.populate)
        self.info_label = QLabel()
        self.info_label.setObjectName("characterInfo")
        bar = QHBoxLayout()
        bar.addWidget(QLabel("Character"))
        for w in (self.character_combo, self.new_button, self.duplicate_button,
                  self.rename_button, self.populate_button):
            bar.addWidget(w)
        bar.addWidget(self.info_label, 1)
        return bar

    def _fill_character_combo(self, names: list[str]) -> None:
        self.character_combo.blockSignals(True)
        self.character_combo.clear()
        for name in names:
            self.character_combo.addItem(name, f"project:{name}")
        for name in bundled_characters():
            if name not in names:
                self.character_combo.addItem(name + BUNDLED_SUFFIX, f"bundled:{name}")
        index = self.character_combo.findData(f"project:{self.character_name}")
        self.character_combo.setCurrentIndex(index)
        self.character_combo.blockSignals(False)

    # -- characters -------------------------------------------------------------------------
    @Slot(int)
    def _on_character_chosen(self, index: int) -> None:
        kind, name = self.character_combo.itemData(index).split(":", 1)
        if kind == "project":
            self.select_character(name)
            return
        try:
            bundled = load_character(BUNDLED_DIR / name)
        except CoartError as err:
            self.report_error(f"Cannot load the bundled character {name}", err)
            self.refresh()
            return
        self._add_character(bundled.duplicate(self.library.free_name(name)),
                            f"Copy bundled character {name} into the project")

    def select_character(self, name: str) -> None:
        if name != self.character_name:
            self.character_name = name
            self.target = None
            self.swap_name = None
            self._actor_frames.clear()
            self.refresh()

    def _add_character(self, character: Character, text: str) -> None:
        try:
            self.library.check_new_name(character.name)
        except CoartError as err:
            self.report_error(text, err)
            return
        problems = character.fits(self.project.template)
        if problems:
            self.status_message.emit("Note: " + "; ".join(problems))
        self.character_name = character.name
        self.target = None
        self._push(AddCharacterCommand(self.project, self.library, character, text))

    def _ask_new_name(self, title: str, base: str) -> str | None:
        return self.dialogs.ask_text(self, title, "Name", self.library.free_name(base))

    def new_from_image(self) -> None:
        path = self.dialogs.open_image(self, "Neutral drawing of the new character")
        if path is None:
            return
        try:
            neutral = read_png_rgba(path)
        except CoartError as err:
            self.report_error("New character", err)
            return
        self._new_character(neutral)

    def new_blank(self) -> None:
        """A transparent drawing of the size the artist asks for (default 1024 px high, the
        template's aspect); the CR rectangles are mapped onto it from the analysis frame."""
        template = self.project.template
        tw, th = template.frame_size
        size = self.dialogs.ask_drawing_size(self, default_drawing_size(template), tw / th)
        if size is None:
            return
        try:
            blank = blank_drawing(*size, colour=BLANK_COLOUR)
        except CoartError as err:
            self.report_error("New character", err)
            return
        self._new_character(blank)

    def _new_character(self, neutral: np.ndarray) -> None:
        name = self._ask_new_name("New character", "character")
        if name is None:
            return
        try:
            character = Character.new(name, self.project.template, neutral)
        except CoartError as err:
            self.report_error("New character", err)
            return
        self._add_character(character, f"New character {name}")

    def duplicate_character(self) -> None:
        character = self.character()
        if character is None:
            return
        name = self._ask_new_name("Duplicate character", f"{character.name} copy")
        if name is None:
            return
        try:
            copy = character.duplicate(name)
        except CoartError as err:
            self.report_error("Duplicate character", err)
            return
        self._add_character(copy, f"Duplicate {character.name} as {name}")

    def rename_character(self) -> None:
        old = self.character_name
        if old is None:
            return
        new = self.dialogs.ask_text(self, "Rename character", "New name", old)
        if new is None or new == old:
            return
        try:
            self.library.check_new_name(new)
        except CoartError as err:
            self.report_error("Rename character", err)
            return
        self.character_name = new
        self._push(RenameCharacterCommand(self.project, self.library, old, new))

    def populate(self) -> Worker | None:
        """Build a video-reconstruction character from the training video in a worker."""
        if self._populate_worker is not None:
            return None
        name = self._ask_new_name("Populate from training video", "actor")
        if name is None:
            return None
        replace = name in self.library
        try:
            self.project.check_character_name(name, replacing=replace)
        except CoartError as err:
            self.report_error("Populate", err)
            return None
        if replace and not self.dialogs.confirm(
                self, "Populate from training video",
                f"Replace the character “{name}” with one cut from the training video? "
                "(Undo puts it back.)"):
            return None
        from model.populate import populate_character
        worker = Worker(populate_character, self.project, name, add=False, force=replace)
        worker.signals.returned.connect(while_alive(
                self, lambda ch: self._add_populated(ch, replace)))
        worker.signals.errored.connect(while_alive(
                self, lambda err: self.report_error("Populate", err)))
        worker.signals.cancelled.connect(while_alive(
                self, lambda: self.status_message.emit("Populate cancelled")))
        worker.signals.finished.connect(self._on_populate_finished)
        self._populate_worker = worker
        run_with_progress(worker, f"Populating {name} from the training video", self)
        return worker

    def _add_populated(self, character: Character, replace: bool) -> None:
        text = f"Populate {character.name} from the training video"
        if not replace:
            self._add_character(character, text)
            return
        self.character_name = character.name
        self.target = None
        self._push(ReplaceCharacterCommand(self.project, self.library, character, text))

    def _on_populate_finished(self) -> None:
        # The character is in memory; it is written into the project with the next save.
        self._populate_worker = None
