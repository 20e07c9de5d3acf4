"""Undo commands of the Capture page.

- SeedLedsCommand: four clicked LEDs of one frame of the session video. The seed is kept in
  ``project.extra["led_seeds"]`` ({"frame": [[x, y] x4]}, JSON) so tracking restarts from it;
  a seed on the neutral frame is also the project's LED reference (the pose every frame is
  warped onto).
- LedParamsCommand: a new LedParams (one slider drag merges into one step).
- RecordCalibrationCommand: a recorded calibration session becomes the project's training
  video with its proposed labels and LED reference; the old models were trained on another
  video, so they go too (undo brings everything back).
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Hashable

import numpy as np

from app.commands import ProjectCommand, SetValueCommand
from model.labels import Labels
from model.leds import LedParams
from model.project import LED_SEEDS_KEY as SEEDS_KEY


def neutral_frame(project: Any) -> int:
    return project.labels.neutral_frame if project.labels is not None else 0


def project_seeds(project: Any) -> dict[str, list]:
    return project.extra.get(SEEDS_KEY, {})


class SeedLedsCommand(ProjectCommand):
    def __init__(self, project: Any, frame: int, points: np.ndarray):
        super().__init__(project, f"Seed LEDs on frame {frame}")
        self.frame = int(frame)
        self.points = np.asarray(points, np.float64).copy()
        self.old_seeds = copy.deepcopy(project.extra.get(SEEDS_KEY))
        self.old_reference = None if project.led_reference is None else project.led_reference.copy()
        self.sets_reference = self.frame == neutral_frame(project)

    def apply(self) -> None:
        seeds = copy.deepcopy(self.old_seeds) or {}
        seeds[str(self.frame)] = self.points.tolist()
        self.project.extra[SEEDS_KEY] = seeds
        if self.sets_reference:
            self.project.led_reference = self.points.copy()

    def revert(self) -> None:
        if self.old_seeds is None:
            self.project.extra.pop(SEEDS_KEY, None)
        else:
            self.project.extra[SEEDS_KEY] = copy.deepcopy(self.old_seeds)
        self.project.led_reference = None if self.old_reference is None else self.old_reference.copy()


def led_params_command(project: Any, new: LedParams, text: str,
                       merge_key: Hashable | None) -> SetValueCommand:
    """Replace project.led_params; commands with the same `merge_key` (one drag) merge."""
    return SetValueCommand.from_getter(project, lambda: project.led_params,
                                       lambda value: setattr(project, "led_params", value),
                                       new, text, merge_key=merge_key)



class RecordCalibrationCommand(ProjectCommand):
    def __init__(self, project: Any, video: Path, labels: Labels, led_reference: np.ndarray | None):
        super().__init__(project, f"Record calibration session ({len(labels.segments)} segments)")
        self.video = Path(video).resolve()
        self.labels = labels
        self.led_reference = None if led_reference is None else np.asarray(led_reference, np.float64)
        self.old = self._state()

    def _state(self) -> dict:
        p = self.project
        return {"video": p.session_video_state(),
                "labels": p.labels, "led_reference": p.led_reference, "models": dict(p.models),
                "seeds": copy.deepcopy(p.extra.get(SEEDS_KEY))}

    def _restore(self, state: dict) -> None:
        p = self.project
        if isinstance(state["video"], Path):
            p.set_session_video(state["video"])
        else:
            p.restore_session_video(state["video"])
        p.labels = state["labels"]
        p.led_reference = state["led_reference"]
        p.models = dict(state["models"])
        if state["seeds"] is None:
            p.extra.pop(SEEDS_KEY, None)
        else:
            p.extra[SEEDS_KEY] = copy.deepcopy(state["seeds"])

    def apply(self) -> None:
        self._restore({"video": self.video,
                       "labels": self.labels, "led_reference": self.led_reference, "models": {},
                       "seeds": None})

    def revert(self) -> None:
        self._restore(self.old)
