"""Rendering a performance with a character: H.264 mp4, ProRes 4444 mov or VP9 webm (with\nalpha), a PNG sequence with alpha, or a GIF.

The states come from analysing a video with the project's Analyzer, or from a recorded states
CSV (re-render a take with another character). Side by side puts the input frame, its
pose-normalised version and the character next to each other.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from PIL import GifImagePlugin, Image

from model.catalogue import components, muscle_name
from model.character import Character, level_centre, load_character
from model.compositor import DEFAULT_FEATHER, Compositor, feather_of
from model.errors import CancelledError, RenderError
from model.frames import check_fps, write_video
from model.imaging import over_colour
from model.outputs import FRAME_NAME, OutputError, atomic_file, atomic_frames_folder, check_output_target
from model.registration import is_session_video, registrar_for
from model.video_av import GIF_MIN_DELAY_CS, VIDEO_SUFFIXES, frame_rate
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


VIDEO_KINDS = tuple(sfx.lstrip(".") for sfx in VIDEO_SUFFIXES if sfx != ".mkv")   # mp4 mov webm
FILE_KINDS = (*VIDEO_KINDS, "gif")


def output_kind(out: str | Path) -> str:
    """By suffix (.mp4, .mov, .webm, .gif); "png" for a folder: a path ending in a slash or
    without a suffix, or an existing folder whose suffix is not a video's (so "x.gif/" is a
    folder and an existing folder "x.gif" is refused as a GIF target, not silently filled)."""
    text = str(out)
    p = Path(text)
    kind = p.suffix.lower().lstrip(".")
    if text.endswith(("/", "\\")) or kind == "" or (kind not in FILE_KINDS and p.is_dir()):
        return "png"
    if kind not in FILE_KINDS:
        raise RenderError(f"{out}: unknown output type {p.suffix!r}; use .mp4, .mov, .webm, .gif "
                          "or a folder for PNGs")
    return kind


def side_by_side_frame(frame: np.ndarray, normalised: np.ndarray | None, character: np.ndarray) -> np.ndarray:
    """input | pose-normalised | character, as one RGBA image of the input's height (the
    character scaled to it; a lost normalised frame is drawn black)."""
    h, w = frame.shape[:2]
    panes = [frame, normalised if normalised is not None else np.zeros((h, w), np.float32)]
    panes = [np.repeat(np.clip(np.rint(p), 0, 255).astype(np.uint8)[:, :, None], 3, axis=2)
             if p.ndim == 2 else p[:, :, :3] for p in panes]
    ch_h, ch_w = character.shape[:2]
    scaled = cv2.resize(over_colour(character, BACKGROUND), (max(1, round(ch_w * h / ch_h)), h), interpolation=cv2.INTER_AREA)
    rgb = np.concatenate(panes + [scaled], axis=1)
    return np.concatenate([rgb, np.full((h, rgb.shape[1], 1), 255, np.uint8)], axis=2)


# ---- writers (each streams: one frame in memory at a time) ---------------------------------

def write_png_sequence(target: str | Path, frames: Iterable[np.ndarray], *, force: bool = False) -> int:
    """RGBA frames as frame_00000.png ... in a new or empty folder (with `force`, one holding
    only an earlier sequence is replaced); built in a temporary folder, renamed at the end."""
    count = 0
    with atomic_frames_folder(target, force=force) as folder:
        for rgba in frames:
            Image.fromarray(rgba, "RGBA").save(folder / FRAME_NAME.format(count), compress_level=3)
            count += 1
        if count == 0:
            raise RenderError(f"{target}: no frames to write")
        written = sum(1 for _ in folder.iterdir())
        if written != count:
            raise OutputError(f"{target}: {written} of {count} frames were written; nothing was changed")
    return count


def write_movie(target: str | Path, frames: Iterable[np.ndarray], fps: float, *,
                audio_source=None) -> int:
    """RGBA frames through the project's one video writer (model.frames.write_video): H.264
    mp4 flattened over white, ProRes 4444 mov / VP9 webm keeping alpha; the source video's
    sound when `audio_source` has any."""
    return write_video(target, frames, fps, audio_source=audio_source)


def write_gif(target: str | Path, frames: Iterable[np.ndarray], fps: float) -> int:
    """RGBA frames as a looping GIF, written frame by frame (bounded memory at any length).

    GIF delays are centiseconds: frame i starts at the centisecond nearest i / fps, so the
    delays (30/40 ms alternating at 30 fps) sum to the take's duration; a frame that would last
    under GIF_MIN_DELAY_CS is dropped (above 50 fps). Each frame is written once the next one
    fixes its delay. Every frame is quantised to the first frame's palette (stable colours, one
    global colour table). Verified by reopening and counting the frames before the rename.
    Returns the number of input frames."""
    rate = float(frame_rate(fps))
    count = written = 0
    with atomic_file(target) as tmp:
        with open(tmp, "wb") as f:
            palette = size = None
            held = None   # (indexed frame, start in cs) waiting for its delay

            def emit(indexed, delay_cs: int) -> None:
                nonlocal written
                f.write(b"".join(GifImagePlugin.getdata(indexed, duration=10 * delay_cs)))
                written += 1

            for rgba in frames:
                img = Image.fromarray(over_colour(rgba, BACKGROUND), "RGB")
                if palette is None:
                    palette, size = img.quantize(colors=255), img.size
                    header, _ = GifImagePlugin.getheader(palette.copy(), info={"loop": 0})
                    f.write(b"".join(header))
                    indexed = palette
                elif img.size != size:
                    raise RenderError(f"{target}: frame {count} is {img.size[0]}x{img.size[1]}, "
                                      f"earlier frames are {size[0]}x{size[1]}")
                else:
                    indexed = img.quantize(palette=palette)
                start = round(count * 100.0 / rate)
                count += 1
                if held is not None:
                    if start - held[1] < GIF_MIN_DELAY_CS:
                        continue            # too short to show: the held frame lasts longer
                    emit(held[0], start - held[1])
                held = (indexed, start)
            if held is None:
                raise RenderError(f"{target}: no frames to write")
            end = max(round(count * 100.0 / rate), held[1] + GIF_MIN_DELAY_CS)
            emit(held[0], end - held[1])
            f.write(b";")
        try:
            with Image.open(tmp) as check:
                found = check.n_frames
        except (OSError, ValueError, SyntaxError):
            found = 0
        if found != written:
            raise OutputError(f"{target}: the GIF could not be written completely ({found} of "
                              f"{written} frames readable back); nothing was changed")
    return count


# ---- frame streams -------------------------------------------------------------------------

def _analysed_states(project, source) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """(frame, state, pose-normalised frame or None) per frame of a video, analysed live."""
    # The technician's seeds are frames of the session video: only there do they apply.
    analyzer = project.analyzer(session=is_session_video(project, source))
    display = PoseNormaliser(project.led_reference, tuple(project.template.frame_size))
    # Offline, as `coart analyze` does: short gaps interpolated, the frames' own registration.
    for img, result in analyzer.iter_analysis(iter(source)):
        points = result.points
        yield img, result.state, (display.warp(img, points) if points is not None else None)


def _through_puppet(project, stream, fps: float):
    from model.puppet import PuppetChain
    chain = PuppetChain.from_project(project, fps)
    for img, state, normalised in stream:
        yield img, chain.process_state(state), normalised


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
                fps: float | None = None, feather: int | None = None, force: bool = False,
                size: tuple[int, int] | None = None, background=None, smooth: bool = False,
                audio_source=None, head=None, swaps=None,
                progress: Progress = None, cancel: Cancel = None) -> RenderResult:
    """Render a performance with `character` (a Character, or a name/folder resolved through
    `project`) to `out` (.mp4, .mov, .webm, .gif or a folder of RGBA PNGs).

    The states are `states` (a states CSV path or an (n, 16) array) when given, else the
    analysis of `video` with the project's Analyzer. Side by side needs the video. `project`
    may be None only for a states render without side by side of a Character or folder.
    `out` is checked first (model.outputs.check_output_target: never an input, the session
    video, a file inside a project, a symlink or a special file) and written atomically: on
    error or cancel nothing is left and an earlier output is untouched. A PNG folder must be
    new or empty; `force` replaces one holding only an earlier sequence.
    `size` (w, h) fits each frame (aspect kept); `background` (model.background.Background)
    fills the character's transparent surround, or keeps it (transparent: PNG, .mov, .webm).
    Rendered from a video, a movie output carries that video's sound (or `audio_source`'s, a
    recorded take's). `head` (n, len(head_motion.AXES)) moves the character per frame as a
    take recorded it (model.head_motion.apply_to_image).

    `swaps` (per frame: Compositor.composite's swaps, e.g. model.puppet.take_swaps of a take)
    shows the swap sets the performance's triggers chose."""
    from model.analysis import read_states_csv
    from model.background import fill_surround, fit_frame
    from model.frames import open_source

    kind, out_size = output_kind(out), size
    if fps is not None:
        fps = check_fps(fps, "--fps")
    if background is not None and background.transparent and kind not in ("png", "mov", "webm"):
        raise RenderError(f"{out}: a transparent background needs alpha: write .mov, .webm or "
                          "PNG frames (a folder)")
    if states is None and video is None:
        raise RenderError("nothing to render: give a video to analyse or a states CSV")
    if side_by_side and video is None:
        raise RenderError("side by side needs the input video (input | normalised | character)")
    if project is None and (video is not None):
        raise RenderError("rendering from a video needs the project (its LEDs and trained CRs)")
    inputs = [video, states if isinstance(states, (str, Path)) else None,
              character if isinstance(character, Path) or (isinstance(character, str)
                                                           and Path(character).exists()) else None]
    target = check_output_target(out, inputs=inputs, project=project, folder=kind == "png", force=force)
    ch = character if isinstance(character, Character) else load_character(character, project)
    if project is not None:
        ch.check_fits(project.template)
    compositor = Compositor(ch, feather_of(project) if feather is None else feather)
    recorded = None
    if states is not None:
        recorded = read_states_csv(states)[1] if isinstance(states, (str, Path)) else np.asarray(states, np.float32)
        if recorded.ndim != 2 or recorded.shape[1:] != (16,) or not len(recorded):
            raise RenderError(f"states must be a non-empty (n, 16) array, got shape {recorded.shape}")
    source = None if video is None else open_source(video, working_size=tuple(project.template.frame_size))
    size = ch.size
    try:
        total = len(recorded) if recorded is not None else len(source)
        rate = fps or (source.fps if source is not None and source.fps else DEFAULT_FPS)
        rate = check_fps(rate, "the frame rate")
        stream = (_recorded_states(project, recorded, source if side_by_side else None)
                  if recorded is not None else _analysed_states(project, source))
        if smooth:   # the project's puppet chain (model.puppet: smoothing, curves, behaviours)
            stream = _through_puppet(project, stream, rate)

        def rendered() -> Iterator[np.ndarray]:
            nonlocal size
            for count, (img, state, normalised) in enumerate(stream, start=1):
                if cancel is not None and cancel():
                    raise CancelledError("render cancelled; nothing was written")
                frame = compositor.composite(
                    state, swaps=swaps[count - 1] if swaps is not None and count <= len(swaps)
                    else None)
                if head is not None and count <= len(head):
                    from model.head_motion import HeadPose, apply_to_image
                    frame = apply_to_image(frame, HeadPose(*(float(v) for v in head[count - 1])))
                if side_by_side:
                    frame = side_by_side_frame(img, normalised, frame)
                frame = fill_surround(fit_frame(frame, out_size), background)
                size = (frame.shape[1], frame.shape[0])
                yield frame
                if progress is not None and count % 10 == 0:
                    progress(count / max(total, 1), f"frame {count}/{total}")

        if kind == "png":
            count = write_png_sequence(target, rendered(), force=force)
        elif kind == "gif":
            count = write_gif(target, rendered(), rate)
        else:
            count = write_movie(target, rendered(), rate,
                                audio_source=video if audio_source is None else audio_source)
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
        img = cv2.resize(over_colour(rgba, BACKGROUND), (tw, th), interpolation=cv2.INTER_AREA)
        cv2.putText(img, label, (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.33, (180, 0, 0), 1, cv2.LINE_AA)
        return img

    blank = np.full((th, tw, 3), 255, np.uint8)
    rows = [[tile(character.neutral, "neutral")] + [blank] * (character.levels - 1)]
    for r in character.regions:
        for m in r.slots:   # the muscles, then the pseudo-muscles (all their muscles on)
            row = []
            for k in range(1, character.levels + 1):
                state = np.zeros(16, np.float32)
                state[list(components(m))] = level_centre(k, character.levels)
                row.append(tile(comp.composite(state), f"{r.name} {muscle_name(m)} {k}"))
            rows.append(row)
    return np.concatenate([np.concatenate(row, axis=1) for row in rows], axis=0)
