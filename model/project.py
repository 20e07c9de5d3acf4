"""The Project document (a folder ``NAME.coart/``) and the scripting API a technician uses.

    from model.project import Project
    p = Project.create("anna.coart", "anna_calib.mp4", labels="labels.json", regions="regions.json")
    p.train(method="ica", progress=lambda f, t: print(f"{f:.0%} {t}"))
    p.save()                                   # atomic; ProjectSaveError leaves the old one intact
    p = Project.open("anna.coart")             # ProjectLoadError on anything bad
    p.untrained_regions()                      # [] when every CR has a model
    analyzer = p.analyzer()                    # model.analysis.Analyzer
    results = analyzer.analyze_source(open_source("take1.mp4"))

What a project holds: the CR template, the labels, the LED parameters and the LED reference
(the four LED positions on the neutral frame, the pose every frame is warped onto), the settings
(``laplacian_ksize``, ``method``, ``stabilisation``, ``feather_width``), the trained models (one
``.npz`` per CR, no pickle) and the session video(s) — copied into ``media/`` by default, or
referenced by absolute path with ``copy_video=False``.

Characters are a sub-document (``add_character``/``remove_character``/``rename_character``,
``character(name)``): saved in the project's own transaction as content-addressed PNGs under
``characters/FOLDER/`` (FOLDER is the name made file-safe), the character manifests inside the
project manifest, so a save writes all of a project's characters or none. After the commit each
folder gets a derived ``character.json`` naming its current files, so an artist can open the
folder in Krita or use it as a standalone character; a PNG painted over in place is noticed
(checksum) and kept as the new drawing. Projects of the older layout (plain character folders,
nothing about them in the manifest) are read from those folders and migrate on the next save.
Characters load lazily (the PNGs are decoded when first asked for).

One writer at a time: ``save`` holds the project's lock (model/lock.py) and refuses when the
manifest on disk is no longer the one this document was read from (another program saved it);
``open(..., lock=True)`` holds the lock until ``close()`` (CLI commands that save).
``create`` builds the project in a hidden folder beside the target and renames it into place,
so an interrupted ``create`` leaves nothing that blocks a rerun.

Opening never fails because of one damaged file: a damaged model is listed in ``problems`` and
its CR in ``damaged_regions`` and ``untrained_regions()`` (retrain it); a damaged video is
listed and ``training_source()`` names it. Anything wrong with the manifest itself is one
ProjectLoadError naming ``project.json``.

Editing: change the attributes (the GUI's undo commands do) and call ``mark_dirty()``; ``dirty``
is true until the next save (or while a character differs from its saved state), ``changes``
counts edits. Other modules keep their own data in a
project through ``extra`` (JSON, e.g. a list of takes) and ``put_asset``/``read_asset`` (binary
files under ``takes/``; keys like ``takes/take1.npz``).
"""
from __future__ import annotations

import copy
import os
import secrets
import shutil
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from model import editing, lock, storage
from model.character import MANIFEST as CHARACTER_MANIFEST
from model.character import Character
from model.errors import (CharacterError, CoartError, LabelError, LedError, ProjectLoadError,
                          ProjectSaveError, RegionError, SourceError, TrainingError)
from model.events import DocumentEvents
from model.fileio import atomic_write_json, npz_bytes
from model.labels import Labels
from model.leds import LedParams, detect_leds, learn_bounds, reference_from_clicks
from model.regions import Template, load_default_template
from model.registration import METHODS as REGISTRATIONS, registrar_for
from model.training import METHODS, RegionModel

DOCUMENT_KIND = "coart-studio-project"
DEFAULT_SETTINGS: dict[str, Any] = {
    "laplacian_ksize": 3,      # Laplacian kernel of the lighting normalisation (odd)
    "method": "ica",           # basis used by train(): ica | pca | pixels
    "stabilisation": False,    # temporal stabilisation of CR states (off: measured, analysis.py)
    "feather_width": 10,       # px over which a sample's mask falls from 1 to 0: the one feather
                               # width of every composite (model.compositor.feather_of)
    "max_interpolated_gap": 10,  # offline: longest gap of lost frames interpolated (registration)
    "lost_hold_s": 0.5,        # live: a lost frame holds the last state this long, then ...
    "lost_ease_s": 0.5,        # ... eases to neutral over this long (analysis)
    "registration": "leds",    # how frames are registered: leds | markerless (model.registration)
    "puppet": {},              # smoothing, curves, behaviours, triggers (model.puppet; all off)
}
# Optional settings, absent by default: "neutral_median" (bool, a 3-frame median of the CR
# states, off: measured worse, model.analysis.NeutralMedian).
VIDEO_KEY = "media/session"
CHARACTERS_DIR = "characters"
DERIVED_MARK = "written_from_project"   # in a character.json this module wrote after a save
REPORTS_KEY = "train_reports"  # extra: {CR: cross-validation report}, see validation_report
TRAINED_ON_KEY = "trained_on"  # extra: {CR: model.trainer.training_record of its model}
LED_SEEDS_KEY = "led_seeds"   # extra: {frame: [[x, y] x 4]} clicked on the Capture page

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


@dataclass
class _StoredCharacter:
    """A character of the opened project not decoded yet: its document entry and its files."""
    entry: dict                                # {"folder", "manifest", "files": {rel: key}}
    files: dict[str, storage.AssetData]        # asset key -> stored file
    paths: dict[str, Path]                     # asset key -> file on disk (damaged ones too)


