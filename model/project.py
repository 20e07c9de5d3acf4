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

Editing: every rule is a method of this class ("editing" below: replace_template, set_labels,
seed_leds, replace_session, replace_models, set_setting, the characters...); each calls
``mark_dirty(*aspects)``, which notifies ``events`` (model.events). ``dirty`` is true until the
next save (or while a character differs from its saved state). Other modules keep their own
data in a project through ``extra`` (JSON, e.g. a list of takes) and ``put_asset``/``read_asset``
(binary files under ``takes/``; keys like ``takes/take1.npz``).

Where the code is: this module holds the document and its rules; the class takes the rest from
three mixins: model/project_files.py (create, open, lock, save: the folder and its encoding;
the field checks are model/project_format.py), model/project_character_files.py (the
characters' files) and model/project_engine.py (the engine facade: training_source, train,
validate, stale_regions, training_summary, analyzer).
"""
from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

from model import editing, storage
from model.character import Character
from model.errors import (CharacterError, CoartError, LabelError, LedError,  # noqa: F401
                          ProjectLoadError, ProjectSaveError, RegionError, SourceError,
                          TrainingError)
from model.events import DocumentEvents
from model.labels import Labels
from model.leds import LedParams
from model.project_character_files import ProjectCharacterFiles, StoredCharacter
from model.project_engine import Cancel, Progress, ProjectEngine
from model.project_files import NEAREST_LEDS_SEARCH, ProjectFiles, parse_led_seeds
# The document's format; these names are imported from model.project by the pages and tests.
from model.project_format import (CHARACTERS_DIR, DEFAULT_SETTINGS, DERIVED_MARK, DOCUMENT_KIND,
                                  LED_SEEDS_KEY, MAX_SEED_FRAME, REPORTS_KEY, TRAINED_ON_KEY,
                                  VIDEO_KEY, parse_stored_seeds)
from model.project_format import decode_settings as _decode_settings
from model.regions import Template
from model.registration import METHODS as REGISTRATIONS  # noqa: F401 (for the rule methods)
from model.training import METHODS, RegionModel  # noqa: F401 (METHODS: for the rule methods)

__all__ = ["Project", "DEFAULT_SETTINGS", "DOCUMENT_KIND", "VIDEO_KEY", "CHARACTERS_DIR",
           "DERIVED_MARK", "REPORTS_KEY", "TRAINED_ON_KEY", "LED_SEEDS_KEY", "MAX_SEED_FRAME",
           "NEAREST_LEDS_SEARCH", "parse_led_seeds", "parse_stored_seeds", "Progress", "Cancel"]


class Project(ProjectFiles, ProjectCharacterFiles, ProjectEngine):
    def __init__(self, template: Template, labels: Labels | None = None, *,
                 led_params: LedParams | None = None, led_reference: np.ndarray | None = None,
                 settings: dict | None = None):
        self.path: Path | None = None
        self.uid = os.urandom(16).hex()   # an opaque id (uuid4's width; uuid costs an import)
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
        self._characters: dict[str, Character | StoredCharacter] = {}
        # per character object: its encoded files, by array identity (rel -> (array, data))
        self._character_files: dict[int, dict[str, tuple[Any, storage.AssetData]]] = {}
        self._saved_characters: dict[str, tuple[int, int]] = {}  # name -> (id, revision)
        self.notes: list[str] = []              # things noticed when opening, not problems
        self.read_only = False                  # opened while another writer held it
        self._manifest_sha: str | None = None   # the manifest this document was read from
        self._lock_folder: Path | None = None   # held from open(lock=True) until close()
        self.save_warnings: list[str] = []      # what the last save could not tidy up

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
        """Change one setting (DEFAULT_SETTINGS), validated: CoartError naming it. The
        registration method has its own rule (set_registration: it drops the models)."""
        if key not in DEFAULT_SETTINGS:
            raise CoartError(f"unknown setting {key!r} (settings are "
                             f"{', '.join(DEFAULT_SETTINGS)})")
        if key == "registration":
            self.set_registration(value)
            return
        try:
            checked = _decode_settings({**self.settings, key: value})
        except ProjectLoadError as err:
            raise CoartError(str(err)) from None
        self.settings[key] = checked[key]
        self.mark_dirty("settings")

    def set_registration(self, method: str, reference=None) -> list[str]:
        """Register the frames with ``method`` (model.registration.METHODS) from now on; its
        pose reference comes from the neutral frame (``reference``: a
        model.registration.MethodReference already computed, else computed here; NoFaceError
        or LedError when that frame cannot give one). The registration decides what every
        frame's pose is, so the trained models, their reports and records go (as with a new
        session video); the LED seeds stay, for the LED method. Returns the CRs whose model
        was dropped; choosing the method in use changes nothing."""
        from model.registration import method_reference
        if method not in REGISTRATIONS:
            raise CoartError(f"unknown registration {method!r} (use {', '.join(REGISTRATIONS)})")
        if reference is None:
            if method == self.settings.get("registration", "leds"):
                return []
            reference = method_reference(self, method)
        if reference.method != method:
            raise CoartError(f"a {reference.method} reference cannot register with {method}")
        dropped = sorted(self.models)
        self.settings["registration"] = method
        self.led_reference = (None if reference.points is None
                              else np.asarray(reference.points, np.float64).copy())
        if reference.face is not None:
            from model.markerless import EXTRA_KEY
            self.extra[EXTRA_KEY] = copy.deepcopy(reference.face)
        self.models = {}
        self.damaged_regions = []
        self.extra.pop(REPORTS_KEY, None)
        self.extra.pop(TRAINED_ON_KEY, None)
        self.mark_dirty("settings", "leds", "models")
        return dropped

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
        if item is None or isinstance(item, StoredCharacter):
            return False
        return self._saved_characters.get(name) != (id(item), item.revision)

    # ---- the session video ---------------------------------------------------------------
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

    def led_seeds(self) -> dict[int, np.ndarray]:
        """Frames of the session video whose LEDs the technician clicked (Capture page), as
        frame -> (4, 2); malformed entries are ignored (the seed is an aid, not a requirement)."""
        return parse_stored_seeds(self.extra.get(LED_SEEDS_KEY))
