"""The undo commands of the Character page, and `CharacterLibrary`, the pages' view of a
project's characters.

Characters are a sub-document of the project (model/project.py): the Project holds them, its
methods add, replace, remove and rename them and enforce the rules (names, no silent
overwrite), and `Project.save` writes them in the project's own transaction. There is one
notion of unsaved changes, `Project.dirty`. `CharacterLibrary` is a thin stateless view over
those methods for the Character and Perform pages (so both see the same character objects:
the Perform page plays the character as it is being painted); commands only call the
project's methods and their inverses.

Commands hold references to Character objects (not names), so a rename in between does not
break undo; a paint stroke holds only the changed box, old and new (napari's scheme).
"""
from __future__ import annotations

import numpy as np

from app.commands import ProjectCommand
from model.character import Character, State

NEUTRAL_TARGET = "neutral"


def library_for(project) -> "CharacterLibrary":
    """The pages' view of ``project``'s characters."""
    return CharacterLibrary(project)


class CharacterLibrary:
    def __init__(self, project):
        self.project = project

    def __eq__(self, other) -> bool:
        return isinstance(other, CharacterLibrary) and other.project is self.project

    def __hash__(self) -> int:
        return id(self.project)

    # -- queries ----------------------------------------------------------------------------
    def names(self) -> list[str]:
        return self.project.character_names()

    def __contains__(self, name: str) -> bool:
        return name in self.names()

    def get(self, name: str) -> Character:
        return self.project.character(name)

    def free_name(self, base: str) -> str:
        taken = set(self.names())
        if base not in taken:
            return base
        return next(f"{base} {i}" for i in range(2, len(taken) + 3) if f"{base} {i}" not in taken)

    def unsaved(self) -> list[str]:
        """Names of characters that differ from the saved project (new, edited, renamed)."""
        return [n for n in self.names() if self.project.character_unsaved(n)]

    def check_new_name(self, name: str) -> None:
        """CharacterError unless `name` can name a new character of this project. Commands
        are checked before they are pushed: an error inside an undo command's redo would
        leave a half-done step on the stack."""
        self.project.check_character_name(name)

    # -- edits (called by the commands) -----------------------------------------------------
    def add(self, character: Character) -> None:
        self.project.add_character(character)

    def replace(self, character: Character) -> Character | None:
        return self.project.add_character(character, replace=True)

    def remove(self, name: str) -> Character:
        return self.project.remove_character(name)

    def rename(self, old: str, new: str) -> None:
        self.project.rename_character(old, new)


# -- commands --------------------------------------------------------------------------------

class AddCharacterCommand(ProjectCommand):
    """A new character in the project (new, duplicate, populated, bundled copy)."""

    def __init__(self, project, library: CharacterLibrary, character: Character, text: str):
        super().__init__(project, text)
        self.library, self.character = library, character

    def apply(self) -> None:
        self.library.add(self.character)

    def revert(self) -> None:
        self.library.remove(self.character.name)


class ReplaceCharacterCommand(ProjectCommand):
    """A character put in place of the project's character of the same name (populate over
    an existing one, after the user confirmed); undo puts the old one back."""

    def __init__(self, project, library: CharacterLibrary, character: Character, text: str):
        super().__init__(project, text)
        self.library, self.character = library, character
        self.old: Character | None = None

    def apply(self) -> None:
        self.old = self.library.replace(self.character)

    def revert(self) -> None:
        if self.old is None:
            self.library.remove(self.character.name)
        else:
            self.library.replace(self.old)


class RenameCharacterCommand(ProjectCommand):
    def __init__(self, project, library: CharacterLibrary, old: str, new: str):
        super().__init__(project, f"Rename character {old} to {new}")
        self.library, self.old, self.new = library, old, new

    def apply(self) -> None:
        self.library.rename(self.old, self.new)

    def revert(self) -> None:
        self.library.rename(self.new, self.old)


def target_image(character: Character, target: State | str) -> np.ndarray:
    """The pixels a paint target holds now: the neutral drawing, a sample, or (an empty
    state) a transparent image of the CR rectangle's size."""
    if target == NEUTRAL_TARGET:
        return character.neutral
    sample = character.samples.get(target)
    if sample is not None:
        return sample
    _, _, w, h = character.rects[target[0]]
    return np.zeros((h, w, 4), np.uint8)


def _store(character: Character, target: State | str, image: np.ndarray) -> None:
    if target == NEUTRAL_TARGET:
        character.set_neutral(image)
    else:
        character.set_sample(*target, image)


def describe_target(target: State | str) -> str:
    from model.catalogue import muscle_name
    if target == NEUTRAL_TARGET:
        return "neutral drawing"
    region, muscle, level = target
    return f"{region} {muscle_name(muscle)} level {level}"