class Project:
    def __init__(self, template: Template, labels: Labels | None = None, *,
                 led_params: LedParams | None = None, led_reference: np.ndarray | None = None,
                 settings: dict | None = None):
        self.path: Path | None = None
        self.uid = uuid.uuid4().hex
        self.template = template
        self.labels = labels
        self.led_params = led_params or LedParams()
        self.led_reference = None if led_reference is None else np.asarray(led_reference, np.float64)
        self.settings = {**DEFAULT_SETTINGS, **(settings or {})}
        self.models: dict[str, RegionModel] = {}
        # each session video: an asset key (copied into media/) or an absolute path (linked)
        self._video_sources: list[str] = []
        self.extra: dict[str, Any] = {}
        self.problems: list[str] = []           # damaged files found when opening
        self.damaged_regions: list[str] = []    # CRs whose stored model was damaged
        self.changes = 0                        # edits since the document was created/opened
        self._saved_changes = 0
        self._assets: dict[str, storage.AssetData] = {}   # media and extra assets by key
        self._encoded_models: dict[str, tuple[RegionModel, storage.AssetData]] = {}
        self._copy_hooks: list[Callable[[Path], None]] = []
        self._released: dict[str, bytes] = {}   # assets no longer saved, kept for undo
        self._characters: dict[str, Character | _StoredCharacter] = {}
        # per character object: its encoded files, by array identity (rel -> (array, data))
        self._character_files: dict[int, dict[str, tuple[Any, storage.AssetData]]] = {}
        self._saved_characters: dict[str, tuple[int, int]] = {}  # name -> (id, revision)
        self.notes: list[str] = []              # things noticed when opening, not problems
        self.read_only = False                  # opened while another writer held it
        self._manifest_sha: str | None = None   # the manifest this document was read from
        self._lock_folder: Path | None = None   # held from open(lock=True) until close()
        self.save_warnings: list[str] = []      # what the last save could not tidy up

    # ---- creating and opening ------------------------------------------------------------------
    @classmethod
    def create(cls, path, video, labels=None, regions=None, copy_video: bool = True, *,
               overwrite: bool = False, led_params: LedParams | None = None,
               led_seeds=None, require_leds: bool = True,
               registration: str = "leds") -> "Project":
        """A new project from a calibration video, saved to ``path``.

        ``labels``/``regions`` are objects or paths to labels.json / regions.json (default
        template when None). The LEDs of the neutral frame set the pose reference and teach
        the tracker what this session's LEDs look like (LedParams' learned bounds): detected,
        or from ``led_seeds``, the technician's four clicks (TL TR BL BR, pixels of the neutral
        frame; kept as that frame's seed, as the Capture page does). When they are not found,
        LedError names the nearest frame where four were (unless ``require_leds`` is False:
        then the project has no reference yet and the Capture page asks for the clicks). A
        video file is copied into media/ (``copy_video``); an image folder is always referenced
        by its absolute path. With ``registration="markerless"`` the face's box on the neutral
        frame sets the reference instead (model.markerless; NoFaceError without a face).
        """
        from model.frames import open_source
        if registration not in REGISTRATIONS:
            raise CoartError(f"unknown registration {registration!r} (use {', '.join(REGISTRATIONS)})")
        path = Path(path)
        if path.exists() and not overwrite:
            raise ProjectSaveError(f"{path}: already exists; choose another name or overwrite it")
        template = _as_template(regions)
        labels = _as_labels(labels)
        video = Path(video)
        source = open_source(video, working_size=tuple(template.frame_size))
        try:
            n_frames = len(source)
            if labels is not None:
                labels.check(n_frames, template, source=f"labels for {video}")
            neutral = labels.neutral_frame if labels is not None else 0
            if not 0 <= neutral < n_frames:
                raise LabelError(f"neutral frame {neutral} is past the end of {video} "
                                 f"({n_frames} frames)")
            params = led_params or LedParams()
            neutral_img = source.read(neutral)
            face = None
            if registration == "markerless":
                from model.markerless import neutral_reference
                leds, face = neutral_reference(neutral_img, template, frame=neutral,
                                               where=f"neutral frame {neutral} of {video}")
            elif led_seeds is not None:
                led_seeds = parse_led_seeds(led_seeds)
                leds, params = _reference_from_seeds(neutral_img, led_seeds, params)
            else:
                leds = detect_leds(neutral_img, params)
                if leds is not None:
                    params = learn_bounds(neutral_img, leds, params)
                elif require_leds:
                    raise LedError(_leds_not_found(source, neutral, video, params))
        finally:
            source.close()
        project = cls(template, labels, led_params=params, led_reference=leds,
                      settings={"registration": registration})
        if led_seeds is not None:
            project.extra[LED_SEEDS_KEY] = {str(neutral): led_seeds.tolist()}
        if face is not None:
            from model.markerless import EXTRA_KEY
            project.extra[EXTRA_KEY] = face
        project.set_session_video(video, copy_video=copy_video)
        project._save_new(path, overwrite=overwrite)
        return project

    def _save_new(self, path: Path, *, overwrite: bool) -> None:
        """All-or-nothing: build in a hidden folder beside ``path``, then rename it into place
        (replacing an existing project only with ``overwrite``, under its lock)."""
        path = Path(path).absolute()
        _remove_stale_builds(path)
        build = path.with_name(f".{path.name}.new-{secrets.token_hex(4)}")
        try:
            self.save(build)
            lock.acquire(build, "creating")
            try:
                _move_into_place(build, path, overwrite=overwrite)
                lock.rekey(build, path)
            finally:
                lock.release(path if not build.exists() else build)
        except BaseException:
            shutil.rmtree(build, ignore_errors=True)
            self.path = None
            raise
        self.path = path
        self._adopt_moved_files(build, path)

    def _adopt_moved_files(self, old: Path, new: Path) -> None:
        def moved(data):
            if isinstance(data, storage.FileAsset) and old in data.path.parents:
                return storage.FileAsset(new / data.path.relative_to(old), data.sha256, data.size)
            return data
        self._assets = {k: moved(v) for k, v in self._assets.items()}
        self._encoded_models = {n: (m, moved(d)) for n, (m, d) in self._encoded_models.items()}
        self._character_files = {i: {rel: (a, moved(d)) for rel, (a, d) in files.items()}
                                 for i, files in self._character_files.items()}

    @classmethod
    def open(cls, path, *, strict: bool = False, lock: bool = False,
             read_only: bool = False) -> "Project":
        """Open a project folder. A damaged file is listed in ``problems`` and the rest opens;
        with ``strict`` (scripts, the CLI) the first such problem is a ProjectLoadError.
        ``lock``: hold the writers' lock until ``close()`` (ProjectLockedError naming the
        holder if another process has it), for a command that opens, works and saves.
        ``read_only``: this document refuses to save over its folder (save as elsewhere)."""
        folder = Path(path)
        if folder.name == storage.MANIFEST:
            folder = folder.parent
        if lock and storage.is_project_folder(folder):
            _acquire_lock(folder)
        try:
            project = cls._open(folder, strict)
        except BaseException:
            if lock:
                _release_lock(folder)
            raise
        if lock:
            project._lock_folder = folder
        project.read_only = read_only
        return project

    @property
    def base_manifest_sha(self) -> str | None:
        """sha256 of the manifest this document was read from (or last saved as)."""
        return self._manifest_sha

    def attach_to(self, path, base_manifest_sha: str | None) -> None:
        """Make this document (a recovery copy) the unsaved version of the project at ``path``,
        based on the manifest ``base_manifest_sha``: a save refuses if that project has been
        saved by someone else since."""
        self.path = Path(path) if path is not None else None
        self._manifest_sha = base_manifest_sha

    def close(self) -> None:
        """Release the writers' lock taken by ``open(..., lock=True)``."""
        if self._lock_folder is not None:
            _release_lock(self._lock_folder)
            self._lock_folder = None

    @classmethod
    def _open(cls, path: Path, strict: bool) -> "Project":
        loaded = storage.load_project(path)
        manifest = loaded.folder / storage.MANIFEST
        try:
            project = _decode_document(loaded.document, manifest)
        except CoartError as err:  # a field's own error (RegionError, LabelError, ...): add the file
            if isinstance(err, ProjectLoadError) and str(err).startswith(str(manifest)):
                raise
            raise ProjectLoadError(f"{manifest}: {err}") from err
        except (KeyError, TypeError, ValueError, IndexError, AttributeError, OverflowError) as err:
            raise ProjectLoadError(f"{manifest}: corrupt project document "
                                   f"({type(err).__name__}: {err})") from err
        project._attach_files(loaded)
        project._attach_characters(loaded)
        project._manifest_sha = loaded.manifest_sha
        if strict and project.problems:
            raise ProjectLoadError(project.problems[0])
        return project

    def _attach_files(self, loaded: storage.LoadedProject) -> None:
        self.path = loaded.folder
        self.problems = list(loaded.problems)
        doc = loaded.document
        for name, key in doc["models"].items():
            self._attach_model(loaded, name, key)
        for entry in doc["videos"]:
            if "asset" in entry:
                key = entry["asset"]
                if key in loaded.assets:
                    self._assets[key] = loaded.file_asset(key)
                self._video_sources.append(key)
            elif "missing" in entry:
                self.problems.append(f"{loaded.folder}: the session video {entry['missing']} was "
                                     "lost in an earlier session; link the video again")
                self._video_sources.append(entry["missing"])
            else:
                self._video_sources.append(entry["path"])
        for key in doc.get("extra_assets", []):
            if key in loaded.assets:
                self._assets[key] = loaded.file_asset(key)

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
            stored = _StoredCharacter(entry, files, paths)
            self._characters[name] = stored
            if len(files) < len(entry["files"]):
                self._settle_damaged_character(name, stored, manifest)

    def _settle_damaged_character(self, name: str, stored: _StoredCharacter, manifest: Path) -> None:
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

    def _attach_model(self, loaded: storage.LoadedProject, name: str, key: str) -> None:
        if key in loaded.damaged:
            self.damaged_regions.append(name)
            return
        if key not in loaded.assets:
            raise ProjectLoadError(f"{loaded.folder / storage.MANIFEST}: the model of region "
                                   f"{name} names asset {key!r}, which the manifest lacks")
        try:
            arrays = _upgrade_model_arrays(loaded.read_arrays(key), self.settings)
            model = RegionModel.from_arrays(arrays, region=name)
        except ProjectLoadError as err:  # unreadable or pickled: the message names the file
            self.problems.append(f"{err}; retrain region {name}")
            self.damaged_regions.append(name)
            return
        except CoartError as err:  # readable arrays that are not a model
            self.problems.append(f"{loaded.asset_path(key)}: {err}; retrain region {name}")
            self.damaged_regions.append(name)
            return
        if name not in self.template.names():
            self.problems.append(f"{loaded.asset_path(key)}: model of region {name}, which the "
                                 "template no longer has; it is dropped on the next save")
            return
        self.models[name] = model
        self._encoded_models[name] = (model, loaded.file_asset(key))

    # ---- saving ----------------------------------------------------------------------------
    def save(self, path=None) -> None:
        """Save to ``path`` (save-as) or to the project's own folder; atomic, see storage.py.
        On ProjectSaveError the document stays dirty and the previous files are untouched."""
        target = Path(path) if path is not None else self.path
        if target is None:
            raise ProjectSaveError("this project has never been saved: give it a path")
        same = self.path is not None and _same_folder(target, self.path)
        if self.read_only and same:
            raise ProjectSaveError(f"{target}: opened read-only (another program was writing "
                                   "it); save it under another name")
        expect = self._manifest_sha if same else storage.ANY_MANIFEST
        result, model_keys, characters = self._write(target, backups=storage.DEFAULT_BACKUPS,
                                                     expect=expect)
        self._adopt_saved_files(result, model_keys, characters)
        self.path = target
        self._manifest_sha = result.manifest_sha
        self._saved_changes = self.changes
        self._saved_characters = {n: (id(c), c.revision) for n, c in self._characters.items()
                                  if isinstance(c, Character)}
        self.save_warnings = result.warnings

    def save_copy(self, path, *, backups: int = 0) -> storage.SaveResult:
        """Write a full copy elsewhere (recovery) without changing ``path`` or ``dirty``,
        including the unsaved sub-documents the copy hooks hold (characters being painted)."""
        result = self._write(Path(path), backups=backups)[0]
        for hook in self._copy_hooks:
            try:
                hook(Path(path))
            except (CoartError, OSError) as err:
                raise ProjectSaveError(f"{path}: copy incomplete ({err})") from err
        return result

    def add_copy_hook(self, hook: Callable[[Path], None]) -> None:
        """Register ``hook(folder)``: after save_copy wrote the project to ``folder``, the hook
        writes the in-memory edits it owns (e.g. characters under characters/) into it, so a
        recovery copy holds everything the user has not saved yet."""
        if hook not in self._copy_hooks:
            self._copy_hooks.append(hook)

    def _write(self, target: Path, *, backups: int, expect=storage.ANY_MANIFEST):
        document, assets = self._encode()
        result = storage.save_project(target, document, assets, backups=backups,
                                      expect_manifest=expect,
                                      carry=self._foreign_character_folders(target, document))
        result.warnings.extend(_write_character_manifests(target, document["characters"],
                                                          result))
        return result, document["models"], document["characters"]

    def _encode(self) -> tuple[dict, dict[str, storage.AssetData]]:
        assets: dict[str, storage.AssetData] = {}
        model_keys: dict[str, str] = {}
        for i, name in enumerate(sorted(self.models)):
            key = f"models/{_safe_name(name, i)}.npz"
            assets[key] = self._model_asset(name)
            model_keys[name] = key
        video_entries = []
        for source in self._video_sources:
            if source in self._assets:
                assets[source] = self._assets[source]
                video_entries.append({"asset": source})
            elif source.startswith("media/"):
                video_entries.append({"missing": source})  # damaged on open; still listed
            else:
                video_entries.append({"path": source})
        extra_keys = sorted(k for k in self._assets if k.startswith("takes/"))
        assets.update({k: self._assets[k] for k in extra_keys})
        characters = self._encode_characters(assets)
        document = {
            "kind": DOCUMENT_KIND,
            "uid": self.uid,
            "template": self.template.to_dict(),
            "labels": None if self.labels is None else self.labels.to_dict(),
            "led_params": self.led_params.to_dict(),
            "led_reference": None if self.led_reference is None else self.led_reference.tolist(),
            "settings": dict(self.settings),
            "videos": video_entries,
            "models": model_keys,
            "extra": self.extra,
            "extra_assets": extra_keys,
            "characters": characters,
        }
        return document, assets

    def _foreign_character_folders(self, target: Path, document: dict) -> dict[str, Path]:
        """Folders under characters/ that are not this document's characters (unreadable or
        put there by hand): a save-as carries them along untouched."""
        if self.path is None or _same_folder(target, self.path):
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
            folder = _free_folder(name, taken)
            item = self._characters[name]
            if isinstance(item, _StoredCharacter):
                manifest = item.entry["manifest"]
                files = {rel: _outside_edit_or(item.files[key])
                         for rel, key in item.entry["files"].items() if key in item.files}
            else:
                manifest, files = self._character_assets(item)
            keys = {rel: f"{folder}/{_safe_rel(rel, i)}" for i, rel in enumerate(sorted(files))}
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
            if hit is None or hit[0] is not img or _damaged_since(hit[1]):
                hit = cache[rel] = (img, png_bytes(img))
            files[rel] = hit[1]
        for rel in set(cache) - set(images):
            del cache[rel]
        return character.manifest(), files

    def _model_asset(self, name: str) -> storage.AssetData:
        """Encoded once per model object: an unchanged model is not re-encoded or rewritten."""
        model = self.models[name]
        cached = self._encoded_models.get(name)
        if cached is None or cached[0] is not model or _damaged_since(cached[1]):
            cached = (model, npz_bytes(model.to_arrays()))
            self._encoded_models[name] = cached
        return cached[1]

    def _adopt_saved_files(self, result: storage.SaveResult, model_keys: dict[str, str],
                           characters: dict) -> None:
        """Point every asset at its stored file, so the next save copies nothing unchanged."""
        stored = {k: storage.FileAsset(result.folder / r.path, r.sha256, r.size)
                  for k, r in result.assets.items()}
        for key in self._assets:
            self._assets[key] = stored[key]
        for name, key in model_keys.items():
            self._encoded_models[name] = (self.models[name], stored[key])
        for name, entry in characters.items():
            item = self._characters[name]
            if isinstance(item, _StoredCharacter):
                item.entry = entry
                item.files = {key: stored[key] for key in entry["files"].values()}
                item.paths = {key: stored[key].path for key in entry["files"].values()}
            else:
                cache = self._character_files.get(id(item), {})
                for rel, key in entry["files"].items():
                    if rel in cache:
                        cache[rel] = (cache[rel][0], stored[key])

    # ---- editing ---------------------------------------------------------------------------
    # Every rule of editing lives in these methods, so the studio's undo commands (which only
    # call them and ``restore``), the CLI and scripts obey the same rules. Each edit announces
    # what changed through ``events`` (model.events).
    @property
    def events(self) -> DocumentEvents:
        events = self.__dict__.get("_events")
        if events is None:
            events = self.__dict__["_events"] = DocumentEvents()
        return events

    def mark_dirty(self, *aspects: str) -> None:
        """An edit happened (of ``aspects``, see model.events; none named: of something only
        its own module shows). ``changes`` becomes a revision never used before."""
        self._last_revision = max(getattr(self, "_last_revision", 0), self.changes) + 1
        self.changes = self._last_revision
        self.events.emit(aspects)

    def restore_revision(self, revision: int) -> None:
        """Undo/redo brought the document back to the state it had at ``revision`` (so undoing
        back to the saved state makes it clean again)."""
        self.changes = int(revision)
        self.events.emit(())

    @property
    def dirty(self) -> bool:
        """The one answer to "unsaved changes": an edit since the last save, or a character
        that differs from its saved state."""
        return self.changes != self._saved_changes or any(
            self.character_unsaved(n) for n, c in self._characters.items()
            if isinstance(c, Character))

    def snapshot(self, *aspects: str) -> dict:
        """A copy of the parts of the document behind ``aspects`` (template, labels, models,
        leds, settings, video), the inverse of any edit of them: ``restore(snapshot)``."""
        state: dict[str, Any] = {}
        if "template" in aspects:
            state["template"] = editing.copy_template(self.template)
        if "labels" in aspects:
            state["labels"] = editing.copy_labels(self.labels)
        if "models" in aspects:
            state["models"] = (dict(self.models), list(self.damaged_regions),
                               copy.deepcopy(self.extra.get(REPORTS_KEY)),
                               copy.deepcopy(self.extra.get(TRAINED_ON_KEY)))
        if "leds" in aspects:
            state["leds"] = (self.led_params, None if self.led_reference is None
                             else self.led_reference.copy(),
                             copy.deepcopy(self.extra.get(LED_SEEDS_KEY)))
        if "settings" in aspects:
            state["settings"] = dict(self.settings)
        if "video" in aspects:
            state["video"] = self.session_video_state()
        return state

    def restore(self, state: dict) -> None:
        if "video" in state:
            self.restore_session_video(state["video"])
        if "template" in state:
            self.template = editing.copy_template(state["template"])
        if "labels" in state:
            self.labels = editing.copy_labels(state["labels"])
        if "models" in state:
            models, damaged, reports, trained_on = state["models"]
            self.models = dict(models)
            self.damaged_regions = list(damaged)
            self._set_extra(REPORTS_KEY, copy.deepcopy(reports))
            self._set_extra(TRAINED_ON_KEY, copy.deepcopy(trained_on))
        if "leds" in state:
            params, reference, seeds = state["leds"]
            self.led_params = params
            self.led_reference = None if reference is None else reference.copy()
            self._set_extra(LED_SEEDS_KEY, copy.deepcopy(seeds))
        if "settings" in state:
            self.settings.clear()
            self.settings.update(state["settings"])
        self.mark_dirty(*state)

    def _set_extra(self, key: str, value) -> None:
        if value is None:
            self.extra.pop(key, None)
        else:
            self.extra[key] = value

    def replace_template(self, template: Template, renames: dict[str, str] | None = None
                         ) -> list[str]:
        """Make a copy of ``template`` the CR template. ``renames`` maps old CR names to new
        ones. A CR whose polygon or muscles changed loses its model (and report); a renamed CR
        keeps its model, report and the labels' per-CR overrides under the new name. Returns
        the CRs whose model was dropped. Template problems (Template.problems) are shown, not
        refused: a technician edits through unfinished states."""
        if not isinstance(template, Template):
            raise RegionError(f"a CR template must be a Template, got {type(template).__name__}")
        renames = dict(renames or {})
        kept = editing.surviving_names(self.template, template, self.models, renames)
        dropped = sorted(set(self.models) - set(kept.values()))
        reports = self.extra.get(REPORTS_KEY)
        self.models = {new: self.models[old] for new, old in kept.items()}
        if reports is not None:
            self.extra[REPORTS_KEY] = {new: reports[old] for new, old in kept.items()
                                       if old in reports}
        records = self.extra.get(TRAINED_ON_KEY)
        if records is not None:
            self.extra[TRAINED_ON_KEY] = {new: records[old] for new, old in kept.items()
                                          if old in records}
        names = set(template.names())
        self.damaged_regions = [renames.get(n, n) for n in self.damaged_regions
                                if renames.get(n, n) in names and renames.get(n, n) not in kept]
        self.template = editing.copy_template(template)
        aspects = ["template", "models"]
        if renames:
            self.labels = editing.renamed_labels(self.labels, renames)
            aspects.append("labels")
        self.mark_dirty(*aspects)
        return dropped

    def models_dropped_by(self, template: Template, renames: dict[str, str] | None = None
                          ) -> list[str]:
        """The CRs whose model ``replace_template(template, renames)`` would drop."""
        kept = editing.surviving_names(self.template, template, self.models, dict(renames or {}))
        return sorted(set(self.models) - set(kept.values()))

    def set_labels(self, labels: Labels | None) -> None:
        """Make a copy of ``labels`` the labels (problems are reported by Labels.validate,
        not refused: a technician edits through invalid states)."""
        self.labels = editing.copy_labels(labels)
        self.mark_dirty("labels")

    def set_led_params(self, params: LedParams) -> None:
        if not isinstance(params, LedParams):
            raise LedError(f"LED parameters must be LedParams, got {type(params).__name__}")
        self.led_params = params
        self.mark_dirty("leds")

    def set_setting(self, key: str, value) -> None:
        """Change one setting (DEFAULT_SETTINGS), validated: CoartError naming it."""
        if key not in DEFAULT_SETTINGS:
            raise CoartError(f"unknown setting {key!r} (settings are "
                             f"{', '.join(DEFAULT_SETTINGS)})")
        try:
            checked = _decode_settings({**self.settings, key: value})
        except ProjectLoadError as err:
            raise CoartError(str(err)) from None
        self.settings[key] = checked[key]
        self.mark_dirty("settings")

    def seed_leds(self, frame: int, points) -> None:
        """The technician's four clicked LEDs (TL, TR, BL, BR) on ``frame`` of the session
        video: tracking restarts from them there; on the neutral frame they are also the LED
        reference (the pose every frame is warped onto). LedError for a bad seed."""
        frame, pts = self.checked_seed(frame, points)
        seeds = copy.deepcopy(self.extra.get(LED_SEEDS_KEY)) or {}
        if not isinstance(seeds, dict):
            seeds = {}
        seeds[str(frame)] = pts.tolist()
        self.extra[LED_SEEDS_KEY] = seeds
        if frame == (self.labels.neutral_frame if self.labels is not None else 0):
            self.led_reference = pts.copy()
        self.mark_dirty("leds")

    def checked_seed(self, frame, points) -> tuple[int, np.ndarray]:
        try:
            frame = int(frame)
            pts = np.asarray(points, np.float64)
        except (TypeError, ValueError):
            raise LedError(f"LED seed on frame {frame!r}: not a frame number and four "
                           "[x, y] points") from None
        w, h = self.template.frame_size
        if frame < 0:
            raise LedError(f"LED seed on frame {frame}: frames start at 0")
        if pts.shape != (4, 2) or not np.isfinite(pts).all():
            raise LedError(f"LED seed on frame {frame}: needs four finite [x, y] points "
                           f"(TL, TR, BL, BR), got shape {pts.shape}")
        if (pts < 0).any() or (pts[:, 0] > w).any() or (pts[:, 1] > h).any():
            raise LedError(f"LED seed on frame {frame}: a point lies outside the {w}x{h} frame")
        return frame, pts

    def check_led_seeds(self) -> None:
        """LedError naming the first malformed stored seed (led_seeds() skips them)."""
        seeds = self.extra.get(LED_SEEDS_KEY)
        if seeds is None:
            return
        if not isinstance(seeds, dict):
            raise LedError(f"{self.path or 'project'}: led_seeds must map frames to four "
                           f"[x, y] points, got {type(seeds).__name__}")
        for frame, points in seeds.items():
            try:
                self.checked_seed(frame, points)
            except LedError as err:
                raise LedError(f"{self.path or 'project'}: stored {err}; seed that frame "
                               "again") from None

    def replace_session(self, video, labels: Labels | None = None,
                        led_reference: np.ndarray | None = None, *,
                        copy_video: bool = True) -> None:
        """A new calibration video (a recorded session) with its labels and LED reference.
        The models, their reports and the seeds belonged to the old video: they go."""
        if led_reference is not None:
            led_reference = np.asarray(led_reference, np.float64)
            if led_reference.shape != (4, 2) or not np.isfinite(led_reference).all():
                raise LedError("the LED reference must be four finite [x, y] points")
        self.set_session_video(video, copy_video=copy_video)
        self.labels = editing.copy_labels(labels)
        self.led_reference = led_reference
        self.models = {}
        self.damaged_regions = []
        self.extra.pop(REPORTS_KEY, None)
        self.extra.pop(LED_SEEDS_KEY, None)
        self.mark_dirty("video", "labels", "leds", "models")

    def replace_models(self, models: dict[str, RegionModel],
                       reports: dict[str, dict] | None = None,
                       trained_on: dict[str, dict] | None = None) -> None:
        """Newly trained models (and their cross-validation reports) replace those of the same
        CRs; a retrained CR is no longer damaged, and a model without a new report loses the
        old one (it described another model)."""
        unknown = sorted(set(models) - set(self.template.names()))
        if unknown:
            raise TrainingError(f"models for unknown CR(s) {', '.join(unknown)}")
        self.models = {**self.models, **models}
        old_reports = self.extra.get(REPORTS_KEY) or {}
        new_reports = {k: v for k, v in old_reports.items() if k not in models}
        new_reports.update(copy.deepcopy(reports or {}))
        self._set_extra(REPORTS_KEY, new_reports or None)
        # What each new model was trained on (stale_regions); one without a record is never stale.
        records = {k: v for k, v in (self.extra.get(TRAINED_ON_KEY) or {}).items()
                   if k not in models}
        records.update(copy.deepcopy(trained_on or {}))
        self._set_extra(TRAINED_ON_KEY, records or None)
        self.damaged_regions = [n for n in self.damaged_regions if n not in models]
        self.mark_dirty("models")

    def put_asset(self, key: str, data: bytes) -> None:
        """Store a binary file of another module (a take) under ``takes/``; saved with the project."""
        if not key.startswith("takes/"):
            raise ProjectSaveError(f"asset {key!r}: other modules' files go under takes/")
        self._assets[key] = data
        self.mark_dirty()

    def release_asset(self, key: str) -> None:
        """Stop saving ``key`` (a deleted take): its bytes stay in memory so an undo can
        ``retain_asset`` it, and its file goes at the next save."""
        data = self._assets.pop(key, None)
        if data is None:
            return
        self._released[key] = self.read_asset_data(data)
        self.mark_dirty()

    def retain_asset(self, key: str) -> None:
        """Undo release_asset."""
        data = self._released.pop(key, None)
        if data is not None:
            self._assets[key] = data
            self.mark_dirty()

    def read_asset(self, key: str) -> bytes:
        data = self._assets.get(key)
        if data is None:
            raise ProjectLoadError(f"{self.path}: no asset {key!r} in this project")
        return self.read_asset_data(data)

    @staticmethod
    def read_asset_data(data: storage.AssetData) -> bytes:
        if isinstance(data, storage.FileAsset):
            try:
                return data.path.read_bytes()
            except OSError as err:
                raise ProjectLoadError(f"{data.path}: cannot read ({err.strerror})") from err
        return data

    # ---- characters (a sub-document saved in the project's transaction) ---------------------
    def character_names(self) -> list[str]:
        return sorted(self._characters)

    def characters(self) -> list[str]:
        """Names of the project's characters."""
        return self.character_names()

    def character(self, name: str) -> Character:
        """The character ``name``, decoded from the project's files the first time."""
        item = self._characters.get(name)
        if item is None:
            raise CharacterError(f"{self.path or 'the project'}: no character {name!r}")
        if isinstance(item, Character):
            return item
        character = self._decode_character(name, item)
        self._characters[name] = character
        self._saved_characters[name] = (id(character), character.revision)
        return character

    def _decode_character(self, name: str, stored: _StoredCharacter) -> Character:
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

    def check_character_name(self, name: str, *, replacing: bool = False) -> None:
        """CharacterError unless ``name`` can name a new character of this project (or, with
        ``replacing``, any character)."""
        if not isinstance(name, str) or not name.strip() or "/" in name or "\\" in name \
                or name.startswith(".") or len(name) > 100 or "\x00" in name:
            raise CharacterError(f"character name {str(name)[:80]!r} must be a plain folder name "
                                 "(not empty, no slash, not starting with a dot, at most 100 "
                                 "characters)")
        if name in self._characters and not replacing:
            raise CharacterError(f"the project already has a character {name!r} (replace it "
                                 "explicitly, e.g. populate --force)")

    def add_character(self, character: Character, *, replace: bool = False) -> Character | None:
        """Add ``character`` under its name; with ``replace`` an existing one of that name is
        replaced and returned (for undo), else that is a CharacterError."""
        self.check_character_name(character.name, replacing=replace)
        old = self.character(character.name) if character.name in self._characters else None
        character.path = None   # the project's now: never written back to where it came from
        self._characters[character.name] = character
        self.mark_dirty()
        return old

    def remove_character(self, name: str) -> Character:
        character = self.character(name)
        del self._characters[name]
        self.mark_dirty()
        return character

    def rename_character(self, old: str, new: str) -> None:
        self.check_character_name(new)
        character = self.character(old)
        character.rename(new)
        del self._characters[old]
        self._characters[new] = character
        self.mark_dirty()

    def character_unsaved(self, name: str) -> bool:
        """True when ``name`` differs from the saved project (new, edited or renamed)."""
        item = self._characters.get(name)
        if item is None or isinstance(item, _StoredCharacter):
            return False
        return self._saved_characters.get(name) != (id(item), item.revision)

    # ---- engine ----------------------------------------------------------------------------
    @property
    def videos(self) -> list[str]:
        """The session videos: paths relative to the project folder, or absolute when linked."""
        return [self._relative(s) for s in self._video_sources]

    def _relative(self, source: str) -> str:
        data = self._assets.get(source)
        if isinstance(data, storage.FileAsset) and self.path is not None:
            try:
                return data.path.relative_to(self.path).as_posix()
            except ValueError:
                pass
        return source

    def video_path(self, index: int = 0) -> Path:
        if not self._video_sources:
            raise SourceError("this project has no session video")
        source = self._video_sources[index]
        data = self._assets.get(source)
        if isinstance(data, storage.FileAsset):
            return data.path
        if source.startswith("media/"):
            raise SourceError(f"{self.path}: the session video {source} is damaged or missing "
                              "(see the problems reported when the project was opened)")
        return Path(source)

    def set_session_video(self, video, *, copy_video: bool = True) -> None:
        """Make ``video`` the calibration video (copied into media/ at the next save, or linked)."""
        video = Path(video).resolve()
        for key in self._video_sources:
            self._assets.pop(key, None)
        if copy_video and video.is_file():
            key = VIDEO_KEY + (video.suffix.lower() or ".mp4")
            self._assets[key] = storage.FileAsset(video)
            self._video_sources = [key]
        else:
            self._video_sources = [str(video)]
        self.mark_dirty()

    def session_video_state(self) -> tuple:
        """An opaque snapshot of which video is the session video, for undo."""
        return (list(self._video_sources),
                {k: self._assets[k] for k in self._video_sources if k in self._assets})

    def restore_session_video(self, state: tuple) -> None:
        sources, assets = state
        for key in self._video_sources:
            self._assets.pop(key, None)
        self._assets.update(assets)
        self._video_sources = list(sources)
        self.mark_dirty()

    def training_source(self):
        from model.frames import open_source
        return open_source(self.video_path(), working_size=tuple(self.template.frame_size))

    def untrained_regions(self) -> list[str]:
        return [n for n in self.template.names() if n not in self.models]

    def _check_trainable(self, regions) -> None:
        if self.labels is None:
            raise TrainingError("the project has no labels yet: label the calibration video first")
        if self.led_reference is None:
            raise LedError("the project has no LED reference (LEDs of the neutral frame)")
        unknown = sorted(set(regions or []) - set(self.template.names()))
        if unknown:
            raise TrainingError(f"unknown region(s) {', '.join(unknown)}; the template has "
                                f"{', '.join(self.template.names())}")

    def led_seeds(self) -> dict[int, np.ndarray]:
        """Frames of the session video whose LEDs the technician clicked (Capture page), as
        frame -> (4, 2); malformed entries are ignored (the seed is an aid, not a requirement)."""
        return parse_stored_seeds(self.extra.get(LED_SEEDS_KEY))

    def _training_normaliser(self):
        from model.warp import PoseNormaliser
        return PoseNormaliser(self.led_reference, tuple(self.template.frame_size),
                              int(self.settings["laplacian_ksize"]), roi=self.template.union_bbox())

    def training_data(self, regions=None, *, progress: Progress = None, cancel: Cancel = None):
        """Per CR, the descriptor vectors and labels of its training frames
        (model.training.TrainingData), e.g. for cross_validate()."""
        from model.training import collect_training_data
        self._check_trainable(regions)
        source = self.training_source()
        try:
            self.labels.check(len(source), self.template)
            return collect_training_data(source, self.template, self.labels,
                                         self._training_normaliser(), regions,
                                         led_params=self.led_params, led_seeds=self.led_seeds(),
                                         registrar=registrar_for(self),
                                         progress=progress, cancel=cancel)
        finally:
            source.close()

    def train(self, method: str | None = None, regions=None, *, validate: bool = False,
              progress: Progress = None, cancel: Cancel = None):
        """Train every CR (or those named in ``regions``) and keep the models (and, with
        ``validate``, their cross-validation reports). A CR that cannot be trained does not
        stop the others: the returned model.trainer.TrainingOutcome lists it in ``failures``."""
        from model.trainer import TrainingInputs, train_regions
        method = method or self.settings["method"]
        if method not in METHODS:
            raise TrainingError(f"unknown training method {method!r} (use {', '.join(METHODS)})")
        self._check_trainable(regions)
        outcome = train_regions(TrainingInputs.from_project(self), method, regions,
                                validate=validate, progress=progress, cancel=cancel)
        if outcome.models:
            self.replace_models(outcome.models, outcome.reports,
                                {name: outcome.inputs.record(name) for name in outcome.models})
        return outcome

    def validate(self, regions=None, *, progress: Progress = None, cancel: Cancel = None) -> dict:
        """Leave-one-take-out cross-validation of every trained CR (or those named), with each
        model's own method; the reports are kept in the project (``extra["train_reports"]``)."""
        from model.training import validation_report
        names = [n for n in (regions or self.template.names()) if n in self.models]
        data = self.training_data(names, progress=progress and (lambda f, t: progress(0.5 * f, t)),
                                  cancel=cancel)
        reports = dict(self.extra.get(REPORTS_KEY) or {})
        for j, name in enumerate(names):
            if progress is not None:
                progress(0.5 + 0.5 * j / max(len(names), 1), f"cross-validating {name}")
            reports[name] = validation_report(data[name], self.models[name].method, cancel=cancel)
        self.extra[REPORTS_KEY] = reports
        self.mark_dirty("models")
        return {n: reports[n] for n in names}

    def stale_regions(self) -> dict[str, str]:
        """{CR: what changed since its model was trained} for the CRs whose model was trained
        on other labels, polygon, registration or descriptor than the project's now (models
        without a record of what they were trained on count as fresh)."""
        from model.trainer import changed_since, training_record
        records = self.extra.get(TRAINED_ON_KEY) or {}
        stale = {}
        for name in self.template.names():
            record = records.get(name)
            if name not in self.models or not isinstance(record, dict):
                continue
            current = training_record(
                self.template, self.labels, name, led_params=self.led_params,
                led_reference=self.led_reference, led_seeds=self.led_seeds(),
                laplacian_ksize=int(self.settings["laplacian_ksize"]),
                registration=self.settings.get("registration", "leds"))
            changed = changed_since(record, current)
            if changed:
                stale[name] = ", ".join(changed)
        return stale

    def training_summary(self) -> dict[str, str]:
        """One line per CR: how it is trained, or why it is not."""
        summary = {}
        for name in self.template.names():
            model = self.models.get(name)
            if model is not None:
                summary[name] = (f"{model.method}, {model.signatures.shape[1]} components, "
                                 f"{len(model.muscle)} training frames")
            elif name in self.damaged_regions:
                summary[name] = "stored model damaged: retrain"
            else:
                summary[name] = "untrained"
        return summary

    def analyzer(self, *, session: bool = False):
        """The project's Analyzer; `session`: the video to analyse is the session video, whose
        frames the technician's seeds refer to (model.registration.is_session_video)."""
        from model.analysis import Analyzer
        untrained = self.untrained_regions()
        if untrained:
            damaged = [n for n in untrained if n in self.damaged_regions]
            files = [p for p in self.problems if "models/" in p][:1]
            note = (f" (stored model damaged: {'; '.join([', '.join(damaged)] + files)})"
                    if damaged else "")
            raise TrainingError(f"{self.path or 'project'}: untrained CR"
                                f"{'s' if len(untrained) > 1 else ''}: {', '.join(untrained)}"
                                f"{note}; train before analysing")
        if self.led_reference is None:
            raise LedError("the project has no LED reference (LEDs of the neutral frame)")
        return Analyzer.from_project(self, session=session)


