"""Rendering a performance with a character: mp4, a PNG sequence with alpha, or a GIF.

The states come from analysing a video with the project's Analyzer, or from a recorded states
CSV (re-render a take with another character). Side by side puts the input frame, its
pose-normalised version and the character next to each other.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from model.catalogue import MUSCLES
from model.character import Character, level_centre, load_character
from model.compositor import DEFAULT_FEATHER, Compositor
from model.errors import CancelledError, CoartError, RenderError  # noqa: F401  (callers import RenderError from here)
from model.registration import is_session_video, registrar_for
from model.video_av import gif_frame_plan
from model.warp import PoseNormaliser

DEFAULT_FPS = 30.0
BACKGROUND = (255, 255, 255)     # what transparent character pixels become in mp4/GIF/side-by-side
Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


@dataclass
class RenderResult:
    out: Path
    kind: str          # "mp4" | "png" | "gif"
    frames: int
    size: tuple[int, int]   # (w, h) of each written frame
    fps: float


def output_kind(out: str | Path) -> str:
    """"png" for a folder (existing, or a path without suffix / ending in a slash), else by suffix."""
    text = str(out)
    p = Path(text)
    if p.is_dir() or text.endswith(("/", "\\")) or p.suffix == "":
        return "png"
    kind = p.suffix.lower().lstrip(".")
    if kind not in ("mp4", "gif"):
        raise RenderError(f"{out}: unknown output type {p.suffix!r}; use .mp4, .gif or a folder for PNGs")
    return kind


def flatten(rgba: np.ndarray, background=BACKGROUND) -> np.ndarray:
    """RGBA uint8 -> RGB uint8 over a flat background colour."""
    rgb = np.ascontiguousarray(rgba[:, :, :3])
    alpha = rgba[:, :, 3]
    if alpha.min() == 255:
        return rgb
    weight = alpha.astype(np.float32) * np.float32(1.0 / 255.0)
    ground = np.empty_like(rgb)
    ground[:] = background
    return cv2.blendLinear(rgb, ground, weight, 1.0 - weight)


def side_by_side_frame(frame: np.ndarray, normalised: np.ndarray | None, character: np.ndarray) -> np.ndarray:
    """input | pose-normalised | character, as one RGBA image of the input's height (the
    character scaled to it; a lost normalised frame is drawn black)."""
    h, w = frame.shape[:2]
    panes = [frame, normalised if normalised is not None else np.zeros((h, w), np.float32)]
    panes = [np.repeat(np.clip(np.rint(p), 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)
             if p.ndim == 2 else p[:, :, :3] for p in panes]
    ch_h, ch_w = character.shape[:2]
    scaled = cv2.resize(flatten(character), (max(1, round(ch_w * h / ch_h)), h), interpolation=cv2.INTER_AREA)
    rgb = np.concatenate(panes + [scaled], axis=1)
    return np.concatenate([rgb, np.full((h, rgb.shape[1], 1), 255, np.uint8)], axis=2)


# ---- writers -------------------------------------------------------------------------------

class _PngWriter:
    def __init__(self, folder: Path, fps: float):
        self.folder = folder
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise RenderError(f"{folder}: cannot create the output folder ({err.strerror})") from None
        self.count = 0

    def write(self, rgba: np.ndarray) -> None:
        path = self.folder / f"frame_{self.count:05d}.png"
        try:
            Image.fromarray(rgba, "RGBA").save(path, compress_level=3)
        except OSError as err:
            raise RenderError(f"{path}: cannot write ({err})") from None
        self.count += 1

    def close(self) -> None:
        pass


class _Mp4Writer:
    def __init__(self, path: Path, fps: float):
        self.path, self.fps, self.writer = path, fps, None

    def write(self, rgba: np.ndarray) -> None:
        bgr = cv2.cvtColor(flatten(rgba), cv2.COLOR_RGB2BGR)
        if self.writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            h, w = bgr.shape[:2]
            self.writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
            if not self.writer.isOpened():
                raise RenderError(f"{self.path}: cannot open an mp4 writer here")
        self.writer.write(bgr)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.release()


class _GifWriter:
    """Every frame quantised to the first frame's palette: stable colours, 1 byte per pixel."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps = path, fps
        self.frames: list[Image.Image] = []

    def write(self, rgba: np.ndarray) -> None:
        img = Image.fromarray(flatten(rgba), "RGB")
        palette = self.frames[0] if self.frames else None
        self.frames.append(img.quantize(colors=255) if palette is None else img.quantize(palette=palette))

    def close(self) -> None:
        if not self.frames:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # Centisecond delays alternating (30/40 ms at 30 fps) so they sum to the take's time.
            plan = gif_frame_plan(len(self.frames), self.fps)
            frames = [self.frames[i] for i, _ in plan]
            frames[0].save(self.path, save_all=True, append_images=frames[1:],
                           duration=[d for _, d in plan], loop=0, optimize=False)
        except OSError as err:
            raise RenderError(f"{self.path}: cannot write the GIF ({err})") from None


_WRITERS = {"png": _PngWriter, "mp4": _Mp4Writer, "gif": _GifWriter}


# ---- frame streams -------------------------------------------------------------------------

