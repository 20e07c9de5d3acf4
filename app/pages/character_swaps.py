"""Character page, the swap sets: which samples the grid and canvas edit (the base samples or
a swap set), and creating, renaming, deleting sets and choosing their CRs, each one undo
step. A mixin of CharacterPage: it works on the page's own attributes (swap name, target,
swap panel), so the page keeps every name."""
from __future__ import annotations

from PySide6.QtCore import Slot

from app.pages.character_commands import (NEUTRAL_TARGET, AddSwapSetCommand, RemoveSwapSetCommand,
                                          RenameSwapSetCommand, SetSampleCommand,
                                          SetSwapRegionsCommand, describe_target)
from model.character import Character
from model.errors import CoartError


class CharacterSwapSets:
    """The swap-set handlers (mixed into CharacterPage)."""

    def _refresh_swaps(self, character: Character | None) -> None:
        if character is None:
            self.swap_panel.show_sets([], [], None)
            self.swap_panel.setEnabled(False)
            return
        self.swap_panel.setEnabled(True)
        sets = []
        for swap in character.swap_sets.values():
            view = character.swap_view(swap.name)
            sets.append((swap.name, swap.regions, len(swap.samples), len(view.states())))
        self.swap_panel.show_sets([r.name for r in character.regions], sets, self.swap_name)

    @Slot(object)
    def edit_swap_set(self, name: str | None) -> None:
        """Show swap set `name` (None: the base samples) in the grid and on the canvas."""
        if name == self.swap_name:
            return
        self.swap_name = name
        if self.target != NEUTRAL_TARGET:
            self.target = None
        self.refresh()

    @Slot(str, list)
    def new_swap_set(self, name: str, regions: list) -> None:
        character = self.base_character()
        if character is None:
            return
        try:
            character.check_swap_set(name, regions)
        except CoartError as err:
            self.report_error("New swap set", err)
            return
        self._push(AddSwapSetCommand(self.project, character, name, regions))
        self.edit_swap_set(name)

    @Slot(str, str)
    def rename_swap_set(self, old: str, new: str) -> None:
        character = self.base_character()
        if character is None or new == old:
            return
        try:
            character.check_swap_set(new)
        except CoartError as err:
            self.report_error("Rename swap set", err)
            return
        self.swap_name = new
        self._push(RenameSwapSetCommand(self.project, character, old, new))

    @Slot(str)
    def delete_swap_set(self, name: str) -> None:
        character = self.base_character()
        if character is None or name not in character.swap_sets:
            return
        self.swap_name = None
        self.target = None
        self._push(RemoveSwapSetCommand(self.project, character, name))

    def copy_base_sample(self) -> None:
        """The selected state of the shown swap set starts as a copy of its base sample."""
        character, state = self.character(), self._selected_state()
        base = getattr(character, "base", None)
        if base is None or state is None:
            return
        sample = base.samples.get(state)
        if sample is None:
            self.status_message.emit(f"{describe_target(state)} has no base sample to copy")
            return
        self._push(SetSampleCommand(self.project, character, state, sample.copy(),
                                    f"Copy the base sample into swap set {self.swap_name}: "
                                    f"{describe_target(state)}"))

    @Slot(str, list)
    def set_swap_regions(self, name: str, regions: list) -> None:
        character = self.base_character()
        if character is None or name not in character.swap_sets:
            return
        try:
            character._check_swap_regions(name, regions)
        except CoartError as err:
            self.report_error("Swap set CRs", err)
            self.refresh()
            return
        self._push(SetSwapRegionsCommand(self.project, character, name, regions))