# ---- the LED reference ------------------------------------------------------------------------

# How far `create` looks for a frame with four LEDs to suggest when the neutral frame has none.
NEAREST_LEDS_SEARCH = 300


def _reference_from_seeds(img: np.ndarray, seeds, params: LedParams) -> tuple[np.ndarray, LedParams]:
    """The reference LEDs from four clicks on the neutral frame (each snapped to its blob when
    one is there; a hidden LED stays where it was clicked) and the bounds learned from the
    LEDs that were visible."""
    clicks = parse_led_seeds(seeds)
    points, found = reference_from_clicks(img, clicks, params)
    return points, learn_bounds(img, points, params, visible=found) if found.any() else params


def parse_led_seeds(seeds) -> np.ndarray:
    """Four (x, y) clicks, TL TR BL BR: an array-like or the text "x,y x,y x,y x,y"."""
    if isinstance(seeds, str):
        try:
            seeds = [[float(v) for v in pair.split(",")] for pair in seeds.replace(";", " ").split()]
        except ValueError:
            raise LedError(f"LED seeds {seeds!r}: expected four x,y pairs, e.g. "
                           f"\"86,82 234,88 86,112 234,118\" (TL TR BL BR)") from None
    try:
        points = np.asarray(seeds, np.float64)
    except (TypeError, ValueError):
        points = np.zeros(0)
    if points.shape != (4, 2) or not np.isfinite(points).all():
        raise LedError(f"LED seeds need four x,y pairs (TL TR BL BR), got {np.asarray(seeds, dtype=object).tolist()!r}")
    return points