class PaintStrokeCommand(ProjectCommand):
    """One brush or eraser stroke on a sample or on the neutral drawing: the changed box at
    (x0, y0), its pixels before and after. Undoing the first stroke on an empty state empties
    it again."""

    def __init__(self, project, character: Character, target: State | str, x0: int, y0: int,
                 old: np.ndarray, new: np.ndarray):
        super().__init__(project, f"Paint {describe_target(target)}")
        self.character, self.target = character, target
        self.x0, self.y0, self.old, self.new = x0, y0, old, new
        self.was_empty = target != NEUTRAL_TARGET and target not in character.samples

    def _with_patch(self, patch: np.ndarray) -> np.ndarray:
        image = target_image(self.character, self.target).copy()
        h, w = patch.shape[:2]
        image[self.y0:self.y0 + h, self.x0:self.x0 + w] = patch
        return image

    def apply(self) -> None:
        _store(self.character, self.target, self._with_patch(self.new))

    def revert(self) -> None:
        if self.was_empty:
            self.character.clear_sample(*self.target)
        else:
            _store(self.character, self.target, self._with_patch(self.old))


class SetSampleCommand(ProjectCommand):
    """Replace (or with None, clear) one state's sample: imports, pastes, clear."""

    def __init__(self, project, character: Character, state: State, image: np.ndarray | None,
                 text: str):
        super().__init__(project, text)
        self.character, self.state, self.new = character, state, image
        self.old = character.samples.get(state)
        self.setObsolete(self.old is None and image is None)

    def _set(self, image: np.ndarray | None) -> None:
        if image is None:
            self.character.clear_sample(*self.state)
        else:
            self.character.set_sample(*self.state, image)

    def apply(self) -> None:
        self._set(self.new)

    def revert(self) -> None:
        self._set(self.old)


class SetRectCommand(ProjectCommand):
    """Move or resize one CR's rectangle. Resizing cuts or pads that CR's samples, so the
    command keeps them as they were and puts them back on undo."""

    def __init__(self, project, character: Character, region: str, old, new):
        super().__init__(project, f"Place {region} rectangle")
        self.character, self.region = character, region
        self.old, self.new = tuple(old), tuple(new)
        self.samples_before = {s: img for s, img in character.samples.items() if s[0] == region}
        self.setObsolete(self.old == self.new)
        # the swap sets' samples of the CR are cut or padded too (the page may be showing a
        # swap set: the rect is the character's)
        self.base = getattr(character, "base", character)
        self.base_before = {s: img for s, img in self.base.samples.items() if s[0] == region}
        self.swaps_before = {(swap, s): img for swap, set_ in self.base.swap_sets.items()
                             for s, img in set_.samples.items() if s[0] == region}

    def apply(self) -> None:
        self.character.set_rect(self.region, self.new)

    def revert(self) -> None:
        self.character.set_rect(self.region, self.old)
        for state, image in self.samples_before.items():
            self.character.set_sample(*state, image)
        for state, image in self.base_before.items():
            self.base.set_sample(*state, image)
        for (swap, state), image in self.swaps_before.items():
            if swap in self.base.swap_sets:
                self.base.set_swap_sample(swap, *state, image)


# -- swap sets (issue 16 §1) ---------------------------------------------------------------------

class AddSwapSetCommand(ProjectCommand):
    """A new, empty swap set of a character; undo removes it (redo puts the same set back)."""

    def __init__(self, project, character: Character, name: str, regions):
        super().__init__(project, f"New swap set {name}")
        self.character, self.name, self.regions = character, name, tuple(regions)
        self.swap = None

    def apply(self) -> None:
        if self.swap is None:
            self.swap = self.character.add_swap_set(self.name, self.regions)
        else:
            self.character.insert_swap_set(self.swap)

    def revert(self) -> None:
        self.character.remove_swap_set(self.swap.name)


class RemoveSwapSetCommand(ProjectCommand):
    """Delete a swap set, samples and all; undo puts the same set object back."""

    def __init__(self, project, character: Character, name: str):
        super().__init__(project, f"Delete swap set {name}")
        self.character, self.swap = character, character.swap_set(name)

    def apply(self) -> None:
        self.character.remove_swap_set(self.swap.name)

    def revert(self) -> None:
        self.character.insert_swap_set(self.swap)


class RenameSwapSetCommand(ProjectCommand):
    def __init__(self, project, character: Character, old: str, new: str):
        super().__init__(project, f"Rename swap set {old} to {new}")
        self.character, self.old, self.new = character, old, new

    def apply(self) -> None:
        self.character.rename_swap_set(self.old, self.new)

    def revert(self) -> None:
        self.character.rename_swap_set(self.new, self.old)


class SetSwapRegionsCommand(ProjectCommand):
    """Change the CRs a swap set covers; undo restores them and the samples dropped."""

    def __init__(self, project, character: Character, name: str, regions):
        super().__init__(project, f"CRs of swap set {name}")
        self.character, self.swap = character, character.swap_set(name)
        self.old, self.new = self.swap.regions, tuple(regions)
        self.dropped: dict = {}
        self.setObsolete(set(self.old) == set(self.new))

    def apply(self) -> None:
        self.dropped = self.character.set_swap_regions(self.swap.name, self.new)

    def revert(self) -> None:
        self.character.set_swap_regions(self.swap.name, self.old)
        for state, image in self.dropped.items():
            self.character.set_swap_sample(self.swap.name, *state, image)
