"""Qt-free helpers of character editing (the Character page): placing an imported image in a
CR's rectangle, a state's preview, the neighbouring level's sample (onion skin) and the actor's
pose-normalised training frame for a state (registered through model.registration, so the
technician's hand seeds count).
"""
from __future__ import annotations

import cv2
import numpy as np

from model.catalogue import N_MUSCLES, components
from model.character import Character, State, level_centre, to_rgba
from model.compositor import Compositor
from model.imaging import over_colour, premultiply, unpremultiply
from model.populate import plan_samples
from model.registration import registrar_for
from model.warp import PoseNormaliser


def place_image(image: np.ndarray, width: int, height: int, scale: float = 1.0,
                offset: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """`image` (any uint8 gray/RGB/RGBA) fitted into a width x height RGBA sample, aspect kept,
    times `scale`, centred and moved by `offset` pixels; outside it is transparent. Colours are
    resampled premultiplied so edges do not darken."""
    rgba = to_rgba(image, "imported image")
    h, w = rgba.shape[:2]
    fit = min(width / w, height / h) * scale
    # Pixel centres sit at +0.5: the half-pixel term keeps the scaled picture centred.
    dx = (width - w * fit) / 2 + offset[0] + 0.5 * (fit - 1)
    dy = (height - h * fit) / 2 + offset[1] + 0.5 * (fit - 1)
    matrix = np.array([[fit, 0, dx], [0, fit, dy]], np.float32)
    warped = cv2.warpAffine(premultiply(rgba), matrix, (width, height), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
    return unpremultiply(warped)


def sample_for_import(character: Character, state: State, image: np.ndarray, scale: float,
                      offset: tuple[float, float]) -> np.ndarray:
    """An imported image as the state's sample: a picture the size of the whole drawing is cut
    to the CR's rectangle (the character format's convention), anything else is placed."""
    x, y, w, h = character.rects[state[0]]
    if image.shape[:2] == character.neutral.shape[:2]:
        return to_rgba(image, "imported image")[y:y + h, x:x + w].copy()
    return place_image(image, w, h, scale, offset)


def state_preview(character: Character, state: State) -> np.ndarray:
    """The character composited with the state's muscle at its level's centre intensity. Only
    that muscle's samples are built into the compositor: it is rebuilt after every stroke."""
    region, muscle, level = state
    samples = {s: img for s, img in character.samples.items() if s[:2] == (region, muscle)}
    one_muscle = Character(character.name, character.regions, character.neutral,
                           character.rects, character.levels, samples)
    vector = np.zeros(16, np.float32)
    vector[list(components(muscle))] = level_centre(level, character.levels)  # a pseudo: all
    return Compositor(one_muscle).composite(vector)


def combination_vector(pins: dict[str, tuple[int, float]],
                       selected: tuple[State, float] | None = None) -> np.ndarray:
    """The 16-muscle state vector of a combination of CR states: `pins` maps a region to
    (muscle, intensity); `selected` (state, intensity) replaces its region's pin (one muscle
    per CR, as the compositor plays it)."""
    chosen = dict(pins)
    if selected is not None:
        (region, muscle, _level), intensity = selected
        chosen[region] = (muscle, intensity)
    vector = np.zeros(N_MUSCLES, np.float32)
    for muscle, intensity in chosen.values():
        for m in components(muscle):          # a pseudo-muscle drives all of its muscles
            vector[m] = max(vector[m], float(np.clip(intensity, 0.0, 1.0)))
    return vector


def neighbour_level(character: Character, state: State) -> np.ndarray | None:
    """The sample of the level below (else above) the state's, if painted."""
    region, muscle, level = state
    for other in (level - 1, level + 1):
        sample = character.samples.get((region, muscle, other))
        if sample is not None:
            return sample
    return None


def actor_training_frame(project, levels: int, state: State) -> np.ndarray | None:
    """The actor's pose-normalised training frame for a state, cut to the CR's box in the
    template frame (what populate would use), or None without labels or usable frames. Slow
    (seeks the calibration video): run it in a worker."""
    if project.labels is None or project.led_reference is None:
        return None
    region = project.template.region(state[0])
    registrar = registrar_for(project)   # a seeded frame is registered from the clicks
    source = project.training_source()
    try:
        plan = plan_samples(project, len(source), levels)
        normaliser = PoseNormaliser(project.led_reference, tuple(project.template.frame_size))
        for index in plan.get(state, []):
            img = source.read(index)
            registrar.reset()   # single frames, not a sequence
            leds = registrar.update(img, index).points
            if leds is not None:
                x0, y0, x1, y1 = region.bbox(tuple(project.template.frame_size))
                return np.clip(np.rint(normaliser.warp(img, leds)[y0:y1, x0:x1]), 0, 255) \
                    .astype(np.uint8)
    finally:
        source.close()
    return None


# -- the brush engine's stroke maths (the paint canvas draws with them) ----------------------

MIN_PRESSURE_SIZE = 0.1      # a dab at zero pressure keeps this fraction of the brush size


class PointerSmoother:
    """Exponential ("lazy mouse") smoothing of a stroke's pointer: each event moves the brush
    the fraction 1 - `smoothing` of the way from where it is to the pointer (0 = no smoothing),
    so the tremble of a hand or a mouse is filtered out of the line. `finish` jumps to the last
    pointer position so a stroke ends where the pen was lifted."""

    def __init__(self, point, pressure: float = 1.0, smoothing: float = 0.0):
        self.smoothing = float(np.clip(smoothing, 0.0, 0.95))
        self.point = np.asarray(point, np.float64).copy()
        self.pressure = float(pressure)

    def follow(self, point, pressure: float = 1.0) -> tuple[np.ndarray, float]:
        follow = 1.0 - self.smoothing
        self.point = self.point + follow * (np.asarray(point, np.float64) - self.point)
        self.pressure = self.pressure + follow * (float(pressure) - self.pressure)
        return self.point.copy(), self.pressure


def dab_shape(size: float, pressure: float, size_follows: bool,
              opacity_follows: bool) -> tuple[float, float]:
    """(diameter, strength) of one dab at a pen `pressure` in [0, 1]: the size and/or the
    dab's strength (a factor of the brush opacity) follow the pressure; a mouse gives 1.0."""
    pressure = float(np.clip(pressure, 0.0, 1.0))
    diameter = size * (MIN_PRESSURE_SIZE + (1.0 - MIN_PRESSURE_SIZE) * pressure) if size_follows \
        else size
    return max(diameter, 0.5), (pressure if opacity_follows else 1.0)


def state_sheet(character: Character, margin: float = 0.15, gap: int = 6) -> np.ndarray:
    """RGB uint8 contact sheet of every state at the drawing's own resolution: one row per
    (region, muscle), one column per level, each tile the composite at the level's centre cut
    to the CR's rectangle plus `margin` of it on each side, labelled; empty states are gray
    (they play their fallback). For reviewing a character's states side by side."""
    from model.catalogue import MUSCLES
    from model.render import BACKGROUND
    compositor = Compositor(character)
    H, W = character.neutral.shape[:2]
    rows = []
    for region in character.regions:
        x, y, w, h = character.rects[region.name]
        mx, my = round(w * margin), round(h * margin)
        x0, y0, x1, y1 = max(0, x - mx), max(0, y - my), min(W, x + w + mx), min(H, y + h + my)
        for muscle in region.muscles:
            tiles = []
            for level in range(1, character.levels + 1):
                vector = np.zeros(N_MUSCLES, np.float32)
                vector[muscle] = level_centre(level, character.levels)
                tile = over_colour(compositor.composite(vector)[y0:y1, x0:x1], BACKGROUND).copy()
                if (region.name, muscle, level) not in character.samples:
                    tile = (tile * 0.5 + 96).astype(np.uint8)
                label = f"{region.name} {MUSCLES[muscle].name} {level}"
                tile[:22] = (tile[:22] * 0.35).astype(np.uint8)      # a dark band under the label
                cv2.putText(tile, label, (5, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255),
                            1, cv2.LINE_AA)
                tiles.append(tile)
            rows.append(tiles)
    tile_w = max(t.shape[1] for row in rows for t in row)
    heights = [max(t.shape[0] for t in row) for row in rows]
    sheet = np.full((sum(heights) + gap * (len(rows) + 1),
                     character.levels * (tile_w + gap) + gap, 3), 60, np.uint8)
    top = gap
    for row, height in zip(rows, heights):
        for c, tile in enumerate(row):
            left = gap + c * (tile_w + gap)
            sheet[top:top + tile.shape[0], left:left + tile.shape[1]] = tile
        top += height + gap
    return sheet