def _leds_not_found(source, neutral: int, video, params: LedParams) -> str:
    """The message when the neutral frame's LEDs are not found: the nearest frame (within
    NEAREST_LEDS_SEARCH) where four were, and how to seed them."""
    nearest = None
    stop = min(len(source), neutral + NEAREST_LEDS_SEARCH + 1)
    start = max(0, neutral - NEAREST_LEDS_SEARCH)
    for i in range(start, stop):  # in order: a video decodes onwards without seeking
        if i == neutral:
            continue
        if detect_leds(source.read(i), params) is not None and (nearest is None or abs(i - neutral) < abs(nearest - neutral)):
            nearest = i
        if nearest is not None and i > neutral and i - neutral >= abs(nearest - neutral):
            break
    where = (f"; four LEDs were found in frame {nearest}" if nearest is not None
             else f"; none were found within {NEAREST_LEDS_SEARCH} frames of it")
    return (f"LEDs not found in neutral frame {neutral} of {video}{where}; click them: "
            f"--seed-leds \"x,y x,y x,y x,y\" (TL TR BL BR, pixels of frame {neutral}), "
            f"or New Project in the studio and Seed LEDs on the Capture page")


# ---- decoding (every check names the field; the caller adds the file) -------------------------

MAX_SEED_FRAME = 10_000_000


