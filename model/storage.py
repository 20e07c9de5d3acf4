"""Document-agnostic project folders that never lose work.

A project is a folder ``NAME.coart/``::

    project.json          the manifest (written last, atomically)
    media/ models/ takes/ characters/   assets, under content-addressed names
    backups/project.N.json               the previous manifests (newest N highest, 3 kept)
    .coart-lock           the writers' advisory lock (model/lock.py)

Characters are assets like any other (``characters/pip/samples/CR0_frontalis_left_1.<hash>.png``),
so they are saved in the same transaction as the rest of the project; model/project.py adds a
derived ``character.json`` per folder after the commit so an artist's tools can open it, and
this module's clean-up never removes a ``character.json``.

The manifest is ``{"format": "coart-project", "format_version": V, "document": {...},
"assets": {KEY: {"path": REL, "size": BYTES, "sha256": HEX}}}``. ``document`` is whatever JSON
the caller stores (the Project document of model/project.py); ``assets`` names binary files.

Why a save can be interrupted anywhere without harm:
1. every new or changed asset is written to a temporary name, fsynced and renamed to a name
   derived from its content (``models/CR5.3f2a....npz``), so no file the old manifest
   references is ever opened for writing; an unchanged asset (the large session video) is
   not rewritten at all;
2. the manifest is written last through a temporary file, fsync and ``os.replace``;
3. the new manifest is read back and every asset it references is checked (size + sha256);
   a mismatch puts the old manifest back and fails the save;
4. only then is the old manifest kept as a backup and are files no manifest references
   (neither the current one nor a kept backup) removed.
Any OSError before step 4 removes what this save created and raises ProjectSaveError; the
previous project stays byte-identical. A referenced file that is already in place is re-hashed
(cached by size/mtime/inode) and rewritten when damaged, so saving repairs a damaged asset whose
fresh content has the same name (a deterministic retrain, a relinked video).

One writer at a time: a save holds the folder's lock (model/lock.py) and, given
``expect_manifest`` (the sha256 of the manifest the document was read from), refuses when
another writer committed in between (ProjectConflictError) instead of overwriting its work.

Links are never followed: a symbolic link or a special file anywhere among the project's own
files makes a save refuse with one line (nothing written) and makes a load report the asset
behind it as damaged; the clean-up walks without following links and only unlinks regular files. Steps after the commit are best-effort (the save has
succeeded) and report what they could not do in ``SaveResult.warnings``.

Loading never writes and never runs code: JSON for metadata, ``allow_pickle=False`` for
arrays. A manifest that is corrupt, truncated, foreign or from a newer format raises
ProjectLoadError naming the file and the problem; a single damaged or missing asset is
listed in ``LoadedProject.problems`` / ``damaged`` and the rest loads. Old formats are
upgraded step by step through ``MIGRATIONS`` in memory; only a later save writes the new
format.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Callable, Mapping

import numpy as np

from model import lock
from model.errors import ProjectLoadError, ProjectSaveError
from model.fileio import fsync_dir, load_npz

FORMAT = "coart-project"
FORMAT_VERSION = 1
MANIFEST = "project.json"
BACKUP_DIR = "backups"
ASSET_DIRS = ("media", "models", "takes", "characters")
CHARACTER_MANIFEST = "character.json"   # derived per character folder; clean-up leaves it
DEFAULT_BACKUPS = 3
MAX_MANIFEST_BYTES = 64 * 1024 * 1024  # a manifest is metadata; anything larger is not ours
CHUNK = 1 << 20

# Fault-injection seam: every byte a save writes goes through these two names, so tests can
# fail a save after k bytes (ENOSPC) or refuse to create a file (EACCES).
_os_open = os.open
_os_write = os.write

# One step per released format: MIGRATIONS[v] turns a version-v manifest into version v+1.
MIGRATIONS: dict[int, Callable[[dict], dict]] = {}

_TEMP_RE = re.compile(r"^\..+\.tmp$")
ANY_MANIFEST = object()   # save_project(expect_manifest=...): do not check what is on disk


class ProjectConflictError(ProjectSaveError):
    """Another writer saved the project after this document was read from it."""
_KEY_RE = re.compile(r"^(%s)(/[A-Za-z0-9_][A-Za-z0-9_.\-]*)+$" % "|".join(ASSET_DIRS))
_HEX64 = re.compile(r"^[0-9a-f]{64}$")
_CONTENT_NAME_RE = re.compile(r"\.[0-9a-f]{16}(\.[^.]+)?$")


@dataclass(frozen=True)
class FileAsset:
    """An asset that is already a file (a video): streamed in, never held in memory.

    ``sha256``/``size`` are known when the file came from a loaded project; then a save into
    a folder that already holds that content writes nothing.
    """
    path: Path
    sha256: str | None = None
    size: int | None = None


AssetData = bytes | FileAsset


@dataclass(frozen=True)
class AssetRef:
    key: str
    path: str          # relative to the project folder, POSIX separators
    size: int
    sha256: str


@dataclass
class SaveResult:
    folder: Path
    assets: dict[str, AssetRef]
    changed: bool                       # False when the manifest on disk was already identical
    warnings: list[str] = field(default_factory=list)
    manifest_sha: str | None = None     # sha256 of the manifest now on disk


@dataclass
class LoadedProject:
    folder: Path
    document: dict
    assets: dict[str, AssetRef]          # only the assets that passed verification
    problems: list[str]                  # one line per damaged/missing asset
    damaged: set[str]                    # keys of those assets
    loaded_version: int                  # format version found on disk (before migration)
    manifest_sha: str | None = None      # sha256 of the manifest bytes read
    paths: dict[str, str] = field(default_factory=dict)   # every asset's path, damaged too

    def asset_path(self, key: str) -> Path:
        return self.folder / self.assets[key].path

    def file_asset(self, key: str) -> FileAsset:
        ref = self.assets[key]
        return FileAsset(self.folder / ref.path, ref.sha256, ref.size)

    def read_bytes(self, key: str) -> bytes:
        path = self.asset_path(key)
        try:
            return path.read_bytes()
        except OSError as err:
            raise ProjectLoadError(f"{path}: cannot read ({err.strerror})") from err

    def read_arrays(self, key: str) -> dict[str, np.ndarray]:
        """Arrays of an .npz asset; object (pickled) arrays and garbage raise ProjectLoadError."""
        path = self.asset_path(key)
        return read_npz_file(path)


def read_npz_file(path: Path) -> dict[str, np.ndarray]:
    try:
        data = path.read_bytes()
        return load_npz(data)
    except OSError as err:
        raise ProjectLoadError(f"{path}: cannot read ({err.strerror})") from err
    except ValueError as err:
        if "pickle" in str(err).lower() or "object" in str(err).lower():
            raise ProjectLoadError(f"{path}: holds a pickled object array, which is refused "
                                   "(no code runs on load)") from err
        raise ProjectLoadError(f"{path}: not a valid .npz array file ({err})") from err
    except Exception as err:  # zipfile/numpy raise many types for garbage bytes
        raise ProjectLoadError(f"{path}: not a valid .npz array file ({type(err).__name__})") from err


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            h.update(chunk)
    return h.hexdigest()


def is_project_folder(folder: str | os.PathLike) -> bool:
    return (Path(folder) / MANIFEST).is_file()


def list_backups(folder: str | os.PathLike) -> list[Path]:
    """Backup manifests, newest first."""
    return [p for _, p in sorted(_backup_files(Path(folder)), reverse=True)]


# ----------------------------------------------------------------------------------- saving

def save_project(folder: str | os.PathLike, document: dict, assets: Mapping[str, AssetData],
                 *, backups: int = DEFAULT_BACKUPS,
                 carry: Mapping[str, Path] | None = None,
                 expect_manifest=ANY_MANIFEST) -> SaveResult:
    """Atomically make ``folder`` hold ``document`` and exactly ``assets``; see module doc.

    ``carry`` maps a sub-document folder to the folder it is copied from when the target
    lacks it (save-as); the copy is part of the transaction. ``expect_manifest``: the sha256
    of the manifest this document was read from (None: there must be none yet); another
    manifest on disk raises ProjectConflictError.
    """
    folder = Path(folder)
    for key in assets:
        if not _KEY_RE.match(key) or ".." in key.split("/"):
            raise ProjectSaveError(f"{folder}: asset name {key!r} is not a safe relative name "
                                   f"under one of {', '.join(ASSET_DIRS)}")
    _refuse_foreign_folder(folder)
    created_folder = not folder.exists()
    txn = _SaveTransaction(folder)
    try:
        txn.mkdirs(folder)
    except OSError as err:
        raise ProjectSaveError(_describe_os_error(err, folder)) from err
    try:
        lock.acquire(folder, "saving")
    except BaseException:
        txn.rollback()
        raise
    try:
        return _save_locked(folder, txn, document, assets, backups, carry, expect_manifest)
    finally:
        if created_folder and not (folder / MANIFEST).exists():
            _unlink_quietly(folder / lock.LOCK_FILE)  # so the empty folder can go
            lock.release(folder)
            txn.rollback()
        else:
            lock.release(folder)


def _save_locked(folder, txn, document, assets, backups, carry, expect_manifest) -> SaveResult:
    refuse_links(folder)
    old_manifest = _read_existing_manifest(folder)
    if expect_manifest is not ANY_MANIFEST:
        found = None if old_manifest is None else sha256_bytes(old_manifest)
        if found != expect_manifest:
            raise ProjectConflictError(
                f"{folder / MANIFEST}: changed on disk by another program since this project "
                "was opened (e.g. a script trained it); not overwriting its work — reopen the "
                "project, or save this version under another name")
    try:
        refs = {key: txn.put_asset(key, data) for key, data in sorted(assets.items())}
        for rel, source in sorted((carry or {}).items()):
            txn.copy_folder(source, folder / rel)
        manifest_bytes = encode_manifest(document, refs)
        if old_manifest == manifest_bytes:  # the project on disk is this document already
            return SaveResult(folder, refs, changed=False,  # (any asset rewritten was missing)
                              manifest_sha=sha256_bytes(manifest_bytes))
        txn.write_atomically(folder / MANIFEST, [manifest_bytes], new_file=False)
        txn.manifest_replaced = True
        problems = verify_folder(folder)
        if problems:
            txn.undo_manifest(old_manifest)
            raise ProjectSaveError(f"{folder / MANIFEST}: read-back verification failed after "
                                   f"saving ({problems[0]}); the previous version and the "
                                   "backups were kept")
    except OSError as err:
        txn.rollback()
        raise ProjectSaveError(_describe_os_error(err, folder)) from err
    except BaseException:
        txn.rollback()
        raise
    warnings = _after_commit(folder, old_manifest, backups)
    return SaveResult(folder, refs, changed=True, warnings=warnings,
                      manifest_sha=sha256_bytes(manifest_bytes))


def refuse_links(folder: Path) -> None:
    """ProjectSaveError when the manifest, the backups or any asset folder of ``folder`` is or
    holds a symbolic link or a special file: CoArt never writes or deletes through a link."""
    for entry in [MANIFEST, BACKUP_DIR, *ASSET_DIRS]:
        top = folder / entry
        problem = _not_plain(top, allow_dir=entry != MANIFEST)
        if problem:
            raise ProjectSaveError(_link_message(top, problem))
        if not top.is_dir():
            continue
        for root, dirs, files in os.walk(top, followlinks=False):
            for name in dirs + files:
                path = Path(root) / name
                problem = _not_plain(path, allow_dir=True)
                if problem:
                    raise ProjectSaveError(_link_message(path, problem))


def _not_plain(path: Path, *, allow_dir: bool) -> str | None:
    """Why ``path`` is not a plain file (or folder), None if it is or does not exist."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return None
    except OSError as err:
        return f"cannot be examined ({err.strerror})"
    if stat.S_ISLNK(mode):
        return "is a symbolic link"
    if stat.S_ISREG(mode) or (allow_dir and stat.S_ISDIR(mode)):
        return None
    return "is not a regular file"