def _analysed_states(project, source) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """(frame, state, pose-normalised frame or None) per frame of a video, analysed live."""
    analyzer = project.analyzer()
    if is_session_video(project, source):  # the technician's seeds are frames of this video
        analyzer.registrar = registrar_for(project)
    display = PoseNormaliser(project.led_reference, tuple(project.template.frame_size))
    # Offline, as `coart analyze` does: short gaps interpolated, the frames' own registration.
    for img, result in analyzer.iter_analysis(iter(source)):
        points = result.points
        yield img, result.state, (display.warp(img, points) if points is not None else None)


def _recorded_states(project, states: np.ndarray, source) -> Iterator[tuple[np.ndarray | None, np.ndarray, np.ndarray | None]]:
    """States from a CSV; with a video alongside (side by side), its frames and their warp."""
    if source is None:
        for s in states:
            yield None, s, None
        return
    # The technician's seeds are frames of the session video: only there do they apply.
    registrar = registrar_for(project, seeds=is_session_video(project, source))
    display = PoseNormaliser(project.led_reference, tuple(project.template.frame_size))
    for i, (s, img) in enumerate(zip(states, source)):
        result = registrar.update(img, i)
        yield img, s, (display.warp(img, result.points) if result.points is not None else None)


def render_take(project, character: Character | str | Path, out: str | Path, *, video=None,
                states: str | Path | np.ndarray | None = None, side_by_side: bool = False,
                fps: float | None = None, feather: int = DEFAULT_FEATHER,
                size: tuple[int, int] | None = None, background=None,
                progress: Progress = None, cancel: Cancel = None) -> RenderResult:
    """Render a performance with `character` (a Character, or a name/folder resolved through
    `project`) to `out` (.mp4, .gif or a folder of RGBA PNGs).

    The states are `states` (a states CSV path or an (n, 16) array) when given, else the
    analysis of `video` with the project's Analyzer. Side by side needs the video. `project`
    may be None only for a states render without side by side of a Character or folder.
    `size` (w, h) fits each frame (aspect kept); `background` (model.background.Background)
    fills the character's transparent surround, or keeps it (transparent, PNG only here)."""
    from model.analysis import read_states_csv
    from model.background import fill_surround, fit_frame
    from model.frames import open_source

    kind, out_size = output_kind(out), size
    if background is not None and background.transparent and kind != "png":
        raise RenderError(f"{out}: a transparent background needs alpha: write PNG frames (a folder)")
    if states is None and video is None:
        raise RenderError("nothing to render: give a video to analyse or a states CSV")
    if side_by_side and video is None:
        raise RenderError("side by side needs the input video (input | normalised | character)")
    if project is None and (video is not None):
        raise RenderError("rendering from a video needs the project (its LEDs and trained CRs)")
    ch = character if isinstance(character, Character) else load_character(character, project)
    if project is not None:
        ch.check_fits(project.template)
    compositor = Compositor(ch, feather)
    recorded = None
    if states is not None:
        recorded = read_states_csv(states)[1] if isinstance(states, (str, Path)) else np.asarray(states, np.float32)
    source = None if video is None else open_source(video, working_size=tuple(project.template.frame_size))
    try:
        total = len(recorded) if recorded is not None else len(source)
        rate = fps or (source.fps if source is not None and source.fps else DEFAULT_FPS)
        stream = (_recorded_states(project, recorded, source if side_by_side else None)
                  if recorded is not None else _analysed_states(project, source))
        writer = _WRITERS[kind](Path(out), rate)
        count, size = 0, ch.size
        try:
            for img, state, normalised in stream:
                if cancel is not None and cancel():
                    raise CancelledError("render cancelled")
                frame = compositor.composite(state)
                if side_by_side:
                    frame = side_by_side_frame(img, normalised, frame)
                frame = fill_surround(fit_frame(frame, out_size), background)
                writer.write(frame)
                count, size = count + 1, (frame.shape[1], frame.shape[0])
                if progress is not None and count % 10 == 0:
                    progress(count / max(total, 1), f"frame {count}/{total}")
        finally:
            writer.close()
    finally:
        if source is not None:
            source.close()
    if progress is not None:
        progress(1.0, f"{count} frames written")
    return RenderResult(Path(out), kind, count, size, rate)


def contact_sheet(character: Character, scale: float = 0.5, feather: int = DEFAULT_FEATHER) -> np.ndarray:
    """RGB uint8 sheet: the neutral drawing, then one row per (region, muscle) with every level
    composited at its interval's centre, each tile labelled."""
    comp = Compositor(character, feather)
    w, h = character.size
    tw, th = max(1, round(w * scale)), max(1, round(h * scale))

    def tile(rgba: np.ndarray, label: str) -> np.ndarray:
        img = cv2.resize(flatten(rgba), (tw, th), interpolation=cv2.INTER_AREA)
        cv2.putText(img, label, (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (180, 0, 0), 1, cv2.LINE_AA)
        return img

    blank = np.full((th, tw, 3), 255, np.uint8)
    rows = [[tile(character.neutral, "neutral")] + [blank] * (character.levels - 1)]
    for r in character.regions:
        for m in r.muscles:
            row = []
            for k in range(1, character.levels + 1):
                state = np.zeros(16, np.float32)
                state[m] = level_centre(k, character.levels)
                row.append(tile(comp.composite(state), f"{r.name} {MUSCLES[m].name} {k}"))
            rows.append(row)
    return np.concatenate([np.concatenate(row, axis=1) for row in rows], axis=0)