def parse_stored_seeds(raw) -> dict[int, np.ndarray]:
    """extra["led_seeds"] ({"frame": [[x, y] x4]}) as {frame: (4, 2) float64}; anything
    malformed (not a mapping, a bad frame key, not four finite points) is skipped, never raised."""
    seeds: dict[int, np.ndarray] = {}
    if not isinstance(raw, dict):
        return seeds
    for frame, points in raw.items():
        try:
            text = str(frame)
            if not (text.isascii() and text.isdigit() and len(text) <= 8):
                continue
            pts = np.asarray(points, np.float64)
            if pts.shape == (4, 2) and np.isfinite(pts).all() and int(text) <= MAX_SEED_FRAME:
                seeds[int(text)] = pts
        except (TypeError, ValueError, OverflowError):
            continue
    return seeds


def _decode_document(doc: dict, manifest: Path) -> Project:
    if doc.get("kind") != DOCUMENT_KIND:
        raise ProjectLoadError(f"{manifest}: not a CoArt Studio project document "
                               f"(kind {str(doc.get('kind'))[:40]!r})")
    template = Template.from_dict(doc["template"], source="template")
    labels = None if doc.get("labels") is None else Labels.from_dict(doc["labels"], source="labels")
    led_params = LedParams.from_dict(doc["led_params"])
    project = Project(template, labels, led_params=led_params,
                      led_reference=_decode_leds(doc.get("led_reference")),
                      settings=_decode_settings(doc["settings"]))
    if not isinstance(doc["uid"], str):
        raise ProjectLoadError("uid must be a string")
    project.uid = doc["uid"]
    if not isinstance(doc.get("extra"), dict):
        raise ProjectLoadError("extra must be an object")
    project.extra = doc["extra"]
    _check_references(doc)
    return project


