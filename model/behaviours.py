"""Behaviours around the tracking (issue 16 §1, §2): keyboard triggers that force a CR's state,
auto-blink when the actor's own blink has not been seen for a while, and a subtle idle while
tracking is lost. Qt-free and deterministic (the blink timing comes from a seeded generator),
so a take replays identically.

All work on per-CR states {CR: (muscle, intensity)} and return new ones; model.puppet chains
them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from model.catalogue import MUSCLES, muscle_by_name
from model.errors import CoartError

PALPEBRAL = (6, 7)                   # palpebral_left / right: the blink muscles
IDLE_MUSCLE = 1                      # frontalis_medial: a slow, faint brow breathing
IDLE_PERIOD_S = 4.0
IDLE_DEPTH = 0.12
BLINK_DURATION_S = 0.2
TRIGGER_MODES = ("hold", "latch")


class BehaviourError(CoartError):
    pass


@dataclass(frozen=True)
class Trigger:
    key: str              # a key name as Qt spells it ("1", "B", "F5") or "midi:<note>"
    region: str           # the CR it forces
    muscle: int           # -1 forces neutral
    intensity: float
    mode: str = "hold"    # hold: while the key is down; latch: toggled by each press
    # A swap trigger: instead of forcing a state it shows the character's swap set `swap` on
    # `region` ("" = every CR the set covers); the state is left alone.
    swap: str | None = None

    def to_dict(self) -> dict:
        d = {"key": self.key, "region": self.region,
             "muscle": "neutral" if self.muscle < 0 else MUSCLES[self.muscle].name,
             "intensity": self.intensity, "mode": self.mode}
        if self.swap is not None:
            d["swap"] = self.swap
        return d

    @classmethod
    def from_dict(cls, d) -> Trigger:
        if not isinstance(d, dict):
            raise BehaviourError("trigger: must be an object with key, region, muscle")
        key, region, muscle = d.get("key"), d.get("region"), d.get("muscle", "neutral")
        if not isinstance(key, str) or not key or not isinstance(region, str):
            raise BehaviourError(f"trigger {d.get('key')!r}: needs a key and a region")
        try:
            m = -1 if muscle == "neutral" else muscle_by_name(str(muscle)).id
        except KeyError:
            raise BehaviourError(f"trigger {key!r}: {muscle!r} is not a muscle") from None
        intensity = d.get("intensity", 1.0)
        if type(intensity) not in (int, float) or not 0 <= intensity <= 1:
            raise BehaviourError(f"trigger {key!r}: intensity must be 0..1")
        mode = d.get("mode", "hold")
        if mode not in TRIGGER_MODES:
            raise BehaviourError(f"trigger {key!r}: mode must be hold or latch")
        swap = d.get("swap")
        if swap is not None:
            from model.names import name_problem
            problem = name_problem("swap set", swap)
            if problem is not None:
                raise BehaviourError(f"trigger {key!r}: {problem}")
        # Qt names letter keys in capitals ("B"): a binding typed "b" means the same key
        return cls(key.upper(), region, m, float(intensity) if m >= 0 else 0.0, mode, swap)


def midi_status() -> str:
    """One line on MIDI triggers: the input ports found, or why there are none."""
    try:
        import mido
        names = mido.get_input_names()
    except ImportError:
        return "MIDI: not available (install mido and python-rtmidi for MIDI triggers)"
    except Exception as err:          # the backend (rtmidi) missing or failing
        return f"MIDI: no backend ({err})"
    return f"MIDI: {', '.join(names)}" if names else "MIDI: no input device found"


class Triggers:
    """The bindings and which of them are on. press/release come from the GUI (or a take's
    recorded events); `apply` forces the on ones' CRs."""

    def __init__(self, bindings: list[Trigger] = ()):
        self.bindings = list(bindings)
        self.on: set[int] = set()          # indices into bindings

    def reset(self) -> None:
        self.on.clear()

    def press(self, key: str) -> bool:
        """True when some binding uses the key."""
        hit = False
        for i, t in enumerate(self.bindings):
            if t.key == key:
                hit = True
                if t.mode == "latch" and i in self.on:
                    self.on.discard(i)
                else:
                    self.on.add(i)
        return hit

    def release(self, key: str) -> None:
        for i, t in enumerate(self.bindings):
            if t.key == key and t.mode == "hold":
                self.on.discard(i)

    def active(self) -> list[Trigger]:
        return [self.bindings[i] for i in sorted(self.on)]

    def swaps(self) -> list[tuple[str, str]]:
        """(CR or "", swap set) of the swap triggers on, in binding order (later ones win),
        for model.compositor.Compositor.composite(swaps=)."""
        return swaps_of(self.active())

    def apply(self, states: dict[str, tuple[int, float]]) -> dict[str, tuple[int, float]]:
        if not self.on:
            return states
        out = dict(states)
        for t in self.active():
            if t.swap is not None:
                continue
            if t.region in out:
                out[t.region] = (t.muscle, t.intensity)
        return out


