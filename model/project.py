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
referenced by absolute path with ``copy_video=False``. Characters live in ``characters/NAME/`` as
folders written by model/character.py; a save-as carries them along.

Opening never fails because of one damaged file: a damaged model is listed in ``problems`` and
its CR in ``damaged_regions`` and ``untrained_regions()`` (retrain it); a damaged video is
listed and ``training_source()`` names it. Anything wrong with the manifest itself is one
ProjectLoadError naming ``project.json``.

Editing: change the attributes (the GUI's undo commands do) and call ``mark_dirty()``; ``dirty``
is true until the next save, ``changes`` counts edits. Other modules keep their own data in a
project through ``extra`` (JSON, e.g. a list of takes) and ``put_asset``/``read_asset`` (binary
files under ``takes/``; keys like ``takes/take1.npz``).
"""
from __future__ import annotations

import uuid
from pathlib import Path
from typing import Any, Callable

import numpy as np

from model import storage
from model.errors import (CoartError, LabelError, LedError, ProjectLoadError, ProjectSaveError,
                          SourceError, TrainingError)
from model.fileio import npz_bytes
from model.labels import Labels
from model.leds import LedParams, detect_leds
from model.regions import Template, load_default_template
from model.training import METHODS, RegionModel

DOCUMENT_KIND = "coart-studio-project"
DEFAULT_SETTINGS: dict[str, Any] = {
    "laplacian_ksize": 3,      # Laplacian kernel of the lighting normalisation (odd)
    "method": "ica",           # basis used by train(): ica | pca | pixels
    "stabilisation": False,    # temporal stabilisation of CR states (off: measured, analysis.py)
    "feather_width": 10,       # px over which a sample's mask falls from 1 to 0 (compositing)
}
# Optional settings, absent by default: "neutral_median" (bool, a 3-frame median of the CR
# states, off: measured worse, model.analysis.NeutralMedian).
VIDEO_KEY = "media/session"
CHARACTERS_DIR = "characters"
REPORTS_KEY = "train_reports"  # extra: {CR: cross-validation report}, see validation_report
LED_SEEDS_KEY = "led_seeds"   # extra: {frame: [[x, y] x 4]} clicked on the Capture page

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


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

    # ---- creating and opening ------------------------------------------------------------------
    @classmethod
    def create(cls, path, video, labels=None, regions=None, copy_video: bool = True, *,
               overwrite: bool = False, led_params: LedParams | None = None) -> "Project":
        """A new project from a calibration video, saved to ``path``.

        ``labels``/``regions`` are objects or paths to labels.json / regions.json (default
        template when None). The LEDs are detected on the neutral frame to set the pose
        reference (LedError if they cannot be found). A video file is copied into media/
        (``copy_video``); an image folder is always referenced by its absolute path.
        """
        from model.frames import open_source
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
            leds = detect_leds(source.read(neutral), params)
        finally:
            source.close()
        if leds is None:
            raise LedError(f"LEDs not found in neutral frame {neutral} of {video}")
        project = cls(template, labels, led_params=params, led_reference=leds)
        project.set_session_video(video, copy_video=copy_video)
        project.save(path)
        return project

    @classmethod
    def open(cls, path, *, strict: bool = False) -> "Project":
        """Open a project folder. A damaged file is listed in ``problems`` and the rest opens;
        with ``strict`` (scripts, the CLI) the first such problem is a ProjectLoadError."""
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
        result, model_keys = self._write(target, backups=storage.DEFAULT_BACKUPS)
        self._adopt_saved_files(result, model_keys)
        self.path = target
        self._saved_changes = self.changes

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

    def _write(self, target: Path, *, backups: int) -> tuple[storage.SaveResult, dict[str, str]]:
        document, assets = self._encode()
        carry = self._character_folders(target)
        result = storage.save_project(target, document, assets, backups=backups, carry=carry)
        return result, document["models"]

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
        }
        return document, assets

    def _model_asset(self, name: str) -> storage.AssetData:
        """Encoded once per model object: an unchanged model is not re-encoded or rewritten."""
        model = self.models[name]
        cached = self._encoded_models.get(name)
        if cached is None or cached[0] is not model:
            cached = (model, npz_bytes(model.to_arrays()))
            self._encoded_models[name] = cached
        return cached[1]

    def _adopt_saved_files(self, result: storage.SaveResult, model_keys: dict[str, str]) -> None:
        """Point every asset at its stored file, so the next save copies nothing unchanged."""
        stored = {k: storage.FileAsset(result.folder / r.path, r.sha256, r.size)
                  for k, r in result.assets.items()}
        for key in self._assets:
            self._assets[key] = stored[key]
        for name, key in model_keys.items():
            self._encoded_models[name] = (self.models[name], stored[key])

    def _character_folders(self, target: Path) -> dict[str, Path]:
        if self.path is None or target.resolve() == self.path.resolve():
            return {}
        root = self.path / CHARACTERS_DIR
        if not root.is_dir():
            return {}
        return {f"{CHARACTERS_DIR}/{d.name}": d for d in sorted(root.iterdir()) if d.is_dir()}

    # ---- editing ---------------------------------------------------------------------------
    def mark_dirty(self) -> None:
        self.changes += 1

    @property
    def dirty(self) -> bool:
        return self.changes != self._saved_changes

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

    def characters(self) -> list[str]:
        """Names of the character folders stored in this project."""
        root = self.path / CHARACTERS_DIR if self.path is not None else None
        if root is None or not root.is_dir():
            return []
        return sorted(d.name for d in root.iterdir() if (d / "character.json").is_file())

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
        seeds = {}
        for frame, points in (self.extra.get(LED_SEEDS_KEY) or {}).items():
            try:
                pts = np.asarray(points, np.float64)
                if pts.shape == (4, 2) and np.isfinite(pts).all():
                    seeds[int(frame)] = pts
            except (TypeError, ValueError):
                continue
        return seeds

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
                                         progress=progress, cancel=cancel)
        finally:
            source.close()

    def train(self, method: str | None = None, regions=None, *, progress: Progress = None,
              cancel: Cancel = None) -> None:
        """Train every CR (or those named in ``regions``) and keep the models."""
        from model.training import train_all
        method = method or self.settings["method"]
        if method not in METHODS:
            raise TrainingError(f"unknown training method {method!r} (use {', '.join(METHODS)})")
        self._check_trainable(regions)
        source = self.training_source()
        try:
            self.labels.check(len(source), self.template)
            models = train_all(source, self.template, self.labels, self._training_normaliser(),
                               method, regions, led_params=self.led_params,
                               led_seeds=self.led_seeds(), progress=progress, cancel=cancel)
        finally:
            source.close()
        self.models.update(models)
        self.damaged_regions = [n for n in self.damaged_regions if n not in models]
        self.mark_dirty()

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
        self.mark_dirty()
        return {n: reports[n] for n in names}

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

    def analyzer(self):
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
        return Analyzer.from_project(self)


# ---- decoding (every check names the field; the caller adds the file) -------------------------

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