def _upgrade_model_arrays(arrays: dict[str, np.ndarray], settings: dict) -> dict[str, np.ndarray]:
    """Models saved before training.py recorded each part of its descriptor were trained
    without that part (no blur, no feather weighting) on the project's Laplacian: record
    exactly that, so they keep analysing as they were trained."""
    as_trained = {"laplacian_ksize": np.array(settings["laplacian_ksize"], np.int64),
                  "blur": np.array(0.0, np.float64), "feather_width": np.array(0.0, np.float64)}
    return {**as_trained, **arrays}


def _decode_leds(value) -> np.ndarray | None:
    if value is None:
        return None
    leds = np.asarray(value, dtype=np.float64)
    if leds.shape != (4, 2) or not np.isfinite(leds).all():
        raise ProjectLoadError("led_reference must be four finite [x, y] points")
    return leds


def _decode_settings(value) -> dict:
    if not isinstance(value, dict):
        raise ProjectLoadError("settings must be an object")
    settings = {**DEFAULT_SETTINGS, **value}
    k = settings["laplacian_ksize"]
    if type(k) is not int or k % 2 == 0 or not 1 <= k <= 31:
        raise ProjectLoadError(f"settings: laplacian_ksize must be an odd integer 1..31, got {k!r}")
    if settings["method"] not in METHODS:
        raise ProjectLoadError(f"settings: method must be one of {', '.join(METHODS)}")
    if type(settings["stabilisation"]) is not bool:
        raise ProjectLoadError("settings: stabilisation must be true or false")
    if type(settings.get("neutral_median", False)) is not bool:
        raise ProjectLoadError("settings: neutral_median must be true or false")
    width = settings["feather_width"]
    if type(width) not in (int, float) or not 0 <= width <= 1000:
        raise ProjectLoadError(f"settings: feather_width must be a number 0..1000, got {width!r}")
    if settings["registration"] not in REGISTRATIONS:
        raise ProjectLoadError(f"settings: registration must be one of {', '.join(REGISTRATIONS)}")
    from model.puppet import check_puppet_settings   # late: model.puppet imports the analysis
    try:   # validated, but kept as written (its users fill in the defaults): saves stay byte-identical
        check_puppet_settings(settings["puppet"])
    except CoartError as err:
        raise ProjectLoadError(str(err)) from None
    return settings


