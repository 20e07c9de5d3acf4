"""Pose-normalised frames of the session video for the difference images of the Regions page
(apex − neutral of a gesture's take), Qt-free. Every frame is registered through
model.registration (`registrar_for(project)`), so the technician's hand seeds are used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.errors import LedError, RegionError
from model.labels import Labels, Segment
from model.regions import difference_image
from model.registration import FrameRegistration, registrar_for
from model.warp import PoseNormaliser


def gesture_takes(labels: Labels | None, gesture: str) -> list[list[Segment]]:
    """The labelled takes of `gesture`, in time order."""
    if labels is None:
        return []
    return labels.takes([s for s in labels.segments if s.gesture == gesture])


def apex_frame(take: list[Segment]) -> int:
    """The frame that shows a take at its strongest: the middle of its apex, else the end of its
    positive (rising) phase, else the middle of the take."""
    by_phase = {s.phase: s for s in take}
    if "apex" in by_phase:
        return (by_phase["apex"].start + by_phase["apex"].end) // 2
    if "positive" in by_phase:
        return by_phase["positive"].end
    return (take[0].start + take[-1].end) // 2


@dataclass
class GestureView:
    """What the editor shows: the neutral frame, the difference overlay (None without a take)
    and a line saying what it is."""
    neutral: np.ndarray
    difference: np.ndarray | None
    note: str


class PoseFrames:
    """Pose-normalised frames of a project's calibration video, cached by index."""

    def __init__(self, project):
        self.project = project
        self.registrar = registrar_for(project)   # method, parameters and the hand seeds
        self.source = project.training_source()
        self.n_frames = len(self.source)
        self.ksize = int(project.settings.get("laplacian_ksize", 3))
        self.normaliser = PoseNormaliser(project.led_reference, tuple(project.template.frame_size),
                                         self.ksize)
        self._warped: dict[int, np.ndarray] = {}

    def close(self) -> None:
        self.source.close()

    def warped(self, index: int, fallback_leds: np.ndarray | None = None) -> np.ndarray:
        """Frame `index` warped onto the reference pose (LedError when its LEDs are not found
        and there is no fallback)."""
        if index not in self._warped:
            if not 0 <= index < self.n_frames:
                raise RegionError(f"frame {index} is outside the calibration video "
                                  f"(frames 0-{self.n_frames - 1})")
            img = self.source.read(index)
            leds = self.registration(img, index).points
            if leds is None:
                leds = fallback_leds
            if leds is None:
                raise LedError(f"LEDs not found in frame {index} of the calibration video")
            self._warped[index] = self.normaliser.warp(img, leds)
        return self._warped[index]

    def registration(self, img: np.ndarray, index: int) -> FrameRegistration:
        """Frame `index` registered on its own (a seeded frame from the technician's clicks,
        any other by a fresh detection: these are single frames, not a sequence)."""
        self.registrar.reset()
        return self.registrar.update(img, index)

    def gesture_view(self, labels: Labels | None, gesture: str, take_index: int,
                     laplacian: bool) -> GestureView:
        neutral_index = labels.neutral_frame if labels is not None else 0
        neutral = self.warped(neutral_index, fallback_leds=self.project.led_reference)
        takes = gesture_takes(labels, gesture)
        if not takes:
            return GestureView(neutral, None, f"no labelled take of {gesture}: label it on the "
                                              f"Labels page to see its difference image")
        take_index = min(max(take_index, 0), len(takes) - 1)
        apex = apex_frame(takes[take_index])
        diff = difference_image(neutral, self.warped(apex), laplacian, self.ksize)
        kind = "Laplacian" if laplacian else "raw"
        return GestureView(neutral, diff, f"{gesture}, take {take_index + 1} of {len(takes)}: "
                                          f"apex frame {apex} − neutral frame {neutral_index} "
                                          f"({kind})")
