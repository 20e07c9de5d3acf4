"""The performance post-processing chain (issue 16): what happens to an analysed frame between
the Analyzer and the character, the OSC output and the exports. Qt-free.

Order, per frame (each step off by default):
  1. smoothing per CR (model.smoothing: one-euro on the intensity, hysteresis on the muscle);
  2. idle while tracking is lost, auto-blink (model.behaviours);
  3. triggers forcing a CR's state (model.behaviours.Triggers; the performer wins over all);
  4. response curves per muscle (model.response) on the intensities.
Confidence (issue 16 §7) is read from the raw result: each CR's distance to its nearest
signature relative to that CR's training spread (training_spread: the median distance of a
training signature to the nearest one of another calibration take).

Settings live in the project's "puppet" setting (one object, see DEFAULT_PUPPET and
check_puppet_settings); `PuppetChain.from_project(project, fps)` builds the chain.
"""
from __future__ import annotations

import copy
import math
from dataclasses import replace

import numpy as np

from model.analysis import FrameResult, RegionState, state_vector
from model.behaviours import (AutoBlink, AutoBlinkSettings, Idle, Trigger, Triggers,
                              swaps_for_keys)
from model.errors import CoartError
from model.head_motion import HeadMotion, HeadPose, check_head_settings
from model.response import ResponseCurves
from model.smoothing import CrSmoother

DEFAULT_PUPPET: dict = {
    "smoothing": {},         # {CR: strength 0..1}; absent = 0 (off)
    "curves": {},            # {muscle name: [[x, y], ...]}; absent = identity
    "auto_blink": {"enabled": False},
    "idle": {"enabled": False},
    "triggers": [],          # [Trigger.to_dict()]
    "head": {"enabled": False},   # head motion transfer (model.head_motion)
}


class PuppetSettingsError(CoartError):
    pass


def check_puppet_settings(value) -> dict:
    """The "puppet" setting with defaults filled in, validated (PuppetSettingsError naming the
    part)."""
    if not isinstance(value, dict):
        raise PuppetSettingsError("settings: puppet must be an object")
    unknown = set(value) - set(DEFAULT_PUPPET)
    if unknown:
        raise PuppetSettingsError(f"settings: puppet has unknown keys {sorted(unknown)}")
    out = {**copy.deepcopy(DEFAULT_PUPPET), **copy.deepcopy(value)}
    smoothing = out["smoothing"]
    if not (isinstance(smoothing, dict) and all(
            isinstance(k, str) and type(v) in (int, float) and 0 <= v <= 1
            for k, v in smoothing.items())):
        raise PuppetSettingsError("settings: puppet.smoothing must map CR names to 0..1")
    try:
        if not isinstance(out["curves"], dict):
            raise PuppetSettingsError("settings: puppet.curves must map muscles to points")
        ResponseCurves(out["curves"])
        AutoBlinkSettings.from_dict(out["auto_blink"])
        if not (isinstance(out["idle"], dict) and type(out["idle"].get("enabled", False)) is bool):
            raise PuppetSettingsError("settings: puppet.idle.enabled must be true or false")
        if not isinstance(out["triggers"], list):
            raise PuppetSettingsError("settings: puppet.triggers must be a list")
        keys = [Trigger.from_dict(t).key for t in out["triggers"]]
        check_head_settings(out["head"])
    except PuppetSettingsError:
        raise
    except CoartError as err:
        raise PuppetSettingsError(f"settings: puppet: {err}") from None
    if len(keys) != len(set(keys)):
        raise PuppetSettingsError("settings: puppet.triggers binds a key twice")
    return out


