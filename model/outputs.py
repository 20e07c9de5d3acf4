"""Where a rendered or exported output may go, and how it gets there without harming anything.

Every user-chosen output (states CSV/JSON, mp4, GIF, PNG folder, take exports) goes through
two steps:

1. ``check_output_target(path, inputs=..., project=...)`` refuses, with one line naming the
   path, a target that is one of the command's inputs (also through a hard link), the session
   video, anything inside a project folder (a folder holding ``project.json``) or inside an input
   folder, a symlink, a folder where a file is wanted, a special file (FIFO, device, socket),
   a missing parent folder, or a parent that is a file.
2. ``atomic_file(target)`` / ``atomic_frames_folder(target)`` give a temporary name beside the
   target; the writer fills and verifies it; on success it is fsynced and renamed over the
   target in one step. On any exception (KeyboardInterrupt included) the temporary is removed and
   an earlier file at the target is untouched. A process killed with -9 leaves only a hidden
   ``.NAME.PID-XXXX.partial`` beside the target, removed by the next write to that target.

PNG sequences go into a new or empty folder; with ``force`` a folder holding only our own
frames (``frame_NNNNN.png``) is replaced, anything else in it is refused.
"""
from __future__ import annotations

import os
import re
import stat
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from model.errors import CoartError
from model.fileio import fsync_dir

PROJECT_MANIFEST = "project.json"     # model.storage.MANIFEST (not imported: storage is heavy)
FRAME_NAME = "frame_{:05d}.png"
FRAME_RE = re.compile(r"frame_\d{5,}\.png")
_PARTIAL_RE = re.compile(r"\.(?P<name>.+)\.(?P<pid>\d+)-[0-9a-f]+\.(partial|old)(\..*)?")


class OutputError(CoartError):
    """An output target that is refused, or an output that could not be written completely."""


# ---- refusing dangerous targets ---------------------------------------------------------------

def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as err:
        raise OutputError(f"{path}: cannot use as output ({err.strerror or err})") from None


def _real(path: Path) -> Path:
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return Path(os.path.abspath(path))


