"""The project on disk: creating, opening, locking and saving a ``NAME.coart/`` folder.

``ProjectFiles`` is a part of ``model.project.Project`` (a mixin): it turns the document into
``project.json`` plus its asset files and back (the field checks are in model/project_format.py,
the transaction in model/storage.py, the characters' files in model/project_character_files.py).
What it keeps between saves, so an unchanged file is neither re-encoded nor rewritten: every
asset's stored file (``_assets``), each model's encoded file (``_encoded_models``) and the
manifest this document was read from (``_manifest_sha``, a save refuses when it changed).
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from model import lock, storage
from model.character import Character
from model.errors import CoartError, LabelError, LedError, ProjectLoadError, ProjectSaveError
from model.fileio import npz_bytes
from model.labels import Labels
from model.leds import LedParams, detect_leds, learn_bounds, reference_from_clicks
from model.project_format import (DOCUMENT_KIND, LED_SEEDS_KEY, check_references,
                                  decode_leds, decode_settings, safe_name, upgrade_model_arrays)
from model.regions import Template, load_default_template
from model.registration import METHODS as REGISTRATIONS
from model.training import RegionModel

if TYPE_CHECKING:
    from model.project import Project


class ProjectFiles:
    """Creating, opening and saving the project's folder (a part of model.project.Project)."""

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
            neutral = _checked_neutral(source, labels, template, video)
            leds, params, face, led_seeds = _neutral_reference(
                source, neutral, template, video, registration, led_params or LedParams(),
                led_seeds, require_leds)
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
        build = path.with_name(f".{path.name}.new-{os.urandom(4).hex()}")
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
            project = _decode_document(cls, loaded.document, manifest)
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

    def _attach_model(self, loaded: storage.LoadedProject, name: str, key: str) -> None:
        if key in loaded.damaged:
            self.damaged_regions.append(name)
            return
        if key not in loaded.assets:
            raise ProjectLoadError(f"{loaded.folder / storage.MANIFEST}: the model of region "
                                   f"{name} names asset {key!r}, which the manifest lacks")
        try:
            arrays = upgrade_model_arrays(loaded.read_arrays(key), self.settings)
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
        same = self.path is not None and same_folder(target, self.path)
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
        result.warnings.extend(self._tidy_character_folders(target, document["characters"],
                                                            result))
        return result, document["models"], document["characters"]

    def _encode(self) -> tuple[dict, dict[str, storage.AssetData]]:
        assets: dict[str, storage.AssetData] = {}
        model_keys: dict[str, str] = {}
        for i, name in enumerate(sorted(self.models)):
            key = f"models/{safe_name(name, i)}.npz"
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

    def _model_asset(self, name: str) -> storage.AssetData:
        """Encoded once per model object: an unchanged model is not re-encoded or rewritten."""
        model = self.models[name]
        cached = self._encoded_models.get(name)
        if cached is None or cached[0] is not model or damaged_since(cached[1]):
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
        self._adopt_saved_characters(characters, stored)


# ---- the neutral frame of a new project -------------------------------------------------------

def _checked_neutral(source, labels: Labels | None, template: Template, video: Path) -> int:
    """The neutral frame of ``labels`` (0 without), once the labels fit the video."""
    n_frames = len(source)
    if labels is not None:
        labels.check(n_frames, template, source=f"labels for {video}")
    neutral = labels.neutral_frame if labels is not None else 0
    if not 0 <= neutral < n_frames:
        raise LabelError(f"neutral frame {neutral} is past the end of {video} "
                         f"({n_frames} frames)")
    return neutral


def _neutral_reference(source, neutral: int, template: Template, video: Path, registration: str,
                       params: LedParams, led_seeds, require_leds: bool):
    """(reference points or None, LED parameters, markerless face or None, the seeds) from the
    neutral frame: the face's box (markerless), the technician's clicks, or the detected LEDs."""
    img = source.read(neutral)
    if registration == "markerless":
        from model.markerless import neutral_reference
        leds, face = neutral_reference(img, template, frame=neutral,
                                       where=f"neutral frame {neutral} of {video}")
        return leds, params, face, led_seeds
    if led_seeds is not None:
        led_seeds = parse_led_seeds(led_seeds)
        leds, params = _reference_from_seeds(img, led_seeds, params)
        return leds, params, None, led_seeds
    leds = detect_leds(img, params)
    if leds is not None:
        params = learn_bounds(img, leds, params)
    elif require_leds:
        raise LedError(_leds_not_found(source, neutral, video, params))
    return leds, params, None, None


# ---- the LED reference ------------------------------------------------------------------------

# How far `create` looks for a frame with four LEDs to suggest when the neutral frame has none.
NEAREST_LEDS_SEARCH = 300


def _reference_from_seeds(img: np.ndarray, seeds, params: LedParams) -> tuple[np.ndarray, LedParams]:
    """The reference LEDs from four clicks on the neutral frame (each snapped to its blob when
    one is there; a hidden LED stays where it was clicked) and the bounds learned from the
    LEDs that were visible."""
    clicks = _seeds_on_frame(parse_led_seeds(seeds), img.shape[1], img.shape[0])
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


# Two clicks closer than this are one point: four of them cannot span the glasses' rectangle.
MIN_SEED_SPACING_PX = 2.0


def _seeds_on_frame(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """The four clicks when each is on the neutral frame and no two coincide, else LedError."""
    outside = [(x, y) for x, y in points if not (0 <= x < width and 0 <= y < height)]
    if outside:
        raise LedError(f"LED seed ({outside[0][0]:g}, {outside[0][1]:g}) is outside the "
                       f"{width}x{height} neutral frame (seeds are its pixels, TL TR BL BR)")
    gaps = np.linalg.norm(points[:, None] - points[None], axis=-1)[np.triu_indices(4, 1)]
    if gaps.min() < MIN_SEED_SPACING_PX:
        raise LedError(f"LED seeds {points.tolist()!r}: two of the four points coincide; click "
                       "each LED once (TL TR BL BR)")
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


# ---- opening -----------------------------------------------------------------------------------

def _decode_document(project_class: type, doc: dict, manifest: Path):
    if doc.get("kind") != DOCUMENT_KIND:
        raise ProjectLoadError(f"{manifest}: not a CoArt Studio project document "
                               f"(kind {str(doc.get('kind'))[:40]!r})")
    template = Template.from_dict(doc["template"], source="template")
    labels = None if doc.get("labels") is None else Labels.from_dict(doc["labels"], source="labels")
    led_params = LedParams.from_dict(doc["led_params"])
    project = project_class(template, labels, led_params=led_params,
                            led_reference=decode_leds(doc.get("led_reference")),
                            settings=decode_settings(doc["settings"]))
    if not isinstance(doc["uid"], str):
        raise ProjectLoadError("uid must be a string")
    project.uid = doc["uid"]
    if not isinstance(doc.get("extra"), dict):
        raise ProjectLoadError("extra must be an object")
    project.extra = doc["extra"]
    check_references(doc)
    return project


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


# ---- the folder: file checks, locks, building beside the target --------------------------------

def damaged_since(data: storage.AssetData) -> bool:
    """A stored file that no longer verifies: re-encode it from memory (a save repairs)."""
    return (isinstance(data, storage.FileAsset) and data.sha256 is not None
            and not storage.file_intact(data.path, data.sha256))


def same_folder(a: Path, b: Path) -> bool:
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
    old = path.with_name(f".{path.name}.old-{os.urandom(4).hex()}")
    with lock.holding(path, "replacing"):
        os.rename(path, old)
        os.rename(build, path)
    shutil.rmtree(old, ignore_errors=True)