def training_spread(model) -> float:
    """How far a new recording typically lands from the training signatures: the median distance
    of each training signature to the nearest one of *another* calibration take (unit rows; the
    nearest of any other signature when there is one take only: consecutive frames of a take
    are near copies, which would make every live frame look far)."""
    s = np.asarray(model.signatures, np.float64)
    if len(s) < 2:
        return math.nan
    step = max(len(s) // 600, 1)                     # bounded cost on long calibrations
    sample = s[::step]
    takes = np.asarray(getattr(model, "take", np.zeros(len(s))))[::step]
    similarity = sample @ sample.T
    if len(np.unique(takes)) > 1:
        similarity[takes[:, None] == takes[None, :]] = -np.inf
    else:
        np.fill_diagonal(similarity, -np.inf)
    nearest = np.sqrt(np.maximum(2.0 - 2.0 * similarity.max(axis=1), 0.0))
    return float(np.median(nearest))


def confidence_of(distance: float, spread: float) -> float:
    """1 within the CR's training spread, falling as 1 / (1 + excess) beyond; 0 when lost."""
    if not math.isfinite(distance):
        return 0.0
    if not math.isfinite(spread) or spread <= 0:
        return 1.0
    return 1.0 / (1.0 + max(distance / spread - 1.0, 0.0))


class PuppetChain:
    def __init__(self, regions: list[tuple[str, tuple[int, ...]]], settings: dict | None = None,
                 fps: float = 30.0, spreads: dict[str, float] | None = None,
                 lost_hold_s: float = 0.5, led_reference: np.ndarray | None = None):
        settings = check_puppet_settings(settings or {})
        self.settings, self.fps = settings, float(fps)
        self.regions = [(name, tuple(muscles)) for name, muscles in regions]
        self.spreads = dict(spreads or {})
        self.smoothers = {name: CrSmoother(muscles, settings["smoothing"].get(name, 0.0), fps)
                          for name, muscles in self.regions}
        region_of_muscle = {m: name for name, muscles in self.regions for m in muscles}
        self.auto_blink = AutoBlink(AutoBlinkSettings.from_dict(settings["auto_blink"]),
                                    region_of_muscle, fps)
        self.idle = Idle(bool(settings["idle"].get("enabled", False)), region_of_muscle.get(1),
                         fps, int(round(lost_hold_s * fps)))
        self.triggers = Triggers([Trigger.from_dict(t) for t in settings["triggers"]])
        self.curves = ResponseCurves(settings["curves"])
        self.head = HeadMotion(settings["head"], led_reference)

    @classmethod
    def from_project(cls, project, fps: float = 30.0, settings: dict | None = None) -> PuppetChain:
        """The project's chain; `settings` replaces its "puppet" setting (a page's live edit)."""
        regions = [(r.name, tuple(r.muscles)) for r in project.template.regions]
        spreads = {name: training_spread(m) for name, m in project.models.items()}
        hold = project.settings.get("lost_hold_s", 0.5)
        if settings is None:
            settings = project.settings.get("puppet", {})
        return cls(regions, settings, fps, spreads,
                   hold if type(hold) in (int, float) else 0.5, project.led_reference)

    def reset(self) -> None:
        for s in self.smoothers.values():
            s.reset()
        self.auto_blink.reset()
        self.idle.reset()
        self.triggers.reset()
        self.head.reset()

    def swaps(self) -> list[tuple[str, str]]:
        """The swap sets the triggers show now, for Compositor.composite(swaps=): a swap
        changes which samples are shown, not the state, so it travels beside the result."""
        return self.triggers.swaps()

    def head_pose(self, result: FrameResult) -> HeadPose:
        """The character's head motion for this frame (neutral unless enabled)."""
        return self.head(result.points)

    def confidence(self, result: FrameResult) -> dict[str, float]:
        if result.led_status == "lost":
            return {name: 0.0 for name, _ in self.regions}
        return {name: confidence_of(result.regions[name].distance, self.spreads.get(name, math.nan))
                if name in result.regions else 0.0 for name, _ in self.regions}

    def process(self, result: FrameResult) -> FrameResult:
        """A new FrameResult (the input is untouched) after every step."""
        states = {}
        for name, _ in self.regions:
            s = result.regions.get(name)
            if s is None:
                continue
            out = self.smoothers[name](s.muscle, s.intensity)
            states[name] = (out.muscle, out.intensity)
        states = self.idle(states, result.led_status == "lost")
        states = self.auto_blink(states)
        states = self.triggers.apply(states)
        regions = {}
        for name, (muscle, intensity) in states.items():
            distance = result.regions[name].distance
            analysed = result.regions[name]   # a combination stays one while its muscle does
            regions[name] = RegionState(muscle, float(intensity) if muscle >= 0 else 0.0, distance,
                                        analysed.combination if muscle == analysed.muscle >= 0 else -1)
        state = state_vector(regions.values())
        if self.curves:
            state = self.curves.apply(state)
            regions = {n: RegionState(s.muscle, float(state[s.muscle]) if s.muscle >= 0 else 0.0,
                                      s.distance, s.combination) for n, s in regions.items()}
        return replace(result, state=state, regions=regions)

    def process_all(self, results):
        for r in results:
            yield self.process(r)

    def process_state(self, state: np.ndarray) -> np.ndarray:
        """For a states CSV (no distances): the chain on the vector, each CR's largest muscle."""
        regions = {}
        for name, muscles in self.regions:
            values = [float(state[m]) for m in muscles]
            best = int(np.argmax(values))
            regions[name] = (RegionState(muscles[best], values[best], math.nan)
                             if values[best] > 0 else RegionState(-1, 0.0, math.nan))
        fake = FrameResult(0, np.asarray(state, np.float32), "tracked", regions)
        return self.process(fake).state


def take_swaps(take, settings: dict | None) -> list[list[tuple[str, str]]] | None:
    """Per frame of a recorded take, the swap sets its recorded trigger keys showed under the
    "puppet" setting `settings` (None when no binding swaps or the take has no trigger record):
    for rendering or replaying a take exactly as performed."""
    bindings = [Trigger.from_dict(t) for t in check_puppet_settings(settings or {})["triggers"]]
    if take.triggers is None or not any(t.swap is not None for t in bindings):
        return None
    return [swaps_for_keys(bindings, take.triggers_at(i)) for i in range(len(take))]
