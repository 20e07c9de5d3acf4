"""The bundled demo as a ready project: calibrated actor, trained regions and a video-reconstruction
character, built once from the synthetic demo data (model/demo.py) into the same cache folder.

`make demo` and the GUI's first launch open it; `coart bench` measures on it. Building goes to a
temporary folder that is renamed into place when complete, so an interrupted build is redone.
"""
from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from model.demo import DemoPaths, ensure_demo
from model.errors import CancelledError
from model.fileio import atomic_write_json

PROJECT_NAME = "demo.coart"
ACTOR_CHARACTER = "actor"
BUNDLED_CHARACTER = "pip"
STAMP_NAME = "demo_project.json"
DEMO_PROJECT_VERSION = 5      # 5: pip redrawn at 1024 x 1120

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


def _stamp(paths: DemoPaths) -> dict:
    """Identifies the demo data the project was built from: a regenerated demo rebuilds it."""
    from model.demo import STAMP_NAME as DEMO_STAMP
    demo = json.loads((paths.folder / DEMO_STAMP).read_text(encoding="utf-8"))
    return {"version": DEMO_PROJECT_VERSION, "demo": demo,
            "train_video_bytes": paths.train_video.stat().st_size}


def _is_complete(paths: DemoPaths) -> bool:
    target = paths.folder / PROJECT_NAME
    try:
        stamp = json.loads((paths.folder / STAMP_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return stamp == _stamp(paths) and (target / "project.json").is_file()


def _scaled(progress: Progress, start: float, end: float) -> Progress:
    if progress is None:
        return None
    return lambda f, text="": progress(start + (end - start) * f, text)


def ensure_demo_project(progress: Progress = None, cancel: Cancel = None) -> Path:
    """Path of the demo project, building it (and the demo data) on first use."""
    paths = ensure_demo(progress=_scaled(progress, 0.0, 0.4), cancel=cancel)
    target = paths.folder / PROJECT_NAME
    if _is_complete(paths):
        return target
    from model.character import BUNDLED_DIR, Character
    from model.populate import populate_character
    from model.project import Project

    partial = paths.folder / (PROJECT_NAME + ".partial")
    shutil.rmtree(partial, ignore_errors=True)
    project = Project.create(partial, paths.train_video, labels=paths.labels_json,
                             regions=paths.regions_json)
    project.train(progress=_scaled(progress, 0.4, 0.7), cancel=cancel)
    project.validate(progress=_scaled(progress, 0.7, 0.85), cancel=cancel)  # the Train page's reports
    project.save()
    if cancel is not None and cancel():
        raise CancelledError("demo project build cancelled")
    populate_character(project, ACTOR_CHARACTER, progress=_scaled(progress, 0.85, 0.98), cancel=cancel)
    # The bundled cartoon travels with the demo, so the studio can play it straight away.
    project.add_character(Character.load(BUNDLED_DIR / BUNDLED_CHARACTER))
    project.save()
    (paths.folder / STAMP_NAME).unlink(missing_ok=True)
    shutil.rmtree(target, ignore_errors=True)
    partial.rename(target)
    atomic_write_json(paths.folder / STAMP_NAME, _stamp(paths))
    if progress is not None:
        progress(1.0, "demo project ready")
    return target