def _link_message(path: Path, problem: str) -> str:
    return (f"{path}: {problem}; CoArt does not follow links or write through special files "
            "inside a project, so this folder is treated as damaged and nothing was saved "
            "(replace it with a real folder or file)")


def encode_manifest(document: dict, refs: Mapping[str, AssetRef]) -> bytes:
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "document": document,
        "assets": {k: {"path": r.path, "size": r.size, "sha256": r.sha256}
                   for k, r in sorted(refs.items())},
    }
    try:
        text = json.dumps(manifest, indent=1, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise ProjectSaveError(f"the project document cannot be stored as JSON ({err})") from err
    return (text + "\n").encode("utf-8")


def verify_folder(folder: Path) -> list[str]:
    """Problems found re-reading ``folder``: the manifest must parse and every asset match."""
    try:
        loaded = load_project(folder)
    except ProjectLoadError as err:
        return [str(err)]
    return loaded.problems


class _SaveTransaction:
    """What one save created, so that a failure can remove exactly that and nothing else."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.created_files: list[Path] = []
        self.created_dirs: list[Path] = []
        self.manifest_replaced = False

    def mkdirs(self, path: Path) -> None:
        missing = []
        p = path
        while not p.exists():
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            os.mkdir(d)
            self.created_dirs.append(d)

    def put_asset(self, key: str, data: AssetData) -> AssetRef:
        sha, size = self._digest(data)
        if isinstance(data, FileAsset) and data.sha256 and not file_intact(data.path, sha):
            raise ProjectSaveError(f"{data.path}: damaged since the project was opened "
                                   f"(asset {key}); nothing was saved — retrain, relink or "
                                   "record it again")
        rel = _content_name(key, sha)
        target = self.folder / rel
        state = _file_state(target, sha)
        if state == "intact":
            return AssetRef(key, rel, size, sha)
        # a damaged file under the content name is the old manifest's damaged asset too:
        # replacing it repairs both, so it is not this save's to remove on failure
        fresh = state == "missing"
        self.mkdirs(target.parent)
        if isinstance(data, FileAsset) and data.sha256 and fresh:
            self.link_or_copy(data.path, target)  # an asset of a project: never edited
        elif isinstance(data, FileAsset):
            self.write_atomically(target, _file_chunks(data.path), new_file=fresh)
        else:
            self.write_atomically(target, [data], new_file=fresh)
        _verified.pop(str(target), None)
        return AssetRef(key, rel, size, sha)

    def link_or_copy(self, source: Path, target: Path) -> None:
        """Assets are never modified in place, so a hard link is as safe as a copy and free."""
        try:
            os.link(source, target)
        except OSError:
            self.write_atomically(target, _file_chunks(source))
            return
        self.created_files.append(target)

    def copy_folder(self, source: Path, target: Path) -> None:
        if target.exists() or not source.is_dir():
            return
        for root, _, files in os.walk(source, followlinks=False):
            for name in sorted(files):
                path = Path(root) / name
                if _not_plain(path, allow_dir=False) is None and not _TEMP_RE.match(name):
                    self.write_atomically(target / path.relative_to(source),
                                          _file_chunks(path))

    @staticmethod
    def _digest(data: AssetData) -> tuple[str, int]:
        if isinstance(data, FileAsset):
            if data.sha256 and data.size is not None:
                return data.sha256, data.size
            return sha256_file(data.path), data.path.stat().st_size
        return sha256_bytes(data), len(data)

    def write_atomically(self, target: Path, chunks, *, new_file: bool = True) -> None:
        """Temp file, fsync, os.replace. ``new_file``: the target is this save's to remove on
        failure (a fresh asset name), not a file that existed before (the manifest)."""
        self.mkdirs(target.parent)
        tmp = target.with_name(f".{target.name}.{os.urandom(4).hex()}.tmp")
        fd = _os_open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        try:
            try:
                for chunk in chunks:
                    _write_all(fd, chunk)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, target)
        except BaseException:
            _unlink_quietly(tmp)
            raise
        if new_file:
            self.created_files.append(target)
        fsync_dir(target.parent)

    def undo_manifest(self, old_manifest: bytes | None) -> None:
        """Put the previous manifest back after a failed read-back (its assets are intact)."""
        path = self.folder / MANIFEST
        if old_manifest is None:
            _unlink_quietly(path)
        else:
            self.write_atomically(path, [old_manifest], new_file=False)
        self.manifest_replaced = False

    def rollback(self) -> None:
        if self.manifest_replaced:
            return  # the new manifest is the project now; its files must stay
        for path in reversed(self.created_files):
            _unlink_quietly(path)
        for d in reversed(self.created_dirs):
            try:
                os.rmdir(d)
            except OSError:
                pass


# path -> (size, mtime_ns, inode, sha256) of files hashed by this process, so that re-verifying
# an unchanged large video on every save costs a stat, not a read.
_verified: dict[str, tuple[int, int, int, str]] = {}


def file_intact(path: Path, sha: str) -> bool:
    """Whether ``path`` is a regular file with sha256 ``sha`` (hashing only when its size,
    mtime or inode changed since this process last hashed it)."""
    return _file_state(Path(path), sha) == "intact"


def _file_state(path: Path, sha: str) -> str:
    """"intact" (a regular file with sha256 ``sha``), "damaged" or "missing"."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "missing"
    if not stat.S_ISREG(st.st_mode):
        return "damaged"
    return "intact" if _hash_cached(path, st) == sha else "damaged"


def _hash_cached(path: Path, st: os.stat_result) -> str:
    stamp = (st.st_size, st.st_mtime_ns, st.st_ino)
    cached = _verified.get(str(path))
    if cached is not None and cached[:3] == stamp:
        return cached[3]
    sha = sha256_file(path)
    _verified[str(path)] = (*stamp, sha)
    return sha


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = _os_write(fd, view)
        view = view[n:]


def _file_chunks(path: Path):
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            yield chunk


def _content_name(key: str, sha: str) -> str:
    """``models/CR5.npz`` -> ``models/CR5.<16 hex>.npz``: a name no older file can hold."""
    p = PurePosixPath(key)
    return str(p.with_name(f"{p.stem}.{sha[:16]}{p.suffix}"))


def _refuse_foreign_folder(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise ProjectSaveError(f"{folder}: exists and is not a folder; not saving over it")
    if folder.is_dir() and not is_project_folder(folder) and any(
            p.name != lock.LOCK_FILE for p in folder.iterdir()):
        raise ProjectSaveError(f"{folder}: folder is not empty and is not a CoArt project; "
                               "not saving over it")


def _read_existing_manifest(folder: Path) -> bytes | None:
    try:
        return (folder / MANIFEST).read_bytes()
    except FileNotFoundError:
        return None


def _describe_os_error(err: OSError, folder: Path) -> str:
    where = err.filename or folder
    if err.errno == errno.ENOSPC:
        what = "the disk is full"
    elif err.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        what = "permission denied"
    else:
        what = err.strerror or str(err)
    return f"{where}: could not save the project ({what}); the previous version is unchanged"


# ------------------------------------------------------------------- after a complete save

def _after_commit(folder: Path, old_manifest: bytes | None, keep: int) -> list[str]:
    warnings: list[str] = []
    if old_manifest is not None and keep > 0:
        try:
            _rotate_backups(folder, old_manifest, keep)
        except OSError as err:
            warnings.append(f"{folder / BACKUP_DIR}: could not keep a backup ({err.strerror})")
    try:
        _remove_unreferenced(folder)
    except OSError as err:
        warnings.append(f"{folder}: could not remove old files ({err.strerror})")
    return warnings


def _backup_files(folder: Path) -> list[tuple[int, Path]]:
    found = []
    for p in (folder / BACKUP_DIR).glob("project.*.json"):
        number = p.name[len("project."):-len(".json")]
        if number.isdigit():
            found.append((int(number), p))
    return found


def _rotate_backups(folder: Path, old_manifest: bytes, keep: int) -> None:
    existing = sorted(_backup_files(folder))
    number = existing[-1][0] + 1 if existing else 1
    _SaveTransaction(folder).write_atomically(folder / BACKUP_DIR / f"project.{number}.json",
                                              [old_manifest], new_file=False)
    for _, old in existing[:max(0, len(existing) + 1 - keep)]:
        if _not_plain(old, allow_dir=False) is None:
            old.unlink()


def _referenced_paths(folder: Path) -> set[str]:
    paths: set[str] = set()
    for manifest in [folder / MANIFEST] + [p for _, p in _backup_files(folder)]:
        try:
            assets = json.loads(manifest.read_bytes())["assets"]
            paths.update(entry["path"] for entry in assets.values())
        except Exception:  # a damaged backup protects nothing; the current manifest parsed
            continue
    return paths


def _remove_unreferenced(folder: Path) -> None:
    """Unlink the regular files of the asset folders that no kept manifest references, then
    empty folders; links are neither followed nor removed (the save refused them already,
    this is the second line). A character folder's ``character.json`` is never removed here,
    nor the files of a character folder no manifest references at all (an old-format folder
    that could not be read, say): only folders that hold a referenced asset are cleaned."""
    keep = _referenced_paths(folder)
    character_folders = {"/".join(p.split("/")[:2]) for p in keep
                         if p.startswith("characters/")}
    for sub in ASSET_DIRS:
        top = folder / sub
        if _not_plain(top, allow_dir=True) or not top.is_dir():
            continue
        for root, dirs, files in os.walk(top, topdown=False, followlinks=False):
            for name in files:
                path = Path(root) / name
                rel = path.relative_to(folder).as_posix()
                if rel in keep or not _removable(rel, character_folders):
                    continue
                if _not_plain(path, allow_dir=False) is None:
                    path.unlink()
            for name in dirs:
                path = Path(root) / name
                if _not_plain(path, allow_dir=True) is None and not any(path.iterdir()):
                    path.rmdir()
    for stray in folder.glob(".*.tmp"):
        if _not_plain(stray, allow_dir=False) is None:
            stray.unlink()
    backup_dir = folder / BACKUP_DIR
    if backup_dir.is_dir() and not _not_plain(backup_dir, allow_dir=True):
        for stray in backup_dir.glob(".*.tmp"):
            if _not_plain(stray, allow_dir=False) is None:
                stray.unlink()


def _removable(rel: str, character_folders: set[str]) -> bool:
    parts = rel.split("/")
    if parts[0] != "characters":
        return True
    if parts[-1] == CHARACTER_MANIFEST:
        return False
    if _TEMP_RE.match(parts[-1]):
        return True
    # a folder no kept manifest references: only the content-named files a save wrote go
    return "/".join(parts[:2]) in character_folders or bool(_CONTENT_NAME_RE.search(parts[-1]))


def _unlink_quietly(path: Path) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


# ---------------------------------------------------------------------------------- loading

def load_project(folder: str | os.PathLike) -> LoadedProject:
    """Read and check a project folder (or its project.json); never writes anything."""
    folder = Path(folder)
    if folder.name == MANIFEST and folder.is_file():
        folder = folder.parent
    manifest_path = folder / MANIFEST
    manifest, version, sha = read_manifest(manifest_path, with_sha=True)
    assets, problems, damaged = _check_assets(folder, manifest_path, manifest["assets"])
    paths = {key: entry["path"] for key, entry in manifest["assets"].items()}
    return LoadedProject(folder, manifest["document"], assets, problems, damaged, version, sha,
                         paths)


def read_manifest(manifest_path: Path, *, with_sha: bool = False):
    """The manifest migrated to FORMAT_VERSION, and the version found on disk (and with
    ``with_sha`` the sha256 of the bytes read)."""
    raw = _read_manifest_bytes(manifest_path)
    if with_sha:
        manifest, version = _parse_manifest(raw, manifest_path)
        return manifest, version, sha256_bytes(raw)
    return _parse_manifest(raw, manifest_path)


def _parse_manifest(raw: bytes, manifest_path: Path) -> tuple[dict, int]:
    try:
        manifest = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise ProjectLoadError(f"{manifest_path}: not a CoArt project manifest "
                               "(not UTF-8 text)") from err
    except (ValueError, RecursionError) as err:
        raise ProjectLoadError(f"{manifest_path}: corrupt or truncated manifest ({err})"
                               if isinstance(err, ValueError) else
                               f"{manifest_path}: corrupt manifest (nested too deeply)") from err
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        found = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise ProjectLoadError(f"{manifest_path}: not a CoArt project manifest "
                               f"(format is {str(found)[:40]!r}, expected {FORMAT!r})")
    version = manifest.get("format_version")
    if type(version) is not int or version < 1:
        raise ProjectLoadError(f"{manifest_path}: corrupt manifest (format_version "
                               f"{str(version)[:40]!r} is not a positive whole number)")
    if version > FORMAT_VERSION:
        raise ProjectLoadError(f"{manifest_path}: written by a newer CoArt Studio (project format "
                               f"{version}; this version reads up to {FORMAT_VERSION}); "
                               "not opened, so it cannot be rewritten in the old format")
    migrated = _migrate(manifest, version, manifest_path)
    _check_manifest_shape(migrated, manifest_path)
    return migrated, version


def _read_manifest_bytes(manifest_path: Path) -> bytes:
    try:
        if os.path.islink(manifest_path):
            raise ProjectLoadError(_link_message(manifest_path, "is a symbolic link")
                                   .replace("nothing was saved", "it was not opened"))
        if not manifest_path.is_file():
            raise ProjectLoadError(f"{manifest_path.parent}: not a CoArt project "
                                   f"(no {MANIFEST} in it)")
        if manifest_path.stat().st_size > MAX_MANIFEST_BYTES:
            raise ProjectLoadError(f"{manifest_path}: too large to be a project manifest")
        return manifest_path.read_bytes()
    except OSError as err:
        raise ProjectLoadError(f"{manifest_path}: cannot read ({err.strerror})") from err


def _migrate(manifest: dict, version: int, manifest_path: Path) -> dict:
    for step in range(version, FORMAT_VERSION):
        try:
            manifest = MIGRATIONS[step](manifest)
        except ProjectLoadError:
            raise
        except Exception as err:
            raise ProjectLoadError(f"{manifest_path}: cannot upgrade from project format {step} "
                                   f"({type(err).__name__}: {err})") from err
        manifest["format_version"] = step + 1
    return manifest


def _check_manifest_shape(manifest: dict, manifest_path: Path) -> None:
    if not isinstance(manifest.get("document"), dict):
        raise ProjectLoadError(f"{manifest_path}: corrupt manifest (no \"document\" object)")
    assets = manifest.get("assets")
    if not isinstance(assets, dict):
        raise ProjectLoadError(f"{manifest_path}: corrupt manifest (no \"assets\" object)")
    for key, entry in assets.items():
        if not (isinstance(entry, dict) and isinstance(entry.get("path"), str)
                and type(entry.get("size")) is int and entry["size"] >= 0
                and isinstance(entry.get("sha256"), str) and _HEX64.match(entry["sha256"])):
            raise ProjectLoadError(f"{manifest_path}: corrupt manifest (asset {key[:80]!r} needs "
                                   "a path, a size and a sha256)")
        if not _KEY_RE.match(key) or not _is_safe_relative(entry["path"]):
            raise ProjectLoadError(f"{manifest_path}: refused: asset {key[:80]!r} points outside "
                                   f"the project ({entry['path'][:80]!r})")


def _is_safe_relative(rel: str) -> bool:
    if "\\" in rel or "\x00" in rel or rel.startswith("/") or ":" in rel:
        return False
    parts = rel.split("/")
    return len(parts) >= 2 and parts[0] in ASSET_DIRS and all(p not in ("", ".", "..")
                                                              for p in parts)


def _link_on_the_way(root: Path, rel: str, folders: dict[str, str | None]) -> str | None:
    """Why the file ``rel`` of the project ``root`` is refused: a link or special file at the
    file or any folder on the way to it (never followed); None if there is none. `folders`
    remembers the folders' answers across the files of one check (assets share folders)."""
    parts = rel.split("/")
    for i in range(1, len(parts) + 1):
        sub = "/".join(parts[:i])
        if i < len(parts):
            if sub not in folders:
                folders[sub] = _not_plain(root / sub, allow_dir=True)
            problem = folders[sub]
        else:
            problem = _not_plain(root / sub, allow_dir=False)
        if problem:
            what = "it" if i == len(parts) else f"the folder {root / sub}"
            return (f"refused: {what} {problem} (links and special files are not followed "
                    "inside a project)")
    return None


def _check_assets(folder: Path, manifest_path: Path, entries: dict):
    assets: dict[str, AssetRef] = {}
    problems: list[str] = []
    damaged: set[str] = set()
    root = folder.resolve()
    folders: dict[str, str | None] = {}
    for key, entry in sorted(entries.items()):
        ref = AssetRef(key, entry["path"], entry["size"], entry["sha256"])
        problem = _asset_problem(root, ref, folders)
        if problem:
            problems.append(f"{folder / ref.path}: {problem} (asset {key} of {manifest_path})")
            damaged.add(key)
        else:
            assets[key] = ref
    return assets, problems, damaged


def _asset_problem(root: Path, ref: AssetRef, folders: dict[str, str | None]) -> str | None:
    """Why the asset's file is not usable; None if it is intact. Its path is a safe relative
    one (no "..", checked with the manifest), so with no link on the way the file lies inside
    the project: one lstat per folder per load, an lstat and a stat per file (a project opens
    with ~150 assets)."""
    path = root / ref.path
    try:
        link = _link_on_the_way(root, ref.path, folders)
        if link:
            return link
        try:
            st = os.stat(path)
        except FileNotFoundError:
            return "missing"
        if not stat.S_ISREG(st.st_mode):
            return "missing"
        if st.st_size != ref.size:
            return f"damaged (size {st.st_size} bytes, expected {ref.size})"
        if _hash_cached(path, st) != ref.sha256:
            return "damaged (checksum does not match)"
    except OSError as err:
        return f"cannot read ({err.strerror or err})"
    return None
