"""Demo data, generated from the synthetic actor at first use and cached per user.

``ensure_demo(*, progress=None, cancel=None) -> DemoPaths`` returns the paths of the cached demo,
generating it first when the cache is missing, incomplete or of another version:

- ``train_video``          calibration video (mp4v, 30 fps), 9 gestures x 6 takes
- ``labels_json``          its labels (DESIGN §4 labels.json)
- ``regions_json``         the default CR template (DESIGN §4 regions.json)
- ``performance_video``    a free performance with head motion and a lighting change
- ``performance_truth_npy`` float32 (N, 16) true muscle intensities of the performance

The folder is ``$COART_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/coart-studio/demo-v<N>``
(``~/.cache`` without XDG). Every file is written under a temporary name and renamed when
complete; the stamp file ``demo.json`` is written last, so an interrupted generation is never
mistaken for a complete cache and is simply regenerated next time.
"""
from __future__ import annotations

import io
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import CancelledError
from .fileio import atomic_write_bytes, atomic_write_json
from .synth import SyntheticActor, make_calibration_session, make_performance

# Bump whenever synth.py's rendering, the sessions or the default template change, so caches
# made by an older actor are regenerated.
DEMO_VERSION = 3
STAMP_NAME = "demo.json"
FPS = 30.0
CALIBRATION_SEED = 0
PERFORMANCE_SEED = 1
CALIBRATION_REPS = 6
PERFORMANCE_FRAMES = 600

Progress = Callable[[float, str], None]
Cancel = Callable[[], bool]


@dataclass(frozen=True)
class DemoPaths:
    folder: Path
    train_video: Path
    labels_json: Path
    regions_json: Path
    performance_video: Path
    performance_truth_npy: Path

    @classmethod
    def in_folder(cls, folder: Path) -> "DemoPaths":
        return cls(folder, folder / "train.mp4", folder / "labels.json", folder / "regions.json",
                   folder / "performance.mp4", folder / "performance_truth.npy")

    def files(self) -> tuple[Path, ...]:
        return (self.train_video, self.labels_json, self.regions_json, self.performance_video,
                self.performance_truth_npy)


def demo_folder() -> Path:
    from model.userdirs import OVERRIDES, user_dir
    if os.environ.get(OVERRIDES["cache"]):   # the override names the demo folder itself
        return user_dir("cache")
    return user_dir("cache") / f"demo-v{DEMO_VERSION}"


def _stamp() -> dict:
    return {"demo_version": DEMO_VERSION, "calibration_seed": CALIBRATION_SEED,
            "calibration_reps": CALIBRATION_REPS, "performance_seed": PERFORMANCE_SEED,
            "performance_frames": PERFORMANCE_FRAMES}


def is_complete(paths: DemoPaths) -> bool:
    """True when the stamp says this exact demo was finished and every file is still there."""
    try:
        stamp = json.loads((paths.folder / STAMP_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return stamp == _stamp() and all(p.is_file() and p.stat().st_size > 0 for p in paths.files())


def ensure_demo(*, progress: Progress | None = None, cancel: Cancel | None = None) -> DemoPaths:
    paths = DemoPaths.in_folder(demo_folder())
    if is_complete(paths):
        if progress:
            progress(1.0, "demo ready")
        return paths
    _generate(paths, progress or (lambda fraction, text: None), cancel or (lambda: False))
    return paths


def _generate(paths: DemoPaths, progress: Progress, cancel: Cancel) -> None:
    paths.folder.mkdir(parents=True, exist_ok=True)
    (paths.folder / STAMP_NAME).unlink(missing_ok=True)   # from here on the cache is incomplete
    progress(0.0, "rendering the calibration session")
    actor = SyntheticActor(CALIBRATION_SEED)
    session = make_calibration_session(CALIBRATION_SEED, reps=CALIBRATION_REPS, actor=actor)
    _check(cancel)
    progress(0.4, "writing the calibration video")
    _write_video(paths.train_video, session.frames, cancel)
    atomic_write_json(paths.labels_json, session.labels)
    atomic_write_json(paths.regions_json, session.regions)
    progress(0.6, "rendering the performance")
    performance = make_performance(PERFORMANCE_SEED, n_frames=PERFORMANCE_FRAMES, actor=actor)
    _check(cancel)
    progress(0.85, "writing the performance video")
    _write_video(paths.performance_video, performance.frames, cancel)
    _write_npy(paths.performance_truth_npy, performance.truth)
    atomic_write_json(paths.folder / STAMP_NAME, _stamp())
    progress(1.0, "demo ready")


def _check(cancel: Cancel) -> None:
    if cancel():
        raise CancelledError("demo generation cancelled; it restarts next time")


def _write_video(path: Path, frames: np.ndarray, cancel: Cancel) -> None:
    """Grayscale frames as an mp4 through the project's one video writer (atomic, verified)."""
    from model.frames import write_video
    write_video(path, frames, FPS, cancel=cancel)


def _write_npy(path: Path, array: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.save(buffer, np.ascontiguousarray(array), allow_pickle=False)
    atomic_write_bytes(path, buffer.getvalue())