def _is_within(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def project_folder_of(path: Path) -> Path | None:
    """The project folder (holding project.json) that `path` is in or is, else None."""
    for folder in [path, *path.parents]:
        try:
            if (folder / PROJECT_MANIFEST).is_file():
                return folder
        except OSError:
            continue
    return None


def check_output_target(path: str | os.PathLike, *, inputs: Iterable = (), project=None,
                        folder: bool = False, force: bool = False) -> Path:
    """The absolute target for an output at `path` (a file, or a frames folder with `folder`),
    or OutputError with one line saying why it is refused. `inputs` are the files and folders the
    command reads (video, states CSV, character folder ...); `project` a Project or its folder,
    whose session video counts as an input too."""
    if str(path) == "" or "\x00" in str(path):
        raise OutputError(f"{path!r}: not a usable output path")
    target = Path(os.path.abspath(os.fspath(path)))
    info = _lstat(target)
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise OutputError(f"{target}: is a symbolic link; refusing to write through it "
                              "(give the real path)")
        if folder and not stat.S_ISDIR(info.st_mode):
            what = "a file" if stat.S_ISREG(info.st_mode) else "a special file (pipe, device or socket)"
            raise OutputError(f"{target}: exists and is {what}, not a folder (a PNG sequence "
                              "needs a new or empty folder)")
        if not folder and stat.S_ISDIR(info.st_mode):
            raise OutputError(f"{target}: is a folder; give a file name for this output")
        if not folder and not stat.S_ISREG(info.st_mode):
            raise OutputError(f"{target}: is a special file (pipe, device or socket); refusing "
                              "to write to it")
    parent = target.parent
    if not os.path.lexists(parent):
        missing = next(p for p in reversed([parent, *parent.parents]) if not os.path.lexists(p)) \
            if not any(p.is_file() for p in parent.parents) else None
        if missing is not None:
            raise OutputError(f"{target}: the folder {parent} does not exist")
        raise OutputError(f"{target}: {next(p for p in parent.parents if p.is_file())} is a file, "
                          "not a folder")
    if not parent.is_dir():
        raise OutputError(f"{target}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{target}: cannot write into the folder {parent} (read-only or no "
                          "permission)")
    real = _real(parent) / target.name
    inside = project_folder_of(real)   # first: the plainest reason when it is one
    if inside is not None:
        raise OutputError(f"{target}: is inside the project {inside}; write outputs outside "
                          "project folders")
    _refuse_inputs(target, real, info, _input_paths(inputs, project), folder)
    if folder and info is not None:
        _check_frames_folder(target, force)
    return real


def _input_paths(inputs: Iterable, project) -> list[Path]:
    paths = [Path(p) for p in inputs if p is not None and not isinstance(p, (int, bytes))
             and isinstance(p, (str, os.PathLike))]
    if project is not None:
        folder = getattr(project, "path", project)
        if folder is not None:
            paths.append(Path(folder))
        try:
            paths.append(Path(project.video_path()))
        except (AttributeError, CoartError, IndexError):
            pass
    return paths


def _refuse_inputs(target: Path, real: Path, info, inputs: list[Path], folder: bool) -> None:
    for given in inputs:
        source = _real(Path(os.path.abspath(given)))
        if real == source or (info is not None and _same_file(target, given)):
            raise OutputError(f"{target}: is an input of this command ({given}); refusing to "
                              "overwrite it")
        if source.is_dir() and _is_within(real, source):
            raise OutputError(f"{target}: is inside the input folder {given}; write outputs "
                              "elsewhere")
        if folder and _is_within(source, real):
            raise OutputError(f"{target}: holds the input {given}; choose another folder")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _check_frames_folder(target: Path, force: bool) -> None:
    try:
        entries = [e for e in os.scandir(target) if not _PARTIAL_RE.fullmatch(e.name)]
    except OSError as err:
        raise OutputError(f"{target}: cannot read the folder ({err.strerror or err})") from None
    if not entries:
        return
    if not force:
        raise OutputError(f"{target}: the folder is not empty ({len(entries)} entries); use a "
                          "new or empty folder, or --force to replace an earlier PNG sequence")
    foreign = [e.name for e in entries if not (FRAME_RE.fullmatch(e.name) and e.is_file(follow_symlinks=False))]
    if foreign:
        raise OutputError(f"{target}: --force replaces only an earlier PNG sequence, but the "
                          f"folder also holds {foreign[0]!r}" + (f" and {len(foreign) - 1} more"
                                                                 if len(foreign) > 1 else ""))


# ---- writing under a temporary name -----------------------------------------------------------

def _partial_name(target: Path, kind: str) -> Path:
    # The suffix is kept: OpenCV and Pillow choose the container from it.
    return target.with_name(f".{target.name}.{os.getpid()}-{os.urandom(4).hex()}.{kind}{target.suffix}")


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def remove_stale_partials(target: Path) -> None:
    """Remove what a killed earlier write to `target` left beside it (its process is gone)."""
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return
    for entry in entries:
        m = _PARTIAL_RE.fullmatch(entry.name)
        if not m or m["name"] != target.name or _pid_alive(int(m["pid"])):
            continue
        if entry.name.endswith(".old") and not os.path.lexists(target):
            try:   # killed between moving the old sequence aside and putting the new one in
                os.rename(entry.path, target)
                continue
            except OSError:
                pass
        _remove(Path(entry.path))


def _remove(path: Path) -> None:
    try:
        if path.is_dir() and not path.is_symlink():
            for child in path.iterdir():
                if FRAME_RE.fullmatch(child.name) or _PARTIAL_RE.fullmatch(child.name):
                    child.unlink(missing_ok=True)
            path.rmdir()
        else:
            path.unlink(missing_ok=True)
    except OSError:
        pass


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _describe(err: OSError) -> str:
    import errno
    if err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
        return "the disk is full"
    if err.errno in (errno.EROFS, errno.EACCES, errno.EPERM):
        return "the location is read-only or not writable"
    return err.strerror or str(err)


@contextmanager
def atomic_file(target: str | os.PathLike, *, make_parents: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside `target`; when the block ends normally it is fsynced and
    renamed over `target`. Any exception removes it (the old target stays); an OSError becomes
    one-line OutputError. The target must not be a symlink, a folder or a special file."""
    target = Path(os.path.abspath(os.fspath(target)))
    if make_parents:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise OutputError(f"{target}: cannot create its folder ({_describe(err)})") from None
    _refuse_unsafe_file(target)
    remove_stale_partials(target)
    tmp = _partial_name(target, "partial")
    try:
        yield tmp
        if not tmp.exists():
            raise OutputError(f"{target}: nothing was written")
        _fsync_file(tmp)
        _refuse_unsafe_file(target)    # it may have changed while we wrote
        os.replace(tmp, target)
        fsync_dir(target.parent)
    except OSError as err:
        raise OutputError(f"{target}: cannot write ({_describe(err)}); nothing was changed") from None
    finally:
        try:
            if os.path.lexists(tmp):
                os.unlink(tmp)
        except OSError:
            pass


def _refuse_unsafe_file(target: Path) -> None:
    info = _lstat(target)
    if info is None:
        return
    if stat.S_ISLNK(info.st_mode):
        raise OutputError(f"{target}: is a symbolic link; refusing to write through it")
    if stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{target}: is a folder; give a file name for this output")
    if not stat.S_ISREG(info.st_mode):
        raise OutputError(f"{target}: is a special file; refusing to write to it")


def write_bytes_output(target: str | os.PathLike, chunks: Iterable[bytes]) -> None:
    """Write `chunks` to `target` through atomic_file (streamed: one chunk in memory at a time)."""
    with atomic_file(target) as tmp:
        with open(tmp, "wb") as f:
            for chunk in chunks:
                f.write(chunk)


@contextmanager
def atomic_frames_folder(target: str | os.PathLike, *, force: bool = False) -> Iterator[Path]:
    """Yield a new temporary folder beside `target` to fill with frames; at the end it takes
    the target's place (an empty target folder, or with `force` one of only our frames, is
    replaced). Any exception removes the temporary folder and leaves the target as it was."""
    target = Path(os.path.abspath(os.fspath(target)))
    info = _lstat(target)
    if info is not None:
        if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
            raise OutputError(f"{target}: exists and is not a folder; refusing to replace it")
        _check_frames_folder(target, force)
    remove_stale_partials(target)
    tmp = _partial_name(target, "partial")
    old = _partial_name(target, "old")
    try:
        tmp.mkdir()
        yield tmp
        for child in tmp.iterdir():
            _fsync_file(child)
        fsync_dir(tmp)
        if os.path.lexists(target):
            _check_frames_folder(target, force)
            os.rename(target, old)
        os.rename(tmp, target)
        fsync_dir(target.parent)
    except OSError as err:
        if os.path.lexists(old) and not os.path.lexists(target):
            os.rename(old, target)
        raise OutputError(f"{target}: cannot write ({_describe(err)}); nothing was changed") from None
    finally:
        for leftover in (tmp, old):
            if os.path.lexists(leftover):
                _remove(leftover)

