"""Flip-book compositing: a state vector picks one sample per CR, blended over the neutral drawing.

Everything that does not depend on the frame is precomputed when the compositor is built (or
rebuilt after the character changes): per sample, the blend weight a = feather(rect) * alpha,
as 255 * (1 - a) and the premultiplied colour a * rgba (uint8, in the CR rectangle), and a lookup table
(region, muscle slot, level) -> sample with the fallback already resolved (nearest filled level
of the same muscle, then neutral). A frame is then one copy of the neutral drawing and, for each
non-neutral CR, one multiply and one add on its rectangle, in place (uint8).

Swap sets (model.character.SwapSet): each CR may have an active swap set (`set_swap`, or
`swaps=` per frame); its table is built the same way over the set's samples with the base
samples under them (a state the set does not fill shows the base one).
Pseudo-muscles (issue 16 §6): a CR whose muscles of one of its combinations are all on shows the
combination's sample (its nearest filled level); a combination without any sample falls back
to the stronger single muscle's sample, as without pseudo-muscles.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from model.catalogue import N_MUSCLES, components
from model.character import Character, State, level_of
from model.errors import CharacterError

DEFAULT_FEATHER = 10


def feather_of(project) -> int:
    """The project's one feather width (setting "feather_width", px), DEFAULT_FEATHER without
    a project: every composite of a project (render, Perform) uses it."""
    if project is None:
        return DEFAULT_FEATHER
    return int(round(project.settings.get("feather_width", DEFAULT_FEATHER)))


def rect_feather(width: int, height: int, border: int = DEFAULT_FEATHER) -> np.ndarray:
    """float32 (height, width): 1.0 inside, falling linearly to 0 at the outermost pixels over
    `border` pixels (a pixel d pixels in from the edge gets min(d / border, 1))."""
    if border <= 0:
        return np.ones((height, width), np.float32)
    x = np.arange(width, dtype=np.float32)
    y = np.arange(height, dtype=np.float32)
    dx = np.minimum(x, width - 1 - x)
    dy = np.minimum(y, height - 1 - y)
    d = np.minimum(dy[:, None], dx[None, :])
    return np.clip(d / border, 0.0, 1.0).astype(np.float32)


def fallback_level(filled: set[int], level: int) -> int | None:
    """The filled level nearest `level` (ties go to the lower one), or None when none is."""
    if not filled:
        return None
    return min(filled, key=lambda k: (abs(k - level), k))


@dataclass
class _Layer:
    """One sample ready to blend in place: dst = dst * keep / 255 + premult (saturating uint8).
    keep + premult's alpha is exactly 255, so an opaque drawing stays exactly opaque."""
    state: State
    rows: slice
    cols: slice
    opaque: bool          # the neutral drawing is opaque under the rect: the uint8 fast path
    keep: np.ndarray      # uint8 (h, w, 4): 255 * (1 - weight), weight = feather * sample alpha
    premult: np.ndarray   # uint8 (h, w, 4): sample rgb * weight; alpha 255 - keep
    weight: np.ndarray    # float32 (h, w, 1), for drawings with transparent parts
    source: np.ndarray    # uint8 (h, w, 4): the sample itself, likewise


