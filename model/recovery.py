"""Autosave and crash recovery copies, kept in a per-user data folder — never in the project.

Folder: ``$COART_DATA_DIR/recovery`` if set, else ``$XDG_DATA_HOME/coart-studio/recovery``, else
``~/.local/share/coart-studio/recovery``. One slot per project, keyed by its resolved path (or
by the document's uid while it is untitled)::

    recovery/<key>/copy.coart/     a full project, written by the same atomic save
    recovery/<key>/origin.json     {"project_path", "saved_at", "kind": "autosave"|"emergency"}

The GUI's side (app/autosave.py) in four calls:

    write_recovery(project) -> Path            # on the timer, while project.dirty
    find_recovery(project_path) -> RecoveryCopy | None   # when opening: newer than the project?
    load_recovery(found) -> Project            # "Recover": dirty, path = the original project
    discard(project) / discard_found(found)    # after a clean save or close / "Discard"
    write_emergency(project) -> Path           # from the uncaught-exception hook

A copy that cannot be written raises RecoveryError (a CoartError) once per call; the project
files are never touched by any of these.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from model.errors import ProjectLoadError, ProjectSaveError
from model.userdirs import user_dir
from model.fileio import atomic_write_json

COPY_DIR = "copy.coart"
ORIGIN_FILE = "origin.json"


class RecoveryError(ProjectSaveError):
    """A recovery copy that could not be written; editing can go on, the project is untouched."""


@dataclass(frozen=True)
class RecoveryCopy:
    folder: Path                  # recovery/<key>
    project_path: Path | None     # the project it recovers (None: never saved)
    saved_at: datetime
    kind: str                     # "autosave" or "emergency"

    @property
    def copy_path(self) -> Path:
        return self.folder / COPY_DIR


def recovery_dir() -> Path:
    return user_dir("data") / "recovery"   # model.userdirs: the per-user folders of every OS


def slot_for(project_path: str | os.PathLike | None, uid: str = "") -> Path:
    if project_path is None:
        return recovery_dir() / f"untitled-{uid}"
    resolved = str(Path(project_path).expanduser().resolve())
    return recovery_dir() / hashlib.sha256(resolved.encode("utf-8")).hexdigest()[:24]


def _slot_of(project) -> Path:
    return slot_for(project.path, project.uid)


def write_recovery(project, *, kind: str = "autosave") -> Path:
    """Write a full copy of ``project`` into its recovery slot; returns the copy's folder."""
    slot = _slot_of(project)
    copy = slot / COPY_DIR
    try:
        project.save_copy(copy)
        atomic_write_json(slot / ORIGIN_FILE, {
            "project_path": None if project.path is None else str(Path(project.path).resolve()),
            "saved_at": time.time(), "kind": kind,
            "base_manifest_sha": getattr(project, "base_manifest_sha", None)})
    except ProjectSaveError as err:
        raise RecoveryError(f"recovery copy not written: {err}") from err
    except OSError as err:
        raise RecoveryError(f"{slot}: recovery copy not written ({err.strerror})") from err
    return copy


def write_emergency(project) -> Path:
    """The uncaught-exception hook's copy: same slot, marked so the offer says what happened."""
    return write_recovery(project, kind="emergency")


def _read_slot(slot: Path) -> RecoveryCopy | None:
    """The slot's description, or None when it holds no complete copy."""
    try:
        origin = json.loads((slot / ORIGIN_FILE).read_text(encoding="utf-8"))
        saved_at = datetime.fromtimestamp(float(origin["saved_at"]))
        path = origin["project_path"]
        kind = str(origin.get("kind", "autosave"))
    except (OSError, ValueError, KeyError, TypeError, OverflowError):
        return None
    if not (slot / COPY_DIR / "project.json").is_file():
        return None
    return RecoveryCopy(slot, None if path is None else Path(path), saved_at, kind)


def find_recovery(project_path: str | os.PathLike) -> RecoveryCopy | None:
    """The recovery copy of ``project_path`` if it is newer than the saved project."""
    found = _read_slot(slot_for(project_path))
    if found is None:
        return None
    try:
        saved = (Path(project_path) / "project.json").stat().st_mtime
    except OSError:
        saved = float("-inf")  # the project is gone: any copy is newer
    return found if found.saved_at.timestamp() > saved else None


def list_recoveries() -> list[RecoveryCopy]:
    """Every complete recovery copy (untitled projects included), newest first."""
    root = recovery_dir()
    if not root.is_dir():
        return []
    found = [c for c in (_read_slot(d) for d in root.iterdir() if d.is_dir()) if c is not None]
    return sorted(found, key=lambda c: c.saved_at, reverse=True)


def load_recovery(found: RecoveryCopy):
    """Open the copy as the original project, unsaved (saving writes to the original path)."""
    from model.project import Project
    try:
        project = Project.open(found.copy_path)
    except ProjectLoadError as err:
        raise ProjectLoadError(f"the recovery copy cannot be opened: {err}") from err
    project.attach_to(found.project_path, _base_of(found))
    project.mark_dirty()
    return project


def _base_of(found: RecoveryCopy) -> str | None:
    """The manifest the copy's work was based on; an older copy without it is taken as based
    on the project as it is now (the behaviour before writers were checked)."""
    try:
        origin = json.loads((found.folder / ORIGIN_FILE).read_text(encoding="utf-8"))
        if "base_manifest_sha" in origin:
            return origin["base_manifest_sha"]
    except (OSError, ValueError, AttributeError):
        pass
    if found.project_path is None:
        return None
    try:
        from model.storage import MANIFEST, sha256_bytes
        return sha256_bytes((found.project_path / MANIFEST).read_bytes())
    except OSError:
        return None


def discard(project) -> None:
    """Remove ``project``'s recovery copy (after a clean save or close)."""
    _remove(_slot_of(project))


def discard_found(found: RecoveryCopy) -> None:
    _remove(found.folder)


def _remove(slot: Path) -> None:
    if slot.parent != recovery_dir() or not slot.is_dir():
        return  # only ever delete a slot inside the recovery folder
    (slot / ORIGIN_FILE).unlink(missing_ok=True)  # first: a half-removed slot is never offered
    shutil.rmtree(slot, ignore_errors=True)
