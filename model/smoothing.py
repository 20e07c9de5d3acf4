"""Smoothing of the analysed CR states, per CR (issue 16 §3): a one-euro filter on the
intensities and a hysteresis on the state (muscle) changes, one strength per CR.

The one-euro filter (Casiez, Roussel & Vogel, CHI 2012) is a first-order low-pass whose cutoff
rises with the signal's speed: a held expression is steadied, a fast onset goes through with
little lag. The hysteresis makes a CR change muscle (neutral included) only when the new muscle
has won `hold` frames in a row: a one-frame flicker never reaches the character.

A strength s in [0, 1] sets both: 0 is off (the output is the input, bit for bit), 1 is the
strongest. `added_latency_frames` measures what a strength costs by running the very filter on a
step: the frames until the output reaches half the step, minus the unfiltered ones.

Qt-free and stateful: one `CrSmoother` per CR, `reset()` between takes / loops.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_HOLD_FRAMES = 4        # hysteresis at full strength: a new state must win 4 frames in a row
BETA = 2.0                 # speed coefficient of the one-euro cutoff (intensity units per second)
DERIVATIVE_CUTOFF_HZ = 1.0


def min_cutoff_hz(strength: float) -> float:
    """The one-euro filter's cutoff at rest: 10 Hz (barely filtered) down to 0.3 Hz."""
    return 10.0 * (0.03 ** strength)


def hold_frames(strength: float) -> int:
    return 1 + int(round(strength * (MAX_HOLD_FRAMES - 1)))


def _alpha(cutoff: float, dt: float) -> float:
    tau = 1.0 / (2.0 * math.pi * cutoff)
    return 1.0 / (1.0 + tau / dt)


class OneEuro:
    """One scalar one-euro filter at a fixed frame rate."""

    def __init__(self, min_cutoff: float, beta: float = BETA, fps: float = 30.0):
        self.min_cutoff, self.beta, self.dt = float(min_cutoff), float(beta), 1.0 / float(fps)
        self.reset()

    def reset(self, value: float | None = None) -> None:
        self.value = value
        self.speed = 0.0

    def __call__(self, x: float) -> float:
        if self.value is None:
            self.value = float(x)
            return self.value
        speed = (x - self.value) / self.dt
        a_d = _alpha(DERIVATIVE_CUTOFF_HZ, self.dt)
        self.speed = a_d * speed + (1.0 - a_d) * self.speed
        cutoff = self.min_cutoff + self.beta * abs(self.speed)
        a = _alpha(cutoff, self.dt)
        self.value = a * float(x) + (1.0 - a) * self.value
        return self.value


@dataclass(frozen=True)
class CrState:
    muscle: int        # -1 neutral
    intensity: float


class CrSmoother:
    """One CR: hysteresis on its muscle, a one-euro filter per muscle on its intensity (each
    muscle's filter sees 0 while another or no muscle wins, so an onset rises from 0 and an
    offset falls to it)."""

    def __init__(self, muscles, strength: float, fps: float = 30.0):
        self.strength = float(np.clip(strength, 0.0, 1.0))
        self.muscles = tuple(int(m) for m in muscles)
        self.hold = hold_frames(self.strength)
        cutoff = min_cutoff_hz(self.strength)
        self.filters = {m: OneEuro(cutoff, BETA, fps) for m in self.muscles}
        self.reset()

    @property
    def enabled(self) -> bool:
        return self.strength > 0.0

    def reset(self) -> None:
        self.current = -1
        self.candidate, self.run = -1, 0
        for f in self.filters.values():
            f.reset(0.0)

    def __call__(self, muscle: int, intensity: float) -> CrState:
        if not self.enabled:
            return CrState(muscle, intensity)
        muscle = muscle if muscle in self.filters else -1
        filtered = {m: f(intensity if m == muscle else 0.0) for m, f in self.filters.items()}
        if muscle == self.current:
            self.candidate, self.run = -1, 0
        else:
            self.run = self.run + 1 if muscle == self.candidate else 1
            self.candidate = muscle
            if self.run >= self.hold:
                self.current, self.candidate, self.run = muscle, -1, 0
        if self.current < 0:
            return CrState(-1, 0.0)
        return CrState(self.current, float(np.clip(filtered[self.current], 0.0, 1.0)))


def added_latency_frames(strength: float, fps: float = 30.0, step: float = 0.8) -> int:
    """Frames by which `strength` delays reaching half of a step onset (measured on the filter)."""
    smoother = CrSmoother((0,), strength, fps)
    for frame in range(int(fps * 10)):
        out = smoother(0, step)
        if out.muscle == 0 and out.intensity >= step / 2:
            return frame
    return int(fps * 10)


def added_latency_ms(strength: float, fps: float = 30.0) -> float:
    return 1000.0 * added_latency_frames(strength, fps) / fps


def state_switches_per_minute(muscles: np.ndarray, fps: float) -> float:
    """Flicker: changes of a CR's muscle (neutral included) per CR per minute, (frames, CRs)."""
    muscles = np.asarray(muscles)
    if len(muscles) < 2:
        return 0.0
    switches = int((muscles[1:] != muscles[:-1]).sum())
    minutes = len(muscles) / fps / 60.0
    return switches / max(muscles.shape[1], 1) / minutes