def _check_references(doc: dict) -> None:
    models, videos, extra_assets = doc["models"], doc["videos"], doc.get("extra_assets", [])
    if not (isinstance(models, dict) and all(isinstance(v, str) for v in models.values())):
        raise ProjectLoadError("models must map region names to asset names")
    if not (isinstance(videos, list) and all(
            isinstance(v, dict) and len(v) == 1 and isinstance(next(iter(v.values())), str)
            and next(iter(v)) in ("asset", "path", "missing") for v in videos)):
        raise ProjectLoadError("videos must be a list of {\"asset\"|\"path\"|\"missing\": NAME}")
    if not (isinstance(extra_assets, list) and all(isinstance(k, str) for k in extra_assets)):
        raise ProjectLoadError("extra_assets must be a list of asset names")
    characters = doc.get("characters")
    if characters is None:
        return
    if not isinstance(characters, dict):
        raise ProjectLoadError("characters must map names to character entries")
    for name, entry in characters.items():
        if not (isinstance(entry, dict) and isinstance(entry.get("folder"), str)
                and isinstance(entry.get("manifest"), dict)
                and isinstance(entry.get("files"), dict)
                and all(isinstance(r, str) and isinstance(k, str)
                        and k.startswith(entry["folder"] + "/")
                        for r, k in entry["files"].items())):
            raise ProjectLoadError(f"character {name[:80]!r}: needs a folder, a manifest and "
                                   "files inside that folder")