class Compositor:
    """Composites state vectors with one character; rebuilds itself when the character is edited
    (its `revision` changes), so the GUI can paint a sample and see it on the next frame."""

    def __init__(self, character: Character, feather: int = DEFAULT_FEATHER):
        self.character = character
        self.feather = feather
        self._built_revision = None
        self.swaps: dict[str, str] = {}      # CR -> active swap set (set_swap)
        self._build()

    @property
    def size(self) -> tuple[int, int]:
        return self.character.size

    def _build(self) -> None:
        ch = self.character
        self._neutral = np.ascontiguousarray(ch.neutral)
        self._layers: list[_Layer] = []
        # Per region: its muscles and, per muscle slot, the layer of each level 0..L
        # (None = show neutral), fallback resolved. Plain Python lists: nine tiny lookups per
        # frame are faster than a dozen numpy calls on (9, 3) arrays.
        self._choices: list[tuple[tuple[int, ...], list[list[int | None]]]] = []
        self._combination_choices: list[list[tuple[tuple[int, ...], list[int | None]]]] = []
        for region in ch.regions:
            x, y, w, h = ch.rects[region.name]
            feather = rect_feather(w, h, self.feather)
            opaque = bool((self._neutral[y:y + h, x:x + w, 3] == 255).all())
            table = []
            for muscle in region.muscles:
                filled = [k for k in range(1, ch.levels + 1) if ch.has_sample(region.name, muscle, k)]
                layer_of_level = {}
                for k in filled:
                    layer_of_level[k] = len(self._layers)
                    self._layers.append(self._layer((region.name, muscle, k), x, y, feather, opaque))
                table.append([None] + [layer_of_level.get(fallback_level(set(filled), level))
                                       for level in range(1, ch.levels + 1)])
            self._choices.append((region.muscles, table))
            self._combination_choices.append(self._combination_tables(region, x, y, feather, opaque))
        self._build_swaps()
        self._built_revision = ch.revision

    def _build_swaps(self) -> None:
        """Per (swap set, region index): the region's table with the set's samples over the
        base ones, fallback resolved over both."""
        ch = self.character
        self._swap_choices: dict[tuple[str, int], list[list[int | None]]] = {}
        base_layers = {layer.state: i for i, layer in enumerate(self._layers)}
        for swap in getattr(ch, "swap_sets", {}).values():
            for index, region in enumerate(ch.regions):
                if region.name not in swap.regions:
                    continue
                x, y, w, h = ch.rects[region.name]
                feather = rect_feather(w, h, self.feather)
                opaque = bool((self._neutral[y:y + h, x:x + w, 3] == 255).all())
                table = []
                for muscle in region.muscles:
                    layer_of_level = {}
                    for k in range(1, ch.levels + 1):
                        state = (region.name, muscle, k)
                        if state in swap.samples:
                            layer_of_level[k] = len(self._layers)
                            self._layers.append(self._layer(state, x, y, feather, opaque,
                                                            swap.samples[state]))
                        elif state in base_layers:
                            layer_of_level[k] = base_layers[state]
                    filled = set(layer_of_level)
                    table.append([None] + [layer_of_level.get(fallback_level(filled, level))
                                           for level in range(1, ch.levels + 1)])
                self._swap_choices[(swap.name, index)] = table

    def set_swap(self, region: str, name: str | None) -> None:
        """Show CR `region` with swap set `name` (None: the base samples) from the next frame.
        A set the character lacks, or one not covering the CR, shows the base samples."""
        self.character.region(region)
        if name is None:
            self.swaps.pop(region, None)
        else:
            self.swaps[region] = name

    def resolve_swaps(self, swaps=None) -> dict[str, str]:
        """CR -> swap set for one frame: `set_swap`'s choices updated by `swaps` (a mapping or
        (CR, set) pairs; CR "" = every CR the set covers, e.g. from a swap trigger)."""
        out = dict(self.swaps)
        pairs = swaps.items() if isinstance(swaps, dict) else (swaps or ())
        sets = getattr(self.character, "swap_sets", {})
        for region, name in pairs:
            if name not in sets:
                continue
            for covered in sets[name].regions:
                if region in ("", covered):
                    out[covered] = name
        return out

    def _tables(self, swaps) -> list:
        active = self.resolve_swaps(swaps)
        if not active:
            return self._choices
        tables = []
        for index, (muscles, table) in enumerate(self._choices):
            name = active.get(self.character.regions[index].name)
            tables.append((muscles, self._swap_choices.get((name, index), table)))
        return tables

    def _combination_tables(self, region, x: int, y: int, feather: np.ndarray, opaque: bool
                            ) -> list[tuple[tuple[int, ...], list[int | None]]]:
        """Per pseudo-muscle of the CR (most muscles first): its muscles and the layer of each
        level 0..L, fallback to its nearest filled level resolved; no entry without samples."""
        tables = []
        for combination in sorted(region.combinations, key=lambda c: -len(components(c))):
            filled = [k for k in range(1, self.character.levels + 1)
                      if self.character.has_sample(region.name, combination, k)]
            if not filled:
                continue
            layer_of_level = {}
            for k in filled:
                layer_of_level[k] = len(self._layers)
                self._layers.append(self._layer((region.name, combination, k), x, y, feather, opaque))
            tables.append((components(combination), [None] + [
                layer_of_level[fallback_level(set(filled), level)]
                for level in range(1, self.character.levels + 1)]))
        return tables

    def _layer(self, state: State, x: int, y: int, feather: np.ndarray, opaque: bool,
               sample: np.ndarray | None = None) -> _Layer:
        if sample is None:
            sample = self.character.samples[state]
        weight = (feather * (sample[:, :, 3].astype(np.float32) / 255.0))[:, :, None]
        keep = np.repeat(np.rint(255.0 * (1.0 - weight)).astype(np.uint8), 4, axis=2)
        premult = np.rint(sample * weight).astype(np.uint8)
        premult[:, :, 3] = 255 - keep[:, :, 3]
        h, w = sample.shape[:2]
        return _Layer(state, slice(y, y + h), slice(x, x + w), opaque, keep, premult,
                      weight.astype(np.float32), sample)

    def _active_layers(self, state: np.ndarray, swaps=None) -> list[int]:
        """Layers to blend, in region order: per CR its strongest muscle (the single-active-
        muscle assumption), at the level of its intensity, after fallback."""
        state = np.asarray(state, dtype=np.float32)
        if state.shape != (N_MUSCLES,):
            raise CharacterError(f"state vector must have shape ({N_MUSCLES},), got {state.shape}")
        if self.character.revision != self._built_revision:
            self._build()
        values = state.tolist()
        levels = self.character.levels
        active = []
        for (muscles, table), combinations in zip(self._tables(swaps), self._combination_choices):
            best_slot, best = -1, 0.0
            for slot, m in enumerate(muscles):
                if values[m] > best:
                    best_slot, best = slot, values[m]
            if best_slot >= 0:
                layer = table[best_slot][level_of(best, levels)]
                if combinations:
                    layer = _combination_layer(combinations, values, levels, layer)
                if layer is not None:
                    active.append(layer)
        return active

    def used_states(self, state: np.ndarray, swaps=None) -> list[State]:
        """The samples a state vector shows (after fallback), for the GUI's state display."""
        return [self._layers[i].state for i in self._active_layers(state, swaps)]

    def composite(self, state: np.ndarray, out: np.ndarray | None = None,
                  swaps=None) -> np.ndarray:
        """RGBA uint8 (H, W, 4) of the character for one 16-muscle state vector; `swaps` adds
        this frame's swap sets (see resolve_swaps) to those set with set_swap."""
        layers = self._active_layers(state, swaps)
        if out is None:
            out = self._neutral.copy()
        else:
            np.copyto(out, self._neutral)
        for i in layers:
            self._blend(out, self._layers[i])
        return out

    def _blend(self, out: np.ndarray, layer: _Layer) -> None:
        dst = out[layer.rows, layer.cols]
        if layer.opaque:
            cv2.multiply(dst, layer.keep, dst=dst, scale=1.0 / 255.0)
            cv2.add(dst, layer.premult, dst=dst)
            return
        # Straight-alpha "over" onto a drawing with transparent parts.
        d = dst.astype(np.float32)
        w = layer.weight
        dst_keep = d[:, :, 3:4] / 255.0 * (1.0 - w)
        out_a = w + dst_keep
        rgb = layer.source[:, :, :3] * w + d[:, :, :3] * dst_keep
        rgb = np.divide(rgb, out_a, out=np.zeros_like(rgb), where=out_a > 0)
        dst[:, :, :3] = np.clip(rgb + 0.5, 0, 255)
        dst[:, :, 3:4] = np.clip(out_a * 255.0 + 0.5, 0, 255)


