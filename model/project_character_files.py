"""The project's characters on disk: a sub-document saved in the project's own transaction.

``ProjectCharacterFiles`` is a part of ``model.project.Project`` (a mixin). Each character is
stored as content-addressed PNGs under ``characters/FOLDER/`` with its manifest inside the
project manifest; after the commit each folder gets a derived ``character.json`` (for artists'
tools and standalone use). Opening keeps a character undecoded (``StoredCharacter``) until it
is first asked for; a PNG painted over outside the studio is kept as the new drawing. Folders
of the older layout (plain character folders) are adopted and migrate on the next save. The
rules of adding, renaming and removing characters are ``Project`` methods (model/project.py).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from model import storage
from model.character import MANIFEST as CHARACTER_MANIFEST
from model.character import Character
from model.errors import CharacterError, ProjectLoadError
from model.fileio import atomic_write_json
from model.project_files import damaged_since, same_folder
from model.project_format import CHARACTERS_DIR, DERIVED_MARK, free_folder, safe_rel


@dataclass
class StoredCharacter:
    """A character of the opened project not decoded yet: its document entry and its files."""
    entry: dict                                # {"folder", "manifest", "files": {rel: key}}
    files: dict[str, storage.AssetData]        # asset key -> stored file
    paths: dict[str, Path]                     # asset key -> file on disk (damaged ones too)


class ProjectCharacterFiles:
    """Reading and writing the characters' files (a part of model.project.Project)."""

    def _attach_characters(self, loaded: storage.LoadedProject) -> None:
        entries = loaded.document.get("characters")
        if entries is None:  # the older layout: plain folders the manifest knows nothing of
            self._adopt_legacy_characters(loaded.folder)
            return
        manifest = loaded.folder / storage.MANIFEST
        for name, entry in entries.items():
            for key in entry["files"].values():
                if key not in loaded.paths:
                    raise ProjectLoadError(f"{manifest}: character {name[:80]!r} names asset "
                                           f"{key[:80]!r}, which the manifest lacks")
            files = {key: loaded.file_asset(key) for key in entry["files"].values()
                     if key in loaded.assets}
            paths = {key: loaded.folder / loaded.paths[key] for key in entry["files"].values()}
            stored = StoredCharacter(entry, files, paths)
            self._characters[name] = stored
            if len(files) < len(entry["files"]):
                self._settle_damaged_character(name, stored, manifest)

    def _settle_damaged_character(self, name: str, stored: StoredCharacter, manifest: Path) -> None:
        """A character with a file whose checksum no longer matches: decode it now. A PNG that
        still decodes was painted over outside the studio and is kept (saved anew next time);
        one that does not is dropped from the character and stays listed in ``problems``."""
        try:
            character = self.character(name)
        except CharacterError as err:
            self.problems.append(f"{manifest}: character {name!r} cannot be read ({err})")
            return
        damaged = {str(stored.paths[k]) for k in stored.entry["files"].values()
                   if k not in stored.files}
        unreadable = {str(p).split(":")[0] for p in character.problems}
        for line in list(self.problems):
            path = line.split(": ")[0]
            if path in damaged and path not in unreadable:
                self.problems.remove(line)
                self.notes.append(f"{path}: changed outside CoArt Studio since the last save; "
                                  f"kept as the new drawing of character {name!r}")
        character.revision += 1  # its files are rewritten (under new names) at the next save

    def _adopt_legacy_characters(self, folder: Path) -> None:
        root = folder / CHARACTERS_DIR
        if root.is_symlink() or not root.is_dir():
            return
        for sub in sorted(root.iterdir()):
            if sub.is_symlink() or not (sub / CHARACTER_MANIFEST).is_file():
                continue
            try:
                character = Character.load(sub)
            except CharacterError as err:
                self.problems.append(f"{sub}: character not readable ({err}); left as it is")
                continue
            character.path = None
            if character.name != sub.name:
                character.name = sub.name  # the folder name is how it was known
            self._characters[sub.name] = character
            self._saved_characters[sub.name] = (id(character), character.revision)
            self.notes.extend(character.problems)

    def _foreign_character_folders(self, target: Path, document: dict) -> dict[str, Path]:
        """Folders under characters/ that are not this document's characters (unreadable or
        put there by hand): a save-as carries them along untouched."""
        if self.path is None or same_folder(target, self.path):
            return {}
        root = self.path / CHARACTERS_DIR
        if root.is_symlink() or not root.is_dir():
            return {}
        mine = {e["folder"] for e in document["characters"].values()}
        return {f"{CHARACTERS_DIR}/{d.name}": d for d in sorted(root.iterdir())
                if d.is_dir() and not d.is_symlink() and f"{CHARACTERS_DIR}/{d.name}" not in mine}

    def _encode_characters(self, assets: dict) -> dict:
        """Each character's document entry; its files are added to ``assets``."""
        entries, taken = {}, set()
        for name in sorted(self._characters):
            folder = free_folder(name, taken)
            item = self._characters[name]
            if isinstance(item, StoredCharacter):
                manifest = item.entry["manifest"]
                files = {rel: _outside_edit_or(item.files[key])
                         for rel, key in item.entry["files"].items() if key in item.files}
            else:
                manifest, files = self._character_assets(item)
            keys = {rel: f"{folder}/{safe_rel(rel, i)}" for i, rel in enumerate(sorted(files))}
            assets.update({keys[rel]: data for rel, data in files.items()})
            entries[name] = {"folder": folder, "manifest": manifest, "files": keys}
        return entries

    def _character_assets(self, character: Character) -> tuple[dict, dict]:
        """The manifest and files of a loaded character; a PNG is encoded once per image
        object, so saving after one paint stroke encodes one sample."""
        from model.character import NEUTRAL_FILE, SAMPLES_DIR, png_bytes, sample_filename
        cache = self._character_files.setdefault(id(character), {})
        images = {NEUTRAL_FILE: character.neutral}
        for (region, muscle, level), img in character.samples.items():
            images[f"{SAMPLES_DIR}/{sample_filename(region, muscle, level)}"] = img
        images.update(character.swap_images())      # swap sets' samples: the same path
        files = {}
        for rel, img in images.items():
            hit = cache.get(rel)
            if hit is None or hit[0] is not img or damaged_since(hit[1]):
                hit = cache[rel] = (img, png_bytes(img))
            files[rel] = hit[1]
        for rel in set(cache) - set(images):
            del cache[rel]
        return character.manifest(), files

    def _decode_character(self, name: str, stored: StoredCharacter) -> Character:
        files = stored.entry["files"]
        where = f"{self.path / storage.MANIFEST if self.path else 'project'}: character {name!r}"

        def file_for(rel: str) -> Path:
            if rel not in files:
                raise CharacterError(f"{where}: names file {rel!r}, which the project lacks")
            return stored.paths[files[rel]]
        character = Character.from_manifest(stored.entry["manifest"], file_for, where)
        character.name = name
        cache = self._character_files.setdefault(id(character), {})
        images = {"neutral.png": character.neutral}
        from model.character import SAMPLES_DIR, sample_filename
        for (region, muscle, level), img in character.samples.items():
            images[f"{SAMPLES_DIR}/{sample_filename(region, muscle, level)}"] = img
        images.update(character.swap_images())
        for rel, img in images.items():  # unchanged images are saved by reference, not re-encoded
            key = files.get(rel)
            if key in stored.files:
                cache[rel] = (img, stored.files[key])
        return character

    def _adopt_saved_characters(self, characters: dict, stored: dict) -> None:
        """After a save: each character's files are the stored ones (the next save copies
        nothing unchanged)."""
        for name, entry in characters.items():
            item = self._characters[name]
            if isinstance(item, StoredCharacter):
                item.entry = entry
                item.files = {key: stored[key] for key in entry["files"].values()}
                item.paths = {key: stored[key].path for key in entry["files"].values()}
            else:
                cache = self._character_files.get(id(item), {})
                for rel, key in entry["files"].items():
                    if rel in cache:
                        cache[rel] = (cache[rel][0], stored[key])

    @staticmethod
    def _tidy_character_folders(folder: Path, characters: dict,
                                result: storage.SaveResult) -> list[str]:
        """After a committed save: the derived character.json files (warnings, never errors)."""
        return _write_character_manifests(folder, characters, result)