def swaps_of(triggers) -> list[tuple[str, str]]:
    return [(t.region, t.swap) for t in triggers if t.swap is not None]


def swaps_for_keys(bindings: list[Trigger], keys) -> list[tuple[str, str]]:
    """The swap sets shown when the trigger keys `keys` are on (a take's record of a frame,
    Take.triggers_at): a swap is not in the recorded states, so a replay or a render of the
    take finds it again from the keys and the bindings (one binding per key)."""
    keys = set(keys)
    return swaps_of(t for t in bindings if t.key in keys)


@dataclass
class AutoBlinkSettings:
    enabled: bool = False
    per_minute: float = 15.0      # mean rate of the automatic blinks
    randomness: float = 0.5       # each interval varies by up to ± this share
    after_s: float = 4.0          # ... once the actor's own blink has not been seen this long
    seed: int = 0

    @classmethod
    def from_dict(cls, d) -> AutoBlinkSettings:
        if not isinstance(d, dict):
            raise BehaviourError("auto_blink: must be an object")
        s = cls(**{k: d[k] for k in ("enabled", "per_minute", "randomness", "after_s", "seed")
                   if k in d})
        if type(s.enabled) is not bool:
            raise BehaviourError("auto_blink: enabled must be true or false")
        for name, low, high in (("per_minute", 0.5, 120), ("randomness", 0, 1), ("after_s", 0, 600)):
            v = getattr(s, name)
            if type(v) not in (int, float) or not low <= v <= high:
                raise BehaviourError(f"auto_blink: {name} must be a number {low}..{high}")
        if type(s.seed) is not int:
            raise BehaviourError("auto_blink: seed must be an integer")
        return s


class AutoBlink:
    """Blinks (both palpebral muscles, a 0→1→0 triangle over BLINK_DURATION_S) at a random
    rate once the actor's own blink has not been seen for `after_s`; off unless enabled."""

    def __init__(self, settings: AutoBlinkSettings, region_of_muscle: dict[int, str], fps: float):
        self.settings, self.fps = settings, fps
        self.regions = {m: region_of_muscle[m] for m in PALPEBRAL if m in region_of_muscle}
        self.duration = max(int(round(BLINK_DURATION_S * fps)) | 1, 3)   # odd: peaks at 1
        self.reset()

    def reset(self) -> None:
        self.rng = np.random.default_rng(self.settings.seed)
        self.frames_since_own = 0
        self.blink_frame = -1                 # frame within the running blink, -1 = none
        self.next_in = self._interval()

    def _interval(self) -> int:
        s = self.settings
        jitter = 1.0 + s.randomness * float(self.rng.uniform(-1.0, 1.0))
        return max(int(round(60.0 / s.per_minute * jitter * self.fps)), self.duration + 1)

    def __call__(self, states: dict[str, tuple[int, float]]) -> dict[str, tuple[int, float]]:
        if not self.settings.enabled or not self.regions:
            return states
        own = any(states.get(r, (-1, 0))[0] == m for m, r in self.regions.items())
        self.frames_since_own = 0 if own else self.frames_since_own + 1
        if own:
            self.blink_frame = -1
            return states
        if self.blink_frame < 0:
            if self.frames_since_own < self.settings.after_s * self.fps:
                return states
            self.next_in -= 1
            if self.next_in > 0:
                return states
            self.blink_frame, self.next_in = 0, self._interval()
        half = (self.duration - 1) / 2.0
        level = 1.0 - abs(self.blink_frame - half) / half
        self.blink_frame = self.blink_frame + 1 if self.blink_frame + 1 < self.duration else -1
        out = dict(states)
        for m, r in self.regions.items():
            if level > 0:
                out[r] = (m, float(level))
        return out


@dataclass
class Idle:
    """While tracking has been lost longer than the hold time: a faint, slow brow breathing
    instead of a frozen face; off unless enabled."""

    enabled: bool = False
    region: str | None = None
    fps: float = 30.0
    hold_frames: int = 15
    lost_run: int = field(default=0, init=False)

    def reset(self) -> None:
        self.lost_run = 0

    def __call__(self, states: dict[str, tuple[int, float]], lost: bool) -> dict[str, tuple[int, float]]:
        self.lost_run = self.lost_run + 1 if lost else 0
        if not (self.enabled and self.region and self.lost_run > self.hold_frames):
            return states
        t = (self.lost_run - self.hold_frames) / self.fps
        level = IDLE_DEPTH * 0.5 * (1.0 - math.cos(2.0 * math.pi * t / IDLE_PERIOD_S))
        out = dict(states)
        if states.get(self.region, (-1, 0.0))[0] < 0 and level > 0.005:
            out[self.region] = (IDLE_MUSCLE, float(level))
        return out
