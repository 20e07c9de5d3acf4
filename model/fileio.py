"""Small atomic file primitives shared by every writer in the engine.

A file is written under a temporary name in the same folder, flushed and fsynced, then renamed
over the target with os.replace, so a reader sees either the old bytes or the new, never half.
"""
from __future__ import annotations

import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np


def fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    fsync_dir(path.parent)


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=1, sort_keys=False) + "\n").encode("utf-8"))


def read_json(path: str | os.PathLike, error: type[Exception], what: str) -> Any:
    """The parsed JSON of `path`; an unreadable or invalid file raises `error` naming the file
    and `what` it should hold ("the labels", "the CR template")."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror or err})") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise error(f"{path}: not valid JSON ({err})") from err


def json_safe(value: Any) -> Any:
    """NaN and infinities -> None, recursively, so the value is strict JSON (the project
    manifest is)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """Serialise arrays to .npz bytes; refuses object arrays (they would need pickle)."""
    for k, a in arrays.items():
        if np.asarray(a).dtype.hasobject:
            raise TypeError(f"array {k!r} has dtype object; only plain numeric arrays are stored")
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(a) for k, a in arrays.items()})
    return buf.getvalue()


def load_npz(path_or_bytes: str | os.PathLike | bytes) -> dict[str, np.ndarray]:
    """Load every array of an .npz without pickle (object arrays raise ValueError)."""
    src = io.BytesIO(path_or_bytes) if isinstance(path_or_bytes, bytes) else path_or_bytes
    with np.load(src, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
