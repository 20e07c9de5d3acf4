"""The guided calibration session (the script the actor follows and the labels proposed from its
timing) and the bright-blob feedback of the LED controls. Whole-video tracking is
model.registration's (`track_video`, `track_frames`).

The calibration script is counted in *frames*, not seconds: the page's clock (a QTimer) records
one frame per tick and advances the script by one frame, so the proposed segments name exactly
the frames that were recorded while each prompt was on screen.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from model.catalogue import COMBINE, GESTURES, combination_gesture
from model.labels import Labels, Segment
from model.leds import LedParams, automatic_thresholds

# What the actor is asked to do for each gesture (the prompt's verb).
GESTURE_PROMPTS: dict[str, str] = {
    "forehead_raise": "Raise your eyebrows",
    "brow_furrow": "Furrow your brow",
    "eye_squint": "Squint",
    "eye_blink": "Close your eyes",
    "snarl": "Snarl",
    "smile": "Smile",
    "cheek_pinch": "Pull your mouth corners sideways",
    "frown": "Frown",
    "chin_crinkle": "Crinkle your chin",
}


def gesture_prompt(gesture: str) -> str:
    """The prompt of a gesture; a combination's joins its parts' ("Smile and pull your mouth
    corners sideways")."""
    parts = gesture.split(COMBINE)
    return " and ".join([GESTURE_PROMPTS[parts[0]]]
                        + [GESTURE_PROMPTS[p][0].lower() + GESTURE_PROMPTS[p][1:] for p in parts[1:]])


def combination_gestures(template) -> tuple[str, ...]:
    """The gestures of the template's combinations (pseudo-muscles), once each, in CR order:
    append them to the script's gestures to calibrate them (calibration_script(gestures=...))."""
    return tuple(dict.fromkeys(combination_gesture(c) for r in template.regions
                               for c in r.combinations))


def session_gestures(template) -> tuple[str, ...]:
    """The gestures a guided session asks for: the nine, then the template's combinations."""
    return GESTURES + combination_gestures(template)


# Seconds of each step of one take. Onset, hold and release become the positive, apex and
# negative segments; the relax before a take is neutral and unlabelled.
STEP_SECONDS = {"relax": 1.5, "onset": 1.0, "hold": 1.5, "release": 1.0}
COUNTDOWN_SECONDS = 3.0   # "get ready" before the first take; its middle frame is the neutral one
STEP_PHASES = {"onset": "positive", "hold": "apex", "release": "negative"}


@dataclass(frozen=True)
class Prompt:
    """One step of the script: frames [start, start + length) show `text`."""
    gesture: str | None     # None for the countdown
    take: int               # 1-based take number of the gesture (0 for the countdown)
    takes: int
    step: str               # "countdown", "relax", "onset", "hold", "release"
    start: int
    length: int

    @property
    def end(self) -> int:
        """Last frame (inclusive)."""
        return self.start + self.length - 1

    @property
    def phase(self) -> str | None:
        return STEP_PHASES.get(self.step)

    def headline(self) -> str:
        """The large line: "Smile — 3 of 6"."""
        if self.gesture is None:
            return "Get ready: look at the camera and relax"
        return f"{gesture_prompt(self.gesture)} — {self.take} of {self.takes}"

    def step_words(self) -> list[tuple[str, bool]]:
        """The take's steps in order with the current one marked: relax … smile … hold … relax."""
        if self.gesture is None:
            return [("relax", True)]
        verb = gesture_prompt(self.gesture).split()[0].lower()
        words = [("relax", "relax"), (verb, "onset"), ("hold", "hold"), ("relax", "release")]
        return [(word, step == self.step) for word, step in words]


def calibration_script(fps: float, reps: int = 6, gestures: tuple[str, ...] = GESTURES,
                       step_seconds: dict[str, float] | None = None,
                       countdown_seconds: float = COUNTDOWN_SECONDS) -> list[Prompt]:
    """Countdown, then for every gesture `reps` takes of relax, onset, hold, release. `gestures`
    may include combinations (GESTURES + combination_gestures(template)): their takes are
    labelled like any other."""
    seconds = {**STEP_SECONDS, **(step_seconds or {})}
    frames_of = {step: max(1, round(s * fps)) for step, s in seconds.items()}
    script = [Prompt(None, 0, reps, "countdown", 0, max(1, round(countdown_seconds * fps)))]
    start = script[0].length
    for gesture in gestures:
        for take in range(1, reps + 1):
            for step in ("relax", "onset", "hold", "release"):
                script.append(Prompt(gesture, take, reps, step, start, frames_of[step]))
                start += frames_of[step]
    return script


def script_length(script: list[Prompt]) -> int:
    return script[-1].start + script[-1].length


def prompt_at(script: list[Prompt], frame: int) -> Prompt | None:
    """The prompt on screen while `frame` is recorded (None past the end)."""
    for prompt in script:
        if prompt.start <= frame <= prompt.end:
            return prompt
    return None


def proposed_labels(script: list[Prompt], n_recorded: int) -> Labels:
    """Segments from the prompt timing, for the frames actually recorded (a session stopped early
    keeps its complete steps only)."""
    countdown = script[0]
    neutral = min(countdown.start + countdown.length // 2, max(n_recorded - 1, 0))
    segments = [Segment(p.gesture, p.phase, p.start, p.end) for p in script
                if p.phase is not None and p.end < n_recorded]
    return Labels(neutral, segments)


# ---- live feedback of the LED controls -----------------------------------------------------------

def display_threshold(img: np.ndarray, params: LedParams) -> int | None:
    """The threshold the detector tries first: the fixed one, or the top rung of the ladder."""
    if params.threshold is not None:
        return params.threshold
    ladder = automatic_thresholds(img, params.auto_levels)
    return ladder[0] if ladder else None


def bright_blobs(img: np.ndarray, threshold: int, params: LedParams) -> tuple[np.ndarray, int, int]:
    """(mask of pixels above `threshold`, number of blobs, number inside the area range)."""
    mask = img > threshold
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    lo, hi = params.area_min * img.size, params.area_max * img.size
    return mask, int(n - 1), int(((areas >= lo) & (areas <= hi)).sum())