def _combination_layer(combinations: list, values: list[float], levels: int,
                       single: int | None) -> int | None:
    """The sample of the first pseudo-muscle whose muscles are all on (a combination state: the
    analysis drives them together), at the level of its strongest; `single` (the stronger single
    muscle's sample) when none is."""
    for muscles, table in combinations:
        if all(values[m] > 0 for m in muscles):
            return table[level_of(max(values[m] for m in muscles), levels)]
    return single


def synthetic_character(template, size: tuple[int, int] = (320, 240), seed: int = 0) -> Character:
    """A character with every state filled by random opaque samples, rects = the template's
    bounding boxes scaled to `size`: the worst case for benchmarks."""
    rng = np.random.default_rng(seed)
    w, h = size
    neutral = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    ch = Character.new("synthetic", template, neutral)
    for region, muscle, level in ch.states():
        _, _, rw, rh = ch.rects[region]
        ch.set_sample(region, muscle, level, rng.integers(0, 256, (rh, rw, 4), dtype=np.uint8))
    return ch


def bench_composite(n_frames: int = 400, character: Character | None = None, seed: int = 0) -> float:
    """Median milliseconds per composited frame with every CR active (default: a synthetic
    320x240 character on the default template)."""
    if character is None:
        from model.regions import load_default_template
        character = synthetic_character(load_default_template(), seed=seed)
    comp = Compositor(character)
    rng = np.random.default_rng(seed)
    states = np.zeros((n_frames, N_MUSCLES), np.float32)
    for r in character.regions:
        pick = rng.choice(np.asarray(r.muscles), size=n_frames)
        states[np.arange(n_frames), pick] = rng.uniform(0.05, 1.0, n_frames)
    out = comp.composite(states[0])
    times = np.empty(n_frames)
    for i, s in enumerate(states):
        t0 = time.perf_counter()
        comp.composite(s, out=out)
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1000.0)