def _safe_name(name: str, index: int) -> str:
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:40]
    return safe if safe and safe[0].isalnum() else f"region{index}"


def _as_template(regions) -> Template:
    if regions is None:
        return load_default_template()
    if isinstance(regions, Template):
        regions.validate()
        return regions
    return Template.load(regions)


def _as_labels(labels) -> Labels | None:
    if labels is None or isinstance(labels, Labels):
        return labels
    return Labels.load(labels)



# ---- characters on disk ----------------------------------------------------------------------

def _free_folder(name: str, taken: set[str]) -> str:
    """``characters/NAME`` with NAME made a safe file name, unique among ``taken``."""
    safe = "".join(c if _plain_char(c) else "_" for c in name)[:60].lstrip(".-")
    safe = safe or "character"
    folder, n = f"{CHARACTERS_DIR}/{safe}", 2
    while folder in taken:
        folder, n = f"{CHARACTERS_DIR}/{safe}_{n}", n + 1
    taken.add(folder)
    return folder


def _plain_char(c: str) -> bool:
    return (c.isascii() and c.isalnum()) or c in "-_."


def _safe_rel(rel: str, index: int) -> str:
    parts = []
    for part in rel.split("/"):
        safe = "".join(c if _plain_char(c) else "_" for c in part)
        parts.append(safe if safe and (safe[0].isalnum() or safe[0] == "_") else f"_{safe}")
    return "/".join(parts) or f"file{index}"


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
            import json
            if json.loads(path.read_text(encoding="utf-8")).get(DERIVED_MARK) is True:
                path.unlink()
                if not any(sub.iterdir()):
                    sub.rmdir()
        except (OSError, ValueError, AttributeError) as err:
            warnings.append(f"{path}: could not tidy ({err})")
    return warnings


def _damaged_since(data: storage.AssetData) -> bool:
    """A stored file that no longer verifies: re-encode it from memory (a save repairs)."""
    return (isinstance(data, storage.FileAsset) and data.sha256 is not None
            and not storage.file_intact(data.path, data.sha256))


def _outside_edit_or(data: storage.AssetData) -> storage.AssetData:
    """A character file of a not-yet-decoded character that changed on disk since it was
    opened was painted over outside the studio: save what is there now (hashed afresh)."""
    if _damaged_since(data):
        return storage.FileAsset(data.path)
    return data


def _same_folder(a: Path, b: Path) -> bool:
    try:
        return os.path.realpath(a) == os.path.realpath(b)
    except OSError:
        return False


def _acquire_lock(folder: Path) -> None:
    lock.acquire(folder, "open for writing")


def _release_lock(folder: Path) -> None:
    lock.release(folder)


def _remove_stale_builds(path: Path) -> None:
    """Hidden folders left beside ``path`` by an interrupted create (nobody holds them)."""
    for pattern in (f".{path.name}.new-*", f".{path.name}.old-*"):
        for stale in path.parent.glob(pattern):
            if stale.is_dir() and not stale.is_symlink() and lock.holder(stale) is None:
                shutil.rmtree(stale, ignore_errors=True)


def _looks_like_interrupted_create(path: Path) -> bool:
    """A folder with no manifest holding only what a save writes (an older, interrupted
    create): safe to replace with --force."""
    allowed = set(storage.ASSET_DIRS) | {storage.BACKUP_DIR, lock.LOCK_FILE}
    try:
        return all(p.name in allowed or p.name.endswith(".tmp") for p in path.iterdir())
    except OSError:
        return False


def _move_into_place(build: Path, path: Path, *, overwrite: bool) -> None:
    if not os.path.lexists(path):
        os.rename(build, path)
        return
    if not overwrite:
        raise ProjectSaveError(f"{path}: already exists; choose another name or overwrite it")
    if path.is_symlink() or not path.is_dir():
        raise ProjectSaveError(f"{path}: exists and is not a folder; not replacing it")
    if not storage.is_project_folder(path):
        if not _looks_like_interrupted_create(path):
            raise ProjectSaveError(f"{path}: is not a CoArt project; not replacing it")
    old = path.with_name(f".{path.name}.old-{secrets.token_hex(4)}")
    with lock.holding(path, "replacing"):
        os.rename(path, old)
        os.rename(build, path)
    shutil.rmtree(old, ignore_errors=True)
