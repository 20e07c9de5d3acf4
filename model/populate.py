"""Video reconstruction: a character cut from the actor's own calibration video (paper, fig. 9).

The neutral drawing is the pose-normalised neutral frame (warped, not Laplacian-filtered, so it
looks like the actor). For each CR state (region, muscle, level) the sample is the training
frame whose intensity label is nearest the level's centre, pose-normalised and cut out under
the CR mask: the rectangle is the CR's bounding box, the alpha the mask. Rendering a
performance with this character reconstructs the actor's face from the calibration frames.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from model.catalogue import PSEUDO_BASE
from model.character import DEFAULT_LEVELS, Character, level_centre
from model.errors import CancelledError, CharacterError, LabelError, LedError
from model.labels import training_frames
from model.registration import registrar_for
from model.warp import PoseNormaliser

# Frames tried per state, nearest label first, in case the nearest lost its LEDs.
CANDIDATES_PER_STATE = 3


def plan_samples(project, n_frames: int, levels: int) -> dict[tuple[str, int, int], list[int]]:
    """Per CR state, the training frames to cut it from, best first (nearest |label - centre|)."""
    plan = {}
    for region in project.template.regions:
        frames, muscle, intensity, _ = training_frames(project.labels, region, project.template,
                                                       n_frames=n_frames)
        # (training label, state muscle): the muscles, then the pseudo-muscles (PSEUDO_BASE + j)
        classes = [(m, m) for m in region.muscles] + [
            (PSEUDO_BASE + j, c) for j, c in enumerate(region.combinations)]
        for label, m in classes:
            own = muscle == label
            if not own.any():
                continue
            for k in range(1, levels + 1):
                gap = np.abs(intensity[own] - level_centre(k, levels))
                order = np.argsort(gap, kind="stable")[:CANDIDATES_PER_STATE]
                plan[(region.name, m, k)] = frames[own][order].tolist()
    return plan


def _as_rgb(grey: np.ndarray) -> np.ndarray:
    g = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    return np.repeat(g[:, :, None], 3, axis=2)


def populate_character(project, name: str, *, levels: int = DEFAULT_LEVELS, path: str | Path | None = None,
                       add: bool = True, force: bool = False,
                       progress: Callable[[float, str], None] | None = None,
                       cancel: Callable[[], bool] | None = None) -> Character:
    """Build the video-reconstruction character `name` of `project`.

    With `path` it is written there as a standalone character folder; else, with `add`, it
    becomes a character of the project (saved with the project's next save, in its
    transaction). An existing character of that name is a CharacterError unless `force`
    (checked before any work). `add=False` only builds it (the GUI adds it as one undo step).
    States whose gesture has no labelled positive frames (or whose candidate frames all lost
    their LEDs) stay empty; the compositor's fallback covers them. Returns the character (its
    `problems` lists the gaps).
    """
    if project.labels is None:
        raise LabelError(f"{project.path or 'project'}: no labels; label the calibration video first")
    if project.led_reference is None:
        raise LedError(f"{project.path or 'project'}: no LED reference (LEDs of the neutral frame)")
    if path is None:
        _check_name(project, name, replacing=force or not add)
    template = project.template
    size = tuple(template.frame_size)
    normaliser = PoseNormaliser(project.led_reference, size)
    source = project.training_source()
    try:
        n_frames = len(source)
        plan = plan_samples(project, n_frames, levels)
        wanted = {project.labels.neutral_frame} | {f for frames in plan.values() for f in frames}
        warped = _warp_frames(source, wanted, normaliser, registrar_for(project), progress, cancel)
    finally:
        source.close()
    neutral = warped.get(project.labels.neutral_frame)
    if neutral is None:
        raise LedError(f"LEDs not found in neutral frame {project.labels.neutral_frame} of the "
                       "calibration video")
    rects, masks = {}, {}
    for r in template.regions:
        x0, y0, x1, y1 = r.bbox(size)
        rects[r.name] = (x0, y0, x1 - x0, y1 - y0)
        masks[r.name] = (r.mask(size)[y0:y1, x0:x1] * 255).astype(np.uint8)
    ch = Character.new(name, template, _as_rgb(neutral), rects=rects, levels=levels)
    for state in ch.states():
        frame = next((f for f in plan.get(state, []) if f in warped), None)
        if frame is None:
            ch.problems.append(f"{state[0]}: no usable training frame for muscle {state[1]} level {state[2]}")
            continue
        x, y, w, h = rects[state[0]]
        sample = np.concatenate([_as_rgb(warped[frame][y:y + h, x:x + w]), masks[state[0]][:, :, None]], axis=2)
        ch.set_sample(*state, sample)
    if path is not None:
        ch.save(Path(path))
    elif add:
        project.add_character(ch, replace=force)
    if progress is not None:
        progress(1.0, f"character {name} ready")
    return ch


def _check_name(project, name: str, *, replacing: bool) -> None:
    if not isinstance(name, str) or not name or "/" in name or "\\" in name or name.startswith("."):
        raise CharacterError(f"character name {name!r} must be a plain folder name")
    if name in project.character_names() and not replacing:
        raise CharacterError(f"{project.path or 'the project'}: already has a character "
                             f"{name!r}; not overwriting it (use --force to replace it)")
    project.check_character_name(name, replacing=True)


def _warp_frames(source, wanted: set[int], normaliser: PoseNormaliser, registrar,
                 progress, cancel) -> dict[int, np.ndarray]:
    """Register the session video sequentially (as training does: the project's registrar,
    with the technician's seeds) and keep the pose-normalised wanted frames that registered."""
    last = max(wanted)
    warped = {}
    for i, img in enumerate(source):
        if i > last:
            break
        if cancel is not None and cancel():
            raise CancelledError("populating the character cancelled")
        result = registrar.update(img, i)
        if i in wanted and result.points is not None:
            warped[i] = normaliser.warp(img, result.points)
        if progress is not None and i % 50 == 0:
            progress(0.9 * i / max(last, 1), f"cutting samples, frame {i}/{last + 1}")
    return warped
