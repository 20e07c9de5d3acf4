"""A per-user cache of the Analyzer's folded projections (model.analysis).

Folding the descriptor into each CR's projection (the feathers' distance transforms, a blur of
every ICA row, the Laplacian's taps) is most of an analyzer's construction: ~40 ms of the 0.3 s
a `coart analyze` of a short clip takes, and again whenever the GUI builds an analyzer. The
folds depend only on the trained models and the descriptor, so they are kept in the user's
cache folder (model.userdirs), one .npz per set of inputs, named by a digest of everything the
fold reads; a later analyzer of the same models loads them (~2 ms), the same bits.

A cache is never needed: an entry that is missing, unreadable, damaged or of other shapes is
folded again, and one that cannot be written is skipped. Entries are written atomically (not
fsynced: one lost in a crash is folded again); only the KEEP_ENTRIES most recently used are kept.
"""
from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from model.fileio import NpzError, atomic_write_bytes, load_npz, npz_bytes

# Bumped whenever the fold's arithmetic changes: entries of another version are never read.
FOLD_VERSION = 1
KEEP_ENTRIES = 32
STALE_TEMPORARY_S = 600
FOLDS_FOLDER = "folds"

Fold = tuple[tuple[slice, slice], np.ndarray]   # (rectangle of the warped box, projection)


def fold_folder() -> Path:
    from model.userdirs import user_dir
    return user_dir("cache") / FOLDS_FOLDER


def fold_key(models: Sequence, regions: Sequence, descriptor) -> str:
    """The digest of what the fold of these CRs reads: their models' projections and pixels,
    their polygons, the descriptor's boxes, blur, feather and Laplacian, and the versions of
    the libraries whose kernels compute it."""
    import cv2

    normaliser = descriptor.normaliser
    digest = hashlib.blake2b(digest_size=20)
    header = (FOLD_VERSION, cv2.__version__, np.__version__, tuple(descriptor.template.frame_size),
              descriptor.laplacian_ksize, descriptor.blur, descriptor.blur_ksize,
              descriptor.feather_width, tuple(descriptor.box), tuple(normaliser.box),
              tuple((s.start, s.stop) for s in normaliser.roi_in_box), len(models))
    digest.update(repr(header).encode())
    for model, region in zip(models, regions, strict=True):
        for array in (np.asarray(region.polygon, np.float64), np.asarray(model.M),
                      np.asarray(model.pixel_index)):
            digest.update(repr((array.dtype.str, array.shape)).encode())
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def cached_folds(key: str, rows: Sequence[int], fold: Callable[[], list[Fold]]) -> list[Fold]:
    """The folds of `key` from the cache, else `fold()` (then stored). `rows` are each CR's
    number of projection rows, which a loaded entry must have."""
    folder = fold_folder()
    path = folder / f"{key}.npz"
    loaded = _load(path, rows)
    if loaded is not None:
        try:
            os.utime(path)   # recently used: kept by _prune
        except OSError:
            pass
        return loaded
    folds = fold()
    _store(folder, path, folds)
    return folds


def _load(path: Path, rows: Sequence[int]) -> list[Fold] | None:
    """The entry's folds, or None when it is not one for CRs of these row counts."""
    try:
        arrays = load_npz(path, expected={"rectangles": (len(rows), 4), "projections": (None,)})
    except (OSError, NpzError):
        return None
    rectangles, flat = arrays.get("rectangles"), arrays.get("projections")
    if (len(arrays) != 2 or rectangles is None or flat is None or rectangles.dtype != np.int64
            or flat.dtype != np.float32):
        return None
    folds, start = [], 0
    for n_rows, (r0, r1, c0, c1) in zip(rows, rectangles.tolist()):
        if not (0 <= r0 < r1 and 0 <= c0 < c1):
            return None
        size = n_rows * (r1 - r0) * (c1 - c0)
        projection = flat[start:start + size]
        if projection.size != size:
            return None
        folds.append(((slice(r0, r1), slice(c0, c1)), projection.reshape(n_rows, -1)))
        start += size
    return folds if start == flat.size else None


def _store(folder: Path, path: Path, folds: list[Fold]) -> None:
    # Two arrays, not two per CR: each .npz member costs its header's parsing when loaded.
    rectangles = np.array([[rows.start, rows.stop, cols.start, cols.stop]
                           for (rows, cols), _ in folds], np.int64).reshape(-1, 4)
    projections = np.concatenate([projection.ravel() for _, projection in folds]).astype(np.float32)
    try:
        # All or nothing, but not fsynced: a lost entry is only folded again.
        atomic_write_bytes(path, npz_bytes({"rectangles": rectangles, "projections": projections}),
                           durable=False)
        _prune(folder)
    except OSError:
        pass   # a read-only or full cache folder: the next analyzer folds again


def _prune(folder: Path) -> None:
    """Keep the KEEP_ENTRIES most recently used entries; drop a write's leftover temporary
    file (a crash between writing and renaming) once it is STALE_TEMPORARY_S old."""
    import time

    entries, stale = [], time.time_ns() - STALE_TEMPORARY_S * 10 ** 9
    for entry in os.scandir(folder):
        if not entry.is_file(follow_symlinks=False):
            continue
        modified = entry.stat(follow_symlinks=False).st_mtime_ns
        if entry.name.endswith(".npz"):
            entries.append((modified, entry.path))
        elif entry.name.endswith(".tmp") and modified < stale:
            _unlink(entry.path)
    for _, path in sorted(entries, reverse=True)[KEEP_ENTRIES:]:
        _unlink(path)


def _unlink(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass
