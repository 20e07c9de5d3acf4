"""One writer at a time per project folder (DESIGN §5).

A writer holds an advisory ``flock`` on ``PROJECT/.coart-lock`` for the duration of a save, and
a CLI command that saves holds it from open to save (``Project.open(..., lock=True)``), so a
script's open → train → save is one step no other writer can interleave with. The file names
the holder (pid, host, what it is doing) for the one line a second writer gets
(`ProjectLockedError`, exit 2). The kernel drops a flock when its process dies, so the lock of
a crashed or killed process is simply taken over; the file itself is left in place (deleting
a lock file races with the next taker).

The studio does not hold the lock while a project is merely open: it takes it for each save,
and each save checks that the manifest is still the one the document was read from
(storage.save_project ``expect_manifest``), so a script's training committed in between is
never overwritten silently. Inside one process the lock is re-entrant (a counted hold per
folder, plus a thread lock so two threads' saves do not interleave).
"""
from __future__ import annotations

import fcntl
import json
import os
import socket
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from model.errors import ProjectSaveError

LOCK_FILE = ".coart-lock"


class ProjectLockedError(ProjectSaveError):
    """The project is being written by another process (the message names it)."""


@dataclass
class _Hold:
    fd: int
    count: int
    thread_lock: threading.RLock


_held: dict[str, _Hold] = {}
_registry_lock = threading.Lock()


def _key(folder: Path) -> str:
    return os.path.realpath(folder)


def describe_holder(raw: bytes) -> str:
    try:
        info = json.loads(raw.decode("utf-8"))
        return (f"{info.get('purpose', 'a writer')} (pid {int(info['pid'])} on "
                f"{str(info['host'])[:64]})")
    except Exception:  # an empty or foreign lock file still means "someone"
        return "another process"


def acquire(folder: str | os.PathLike, purpose: str = "saving") -> None:
    """Take the write lock of ``folder`` (which must exist) or raise ProjectLockedError."""
    folder = Path(folder)
    key = _key(folder)
    with _registry_lock:
        hold = _held.get(key)
    if hold is not None:
        hold.thread_lock.acquire()
        with _registry_lock:
            hold.count += 1
        return
    path = folder / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as err:
        raise ProjectSaveError(f"{path}: cannot create the project's lock file "
                               f"({err.strerror}); nothing was saved") from err
    if not _flock_soon(fd):
        holder = describe_holder(os.pread(fd, 4096, 0))
        os.close(fd)
        raise ProjectLockedError(f"{folder}: in use by {holder}; try again when it has "
                                 "finished") from None
    info = {"pid": os.getpid(), "host": socket.gethostname(), "purpose": f"coart {purpose}",
            "since": time.strftime("%Y-%m-%dT%H:%M:%S")}
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode("utf-8"), 0)
    except OSError:
        pass  # the flock is what excludes; the text only names the holder
    hold = _Hold(fd, 1, threading.RLock())
    hold.thread_lock.acquire()
    with _registry_lock:
        _held[key] = hold


def _flock_soon(fd: int, attempts: int = 4, pause_s: float = 0.05) -> bool:
    """Take the flock, waiting a moment for a holder that is just finishing (or a reader's
    brief probe, see holder()); False if it stays held."""
    for attempt in range(attempts):
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except OSError:
            if attempt + 1 < attempts:
                time.sleep(pause_s)
    return False


def release(folder: str | os.PathLike) -> None:
    key = _key(Path(folder))
    with _registry_lock:
        hold = _held.get(key)
        if hold is None:
            return
        hold.count -= 1
        last = hold.count == 0
        if last:
            del _held[key]
    hold.thread_lock.release()
    if last:
        os.close(hold.fd)  # closing the descriptor drops the flock


def rekey(old: str | os.PathLike, new: str | os.PathLike) -> None:
    """The held folder was renamed (``coart new`` renames its temporary folder into place)."""
    with _registry_lock:
        hold = _held.pop(_key(Path(old)), None)
        if hold is not None:
            _held[_key(Path(new))] = hold


@contextmanager
def holding(folder: str | os.PathLike, purpose: str = "saving"):
    acquire(folder, purpose)
    try:
        yield
    finally:
        release(folder)


def is_held_here(folder: str | os.PathLike) -> bool:
    with _registry_lock:
        return _key(Path(folder)) in _held


def holder(folder: str | os.PathLike) -> str | None:
    """Who holds ``folder``'s lock in another process (for the studio's read-only offer), or
    None when it is free (or held by this process)."""
    folder = Path(folder)
    if is_held_here(folder):
        return None
    try:
        fd = os.open(folder / LOCK_FILE, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            return describe_holder(os.pread(fd, 4096, 0))
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)
