"""The characters a project's pages edit, and the undo commands of the Character page.

`CharacterLibrary` (no Qt) holds the project's characters in memory: those stored in the
project's ``characters/`` folder (loaded when first used) and those added this session (new,
duplicated, populated, or bundled ones copied in for editing). Edits change the in-memory
Character objects only; `save()` writes every changed character to ``PROJECT/characters/NAME``
and removes the folders of renamed characters. The Character page calls it right after the
project itself is saved (File ▸ Save / Save As), so characters are saved with the project and
"unsaved changes" covers them too. One library per project object (`library_for`), shared by
the Character and Perform pages, so the Perform page plays the character as it is being painted.

Commands hold references to Character objects (not names), so a rename in between does not
break undo; a paint stroke holds only the changed box, old and new (napari's scheme).
"""
from __future__ import annotations

import shutil
import weakref
from pathlib import Path
from typing import Any

import numpy as np

from app.commands import ProjectCommand
from model.character import Character, State, load_character
from model.errors import CharacterError

CHARACTERS_DIR = "characters"
NEUTRAL_TARGET = "neutral"

_libraries: "weakref.WeakKeyDictionary[Any, CharacterLibrary]" = weakref.WeakKeyDictionary()


def library_for(project) -> "CharacterLibrary":
    """The one library of `project` (created on first use)."""
    library = _libraries.get(project)
    if library is None:
        library = _libraries[project] = CharacterLibrary(project)
        project.add_copy_hook(library.write_unsaved_into)
    return library


class CharacterLibrary:
    def __init__(self, project):
        self.project = project
        self._characters: dict[str, Character] = {}     # loaded or added, by current name
        self._on_disk: set[str] = set(project.characters())
        self._gone: set[str] = set()                     # folders renamed away / removed
        self._saved: dict[str, tuple[int, int]] = {}     # name -> (id, revision) as on disk

    # -- queries ----------------------------------------------------------------------------
    def names(self) -> list[str]:
        return sorted(set(self._characters) | (self._on_disk - self._gone))

    def __contains__(self, name: str) -> bool:
        return name in self.names()

    def get(self, name: str) -> Character:
        """The character `name`, loaded from the project folder the first time."""
        character = self._characters.get(name)
        if character is not None:
            return character
        if name not in self._on_disk or name in self._gone:
            raise CharacterError(f"the project has no character {name!r}")
        character = load_character(self._folder() / name)
        self._characters[name] = character
        self._saved[name] = (id(character), character.revision)
        return character

    def free_name(self, base: str) -> str:
        taken = set(self.names())
        if base not in taken:
            return base
        return next(f"{base} {i}" for i in range(2, len(taken) + 3) if f"{base} {i}" not in taken)

    def unsaved(self) -> list[str]:
        """Names of characters that differ from their folder (new, edited, renamed)."""
        changed = [n for n, ch in self._characters.items()
                   if self._saved.get(n) != (id(ch), ch.revision)]
        return sorted(changed + sorted(self._gone & self._on_disk))

    def check_new_name(self, name: str) -> None:
        """CharacterError unless `name` can name a new character folder of this project.
        Commands are checked before they are pushed: an error inside an undo command's redo
        would leave a half-done step on the stack."""
        if not name or "/" in name or "\\" in name or name.startswith("."):
            raise CharacterError(f"character name {name!r} must be a plain folder name "
                                 "(not empty, no slash, not starting with a dot)")
        if name in self:
            raise CharacterError(f"the project already has a character {name!r}")

    # -- edits (called by the commands) -----------------------------------------------------
    def add(self, character: Character) -> None:
        self.check_new_name(character.name)
        self._characters[character.name] = character
        self._gone.discard(character.name)

    def remove(self, name: str) -> Character:
        character = self.get(name)
        del self._characters[name]
        self._gone.add(name)
        return character

    def rename(self, old: str, new: str) -> None:
        self.check_new_name(new)
        character = self.get(old)
        character.rename(new)          # checks the name; nothing changed if it raises
        del self._characters[old]
        self._characters[new] = character
        self._gone.add(old)
        self._gone.discard(new)

    # -- files ------------------------------------------------------------------------------
    def _folder(self) -> Path:
        if self.project.path is None:
            raise CharacterError("save the project first: characters are stored in its folder")
        return Path(self.project.path) / CHARACTERS_DIR

    def write_unsaved_into(self, project_copy: Path) -> None:
        """Put the unsaved state of every character into a copy of the project (a recovery
        copy, whose characters/ already holds the saved folders): changed ones written, renamed
        or removed ones' folders dropped. Nothing here is marked saved."""
        folder = Path(project_copy) / CHARACTERS_DIR
        for name in self.unsaved():
            character = self._characters.get(name)
            if character is not None:
                character.write_copy(folder / name)
            elif (folder / name).is_dir():
                shutil.rmtree(folder / name)

    def save(self) -> list[str]:
        """Write every changed character into the project's folder, then drop the folders of
        renamed characters; returns the names written. CharacterError leaves the rest to the
        next save (nothing is marked saved that was not written)."""
        folder = self._folder()
        written = []
        for name, character in self._characters.items():
            target = folder / name
            if self._saved.get(name) != (id(character), character.revision) \
                    or not (target / "character.json").is_file():
                character.save(target)
                self._saved[name] = (id(character), character.revision)
                written.append(name)
        for name in sorted(self._gone):
            if name not in self._characters and (folder / name).is_dir():
                try:
                    shutil.rmtree(folder / name)
                except OSError as err:
                    raise CharacterError(f"{folder / name}: cannot remove the renamed "
                                         f"character's old folder ({err.strerror})") from None
            self._saved.pop(name, None)
        self._on_disk = set(self.names())
        self._gone.clear()
        return written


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
    from model.catalogue import MUSCLES
    if target == NEUTRAL_TARGET:
        return "neutral drawing"
    region, muscle, level = target
    return f"{region} {MUSCLES[muscle].name} level {level}"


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

    def apply(self) -> None:
        self.character.set_rect(self.region, self.new)

    def revert(self) -> None:
        self.character.set_rect(self.region, self.old)
        for state, image in self.samples_before.items():
            self.character.set_sample(*state, image)
