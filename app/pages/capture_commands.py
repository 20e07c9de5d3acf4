"""Undo commands of the Capture page; the rules are the model's:

- SeedLedsCommand: four clicked LEDs of one frame of the session video
  (``Project.seed_leds``: tracking restarts from them; a seed on the neutral frame is also the
  LED reference).
- LedParamsCommand: a new LedParams (one slider drag merges into one step).
- RecordCalibrationCommand: a recorded calibration session becomes the project's training
  video with its proposed labels and LED reference (``Project.replace_session``: the old
  models were trained on another video, so they go too; undo brings everything back).
- SetRegistrationCommand: another registration method (``Project.set_registration``: every
  frame's pose changes, so the trained models go; undo brings method, reference and models back).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Hashable

import numpy as np

from app.commands import ProjectCommand, SetValueCommand
from model.labels import Labels
from model.leds import LedParams
from model.project import LED_SEEDS_KEY as SEEDS_KEY  # noqa: F401 (the key, for tests)


def neutral_frame(project: Any) -> int:
    return project.labels.neutral_frame if project.labels is not None else 0


def project_seeds(project: Any) -> dict[str, list]:
    """The stored seeds as {"frame": [[x, y] x4]}, well-formed ones only."""
    return {str(frame): points.tolist() for frame, points in project.led_seeds().items()}


class SeedLedsCommand(ProjectCommand):
    def __init__(self, project: Any, frame: int, points: np.ndarray):
        super().__init__(project, f"Seed LEDs on frame {frame}")
        self.frame = int(frame)
        self.points = np.asarray(points, np.float64).copy()
        self.before = project.snapshot("leds")

    def apply(self) -> None:
        self.project.seed_leds(self.frame, self.points)

    def revert(self) -> None:
        self.project.restore(self.before)


def led_params_command(project: Any, new: LedParams, text: str,
                       merge_key: Hashable | None) -> SetValueCommand:
    """Replace project.led_params; commands with the same `merge_key` (one drag) merge."""
    return SetValueCommand.from_getter(project, lambda: project.led_params,
                                       project.set_led_params, new, text, merge_key=merge_key)


class RecordCalibrationCommand(ProjectCommand):
    def __init__(self, project: Any, video: Path, labels: Labels, led_reference: np.ndarray | None):
        super().__init__(project, f"Record calibration session ({len(labels.segments)} segments)")
        self.video = Path(video).resolve()
        self.labels = labels
        self.led_reference = None if led_reference is None else np.asarray(led_reference, np.float64)
        self.before = project.snapshot("video", "labels", "leds", "models")

    def apply(self) -> None:
        self.project.replace_session(self.video, self.labels, self.led_reference)

    def revert(self) -> None:
        self.project.restore(self.before)


class SetRegistrationCommand(ProjectCommand):
    def __init__(self, project: Any, method: str, reference, title: str):
        """`reference`: model.registration.method_reference(project, method), computed (and
        checked) before the push."""
        super().__init__(project, f"Registration: {title}")
        self.method = method
        self.reference = reference
        self.before = project.snapshot("settings", "leds", "models")

    def apply(self) -> None:
        self.project.set_registration(self.method, self.reference)

    def revert(self) -> None:
        self.project.restore(self.before)
