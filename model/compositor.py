"""Flip-book compositing: a state vector picks one sample per CR, blended over the neutral drawing.

Everything that does not depend on the frame is precomputed when the compositor is built (or
rebuilt after the character changes): per sample, the blend weight a = feather(rect) * alpha,
as 255 * (1 - a) and the premultiplied colour a * rgba (uint8, in the CR rectangle;
model.imaging.premultiplied_layer), and a lookup table (region, muscle slot, level) -> sample
with the fallback already resolved (nearest filled level of the same muscle, then neutral).

A frame's work scales with what changed, not with the canvas: the compositor keeps the frame
it last produced and which sample each CR shows in it; a new state vector only redraws the
rectangles of the CRs whose sample changed (restored from the neutral drawing, then every
sample overlapping that rectangle blended again in region order, clipped to it), one multiply
and one add per sample in place (uint8). The result is identical to a full composite.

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

import numpy as np

from model.catalogue import N_MUSCLES, components
from model.character import Character, State, level_of
from model.errors import CharacterError
from model.imaging import blend_premultiplied, composite_over, premultiplied_layer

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
    opaque: bool          # the neutral drawing is opaque under the whole rect
    keep: np.ndarray      # uint8 (h, w, 4): 255 * (1 - weight), weight = feather * sample alpha
    premult: np.ndarray   # uint8 (h, w, 4): sample rgb * weight; alpha 255 - keep
    weight: np.ndarray    # float32 (h, w), for the pixels where the drawing is transparent
    colour: np.ndarray    # float32 (h, w, 3): the sample's colour in [0, 1], likewise
    soft: tuple[np.ndarray, np.ndarray] | None   # (rows, cols) in the rect where the neutral
                                                 # drawing's alpha < 255 (None: opaque)


@dataclass
class _Overlap:
    """Region `other`'s rectangle clipped to a changed region's rectangle: where to blend it
    (`dst`, canvas slices) and which part of its layers (`src`, layer slices)."""
    other: int
    dst: tuple[slice, slice]
    src: tuple[slice, slice]


class Compositor:
    """Composites state vectors with one character; rebuilds itself when the character is edited
    (its `revision` changes), so the GUI can paint a sample and see it on the next frame.

    `composite(state)` returns a new array each call (updated incrementally from the
    compositor's own frame, then copied). `composite(state, out)` with the array filled by the
    previous call updates it in place, redrawing only the CRs whose sample changed: the
    caller must give it back unmodified (any other array is filled in full)."""

    def __init__(self, character: Character, feather: int = DEFAULT_FEATHER):
        self.character = character
        self.feather = feather
        self._built_revision = None
        self._layer_cache: dict[tuple, tuple] = {}
        self.swaps: dict[str, str] = {}      # CR -> active swap set (set_swap)
        self._build()

    @property
    def size(self) -> tuple[int, int]:
        return self.character.size

    def _build(self) -> None:
        ch = self.character
        self._neutral = np.ascontiguousarray(ch.neutral)
        # Layers are prepared on first use (building a compositor for a big character costs
        # nothing until its states show: switching characters mid-performance does not stall
        # a frame); _specs holds what each one needs.
        self._layers: list[_Layer | None] = []
        self._specs: list[tuple] = []
        # Per region: its muscles and, per muscle slot, the layer of each level 0..L
        # (None = show neutral), fallback resolved. Plain Python lists: nine tiny lookups per
        # frame are faster than a dozen numpy calls on (9, 3) arrays.
        self._choices: list[tuple[tuple[int, ...], list[list[int | None]]]] = []
        # A rebuild after an edit recomputes only the layers whose sample array, rectangle or
        # neutral opacity changed (stored samples are replaced, never edited in place).
        self._cache, self._layer_cache = self._layer_cache, {}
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
                    state = (region.name, muscle, k)
                    layer_of_level[k] = self._add_layer(None, state, ch.samples[state],
                                                        (x, y, w, h), feather, opaque)
                table.append([None] + [layer_of_level.get(fallback_level(set(filled), level))
                                       for level in range(1, ch.levels + 1)])
            self._choices.append((region.muscles, table))
            self._combination_choices.append(
                self._combination_tables(region, (x, y, w, h), feather, opaque))
        self._build_swaps()
        del self._cache
        rects = [ch.rects[r.name] for r in ch.regions]
        self._overlaps = _overlaps(rects)
        self._rect_slices = [(slice(y, y + h), slice(x, x + w)) for x, y, w, h in rects]
        # Pixels an incremental redraw of each region touches (its rect restored, then every
        # overlapping rect's part blended) against a full frame (the copy of the whole drawing,
        # a memcpy, counted at a third of a blended pixel, then every rect).
        self._redraw_cost = [w * h + sum((o.dst[0].stop - o.dst[0].start)
                                         * (o.dst[1].stop - o.dst[1].start) for o in row)
                             for (x, y, w, h), row in zip(rects, self._overlaps)]
        self._rect_area = [w * h for x, y, w, h in rects]
        self._copy_cost = self._neutral.shape[0] * self._neutral.shape[1] // 3
        self._frame = self._neutral.copy()            # the internal frame, kept up to date
        self._target: np.ndarray | None = None        # the array last composited into
        self._shown: list[int | None] = []            # the layer each CR shows in _target
        self._built_revision = ch.revision

    def _add_layer(self, swap: str | None, state: State, sample: np.ndarray, rect, feather,
                   opaque: bool) -> int:
        """Register one sample's layer (prepared on first use, or reused from before the
        rebuild when its sample array, rectangle and opacity are unchanged); its index."""
        cache_key = (swap, state)
        key = (sample, tuple(rect), opaque)
        cached = self._cache.get(cache_key)
        layer = None
        if cached is not None and cached[0] is key[0] and cached[1:3] == key[1:]:
            layer = cached[3]
            self._layer_cache[cache_key] = cached
        self._layers.append(layer)
        self._specs.append((state, key, rect[0], rect[1], feather, opaque, cache_key))
        return len(self._layers) - 1

    def _combination_tables(self, region, rect, feather: np.ndarray, opaque: bool
                            ) -> list[tuple[tuple[int, ...], list[int | None]]]:
        """Per pseudo-muscle of the CR (most muscles first): its muscles and the layer of each
        level 0..L, fallback to its nearest filled level resolved; no entry without samples."""
        ch = self.character
        tables = []
        for combination in sorted(region.combinations, key=lambda c: -len(components(c))):
            filled = [k for k in range(1, ch.levels + 1)
                      if ch.has_sample(region.name, combination, k)]
            if not filled:
                continue
            layer_of_level = {}
            for k in filled:
                state = (region.name, combination, k)
                layer_of_level[k] = self._add_layer(None, state, ch.samples[state], rect,
                                                    feather, opaque)
            tables.append((components(combination), [None] + [
                layer_of_level[fallback_level(set(filled), level)]
                for level in range(1, ch.levels + 1)]))
        return tables

    def _build_swaps(self) -> None:
        """Per (swap set, region index): the region's table with the set's samples over the
        base ones, fallback resolved over both."""
        ch = self.character
        self._swap_choices: dict[tuple[str, int], list[list[int | None]]] = {}
        base_layers = {spec[0]: i for i, spec in enumerate(self._specs)}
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
                            layer_of_level[k] = self._add_layer(
                                swap.name, state, swap.samples[state], (x, y, w, h), feather, opaque)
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

    def _layer_at(self, i: int) -> _Layer:
        layer = self._layers[i]
        if layer is None:
            state, key, x, y, feather, opaque, cache_key = self._specs[i]
            layer = self._layers[i] = self._layer(state, key[0], x, y, feather, opaque)
            self._layer_cache[cache_key] = (*key, layer)
        return layer

    def _layer(self, state: State, sample: np.ndarray, x: int, y: int, feather: np.ndarray,
               opaque: bool) -> _Layer:
        weight = feather * (sample[:, :, 3].astype(np.float32) / 255.0)
        keep, premult = premultiplied_layer(sample, weight)
        h, w = sample.shape[:2]
        colour = sample[:, :, :3].astype(np.float32) / 255.0
        soft = None if opaque else np.nonzero(self._neutral[y:y + h, x:x + w, 3] < 255)
        return _Layer(state, slice(y, y + h), slice(x, x + w), opaque, keep, premult,
                      weight.astype(np.float32), colour, soft)

    def _layer_per_region(self, state: np.ndarray, swaps=None) -> list[int | None]:
        """Per CR the layer to show (None: neutral): its strongest muscle (the single-active-
        muscle assumption), at the level of its intensity, after fallback."""
        state = np.asarray(state, dtype=np.float32)
        if state.shape != (N_MUSCLES,):
            raise CharacterError(f"state vector must have shape ({N_MUSCLES},), got {state.shape}")
        if self.character.revision != self._built_revision:
            self._build()
        values = state.tolist()
        levels = self.character.levels
        chosen: list[int | None] = []
        for (muscles, table), combinations in zip(self._tables(swaps), self._combination_choices):
            best_slot, best = -1, 0.0
            for slot, m in enumerate(muscles):
                if values[m] > best:
                    best_slot, best = slot, values[m]
            layer = table[best_slot][level_of(best, levels)] if best_slot >= 0 else None
            if combinations and best_slot >= 0:
                layer = _combination_layer(combinations, values, levels, layer)
            chosen.append(layer)
        return chosen

    def _active_layers(self, state: np.ndarray, swaps=None) -> list[int]:
        """Layers to blend, in region order."""
        return [i for i in self._layer_per_region(state, swaps) if i is not None]

    def used_states(self, state: np.ndarray, swaps=None) -> list[State]:
        """The samples a state vector shows (after fallback), for the GUI's state display."""
        return [self._specs[i][0] for i in self._active_layers(state, swaps)]

    def composite(self, state: np.ndarray, out: np.ndarray | None = None,
                  swaps=None) -> np.ndarray:
        """RGBA uint8 (H, W, 4) of the character for one 16-muscle state vector (see the class
        docstring for `out`); `swaps` adds this frame's swap sets (see resolve_swaps) to those
        set with set_swap."""
        chosen = self._layer_per_region(state, swaps)
        target = self._frame if out is None else out
        if target is self._target and self._incremental_pays(chosen):
            self._update(target, chosen)
        else:
            self._full(target, chosen)
        self._target, self._shown = target, chosen
        return target.copy() if out is None else out

    def composite_full(self, state: np.ndarray, out: np.ndarray | None = None,
                       swaps=None) -> np.ndarray:
        """The same composite drawn from scratch (the reference the incremental path equals)."""
        chosen = self._layer_per_region(state, swaps)
        out = self._neutral.copy() if out is None else out
        if out is self._target:
            self._target = None
        self._full(out, chosen)
        return out

    def _incremental_pays(self, chosen: list[int | None]) -> bool:
        """Redrawing the changed CRs costs less than a whole frame (when most CRs change at
        once, their overlapping rects would be blended several times)."""
        changed = sum(cost for cost, now, before in zip(self._redraw_cost, chosen, self._shown)
                      if now != before)
        full = self._copy_cost + sum(a for a, i in zip(self._rect_area, chosen) if i is not None)
        return changed <= full

    def _full(self, out: np.ndarray, chosen: list[int | None]) -> None:
        np.copyto(out, self._neutral)
        for i in chosen:
            if i is not None:
                layer = self._layer_at(i)
                self._blend(out[layer.rows, layer.cols], layer, (slice(None), slice(None)))

    def _update(self, out: np.ndarray, chosen: list[int | None]) -> None:
        """Redraw the rectangle of each CR whose layer changed: the neutral drawing, then every
        chosen layer overlapping it in region order, clipped to it. Pixels of a rectangle are
        each recomputed completely, so overlapping rectangles stay exact."""
        neutral = self._neutral
        for region, (now, before) in enumerate(zip(chosen, self._shown)):
            if now == before:
                continue
            own = self._rect_slices[region]
            out[own] = neutral[own]
            for overlap in self._overlaps[region]:
                i = chosen[overlap.other]
                if i is not None:
                    self._blend(out[overlap.dst], self._layer_at(i), overlap.src)

    @staticmethod
    def _blend(dst: np.ndarray, layer: _Layer, src: tuple[slice, slice]) -> None:
        """Blend `layer`'s part `src` onto `dst`: the uint8 premultiplied form everywhere, then,
        on the pixels where the neutral drawing is not opaque (which stay so whatever is
        blended first: "over" an opaque pixel keeps it exactly opaque), the straight-alpha
        "over" from the values they had. Which form a pixel gets depends on the pixel only, so
        a clipped blend equals the whole one there."""
        if layer.opaque:
            blend_premultiplied(dst, layer.keep[src], layer.premult[src])
            return
        h, w = layer.keep.shape[:2]
        r0, r1, _ = src[0].indices(h)
        c0, c1, _ = src[1].indices(w)
        rows, cols = layer.soft
        inside = (rows >= r0) & (rows < r1) & (cols >= c0) & (cols < c1)
        rows, cols = rows[inside], cols[inside]
        before = dst[rows - r0, cols - c0]
        blend_premultiplied(dst, layer.keep[src], layer.premult[src])
        dst[rows - r0, cols - c0] = composite_over(before, layer.colour[rows, cols],
                                                   layer.weight[rows, cols])


def _overlaps(rects: list[tuple[int, int, int, int]]) -> list[list[_Overlap]]:
    """Per region, every region (itself included) whose rectangle meets its own, in region
    order, with the clipped slices."""
    table = []
    for x, y, w, h in rects:
        row = []
        for other, (ox, oy, ow, oh) in enumerate(rects):
            x0, y0 = max(x, ox), max(y, oy)
            x1, y1 = min(x + w, ox + ow), min(y + h, oy + oh)
            if x0 < x1 and y0 < y1:
                row.append(_Overlap(other, (slice(y0, y1), slice(x0, x1)),
                                    (slice(y0 - oy, y1 - oy), slice(x0 - ox, x1 - ox))))
        table.append(row)
    return table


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