# ---- characters on disk ----------------------------------------------------------------------

def _write_character_manifests(folder: Path, characters: dict, result: storage.SaveResult) -> list[str]:
    """After a committed save: each character folder's character.json names its current files
    (for artists' tools and standalone use; the project manifest is what counts)."""
    warnings = []
    refs = result.assets
    for name, entry in characters.items():
        manifest = dict(entry["manifest"])
        root = entry["folder"]
        local = {rel: refs[key].path[len(root) + 1:] for rel, key in entry["files"].items()}
        manifest["neutral"] = local.get(manifest.get("neutral"), manifest.get("neutral"))
        manifest["samples"] = {
            region: {muscle: {level: local.get(rel, rel) for level, rel in by_level.items()}
                     for muscle, by_level in by_muscle.items()}
            for region, by_muscle in manifest.get("samples", {}).items()}
        if "swap_sets" in manifest:     # a swap set's samples, likewise
            manifest["swap_sets"] = {
                name: {**entry, "samples": {
                    region: {muscle: {level: local.get(rel, rel) for level, rel in by_level.items()}
                             for muscle, by_level in by_muscle.items()}
                    for region, by_muscle in entry.get("samples", {}).items()}}
                for name, entry in manifest["swap_sets"].items()}
        manifest[DERIVED_MARK] = True
        path = folder / root / CHARACTER_MANIFEST
        try:
            if storage._not_plain(path, allow_dir=False) is None:
                atomic_write_json(path, manifest)
        except OSError as err:
            warnings.append(f"{path}: could not write ({err.strerror})")
    warnings.extend(_drop_stale_character_manifests(folder, {e["folder"] for e in characters.values()}))
    return warnings


def _drop_stale_character_manifests(folder: Path, current: set[str]) -> list[str]:
    """A removed or renamed character's old folder loses the character.json this module
    wrote (the files it named go with the storage clean-up once no backup needs them)."""
    root = folder / CHARACTERS_DIR
    if root.is_symlink() or not root.is_dir():
        return []
    warnings = []
    for sub in root.iterdir():
        path = sub / CHARACTER_MANIFEST
        if f"{CHARACTERS_DIR}/{sub.name}" in current or sub.is_symlink() \
                or storage._not_plain(path, allow_dir=False) or not path.is_file():
            continue
        try:
            if json.loads(path.read_text(encoding="utf-8")).get(DERIVED_MARK) is True:
                path.unlink()
                if not any(sub.iterdir()):
                    sub.rmdir()
        except (OSError, ValueError, AttributeError) as err:
            warnings.append(f"{path}: could not tidy ({err})")
    return warnings


def _outside_edit_or(data: storage.AssetData) -> storage.AssetData:
    """A character file of a not-yet-decoded character that changed on disk since it was
    opened was painted over outside the studio: save what is there now (hashed afresh)."""
    if damaged_since(data):
        return storage.FileAsset(data.path)
    return data
