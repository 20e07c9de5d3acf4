"""Shared helpers for the storage tests: a small plain project and byte-level snapshots."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from model import storage
from model.fileio import npz_bytes


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every file (bytes) and folder (None) under ``folder``, by relative path; the writers'
    lock file (rewritten with the holder's pid by every save) only as present."""
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file()
                                               and p.name != ".coart-lock" else None)
            for p in sorted(folder.rglob("*"))}


def plain_assets(seed: int, video: Path | None = None) -> dict:
    rng = np.random.default_rng(seed)
    assets = {
        "models/CR0.npz": npz_bytes({"M": rng.standard_normal((3, 50)).astype(np.float32),
                                     "muscle": np.arange(5, dtype=np.int16)}),
        "models/CR1.npz": npz_bytes({"M": rng.standard_normal((2, 40)).astype(np.float32)}),
    }
    if video is not None:
        assets["media/session.mp4"] = storage.FileAsset(video)
    return assets


def plain_document(seed: int) -> dict:
    return {"name": f"take {seed}", "seed": seed, "labels": {"neutral_frame": 0, "segments": []},
            "settings": {"laplacian_ksize": 3}}


def make_plain_project(folder: Path, seed: int = 0, video: Path | None = None):
    return storage.save_project(folder, plain_document(seed), plain_assets(seed, video))
