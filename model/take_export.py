"""Jobs of the Perform page's workers, Qt-free: finishing a recorded take (with its sound) and
exporting one at a chosen size, frame rate and background (the options of `coart render`)."""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from model.character import Character
from model.takes import Take, TakeRecorder, encode_take, info_for, write_take_csv, write_take_json

MOVIE_KINDS = ("mp4", "mov", "webm", "gif", "png")


@dataclass(frozen=True)
class ExportOptions:
    """The export dialog's answers, spelled as `coart render` takes them: size 'WxH' or ''
    (the character's), fps or None (the take's), background '#RRGGBB' or 'transparent'."""
    size: str = ""
    fps: float | None = None
    background: str = "#ffffff"

    def parsed(self):
        """(size (w, h) or None, fps or None, Background); RenderError naming the bad one."""
        from model.background import parse_background, parse_size
        from model.frames import check_fps
        fps = None if self.fps is None else check_fps(self.fps, "--fps")
        return parse_size(self.size or None), fps, parse_background(self.background)


@dataclass(frozen=True)
class TakeSound:
    """Where a recording's sound comes from: a media file (the video played, or the
    microphone's WAV) whose sample 0 lies at `starts_at` on the recorder's clock."""
    path: Path
    starts_at: float = 0.0


def finish_take(recorder: TakeRecorder, name: str, sound: TakeSound | None = None):
    """(TakeInfo, npz bytes) of a finished recording, with the sound of its frames when `sound`
    has any: slow with frames, run in a worker."""
    take = recorder.take(name)
    if sound is not None:
        from model.take_audio import take_audio_from
        found = take_audio_from(sound.path, recorder.times, recorder.fps, sound.starts_at)
        if found is not None:
            take.audio, take.audio_rate = found
            take.__post_init__()          # validate the sound like any other part
    return info_for(take), encode_take(take)


def retimed(take: Take, fps: float) -> Take:
    """The take at another frame rate, same duration: frame j shows the take's frame nearest
    j / fps (the sound is untouched: it has its own clock)."""
    if abs(fps - take.fps) < 1e-9:
        return take
    n = max(1, round(len(take) * fps / take.fps))
    index = np.minimum(np.floor((np.arange(n) + 0.5) * take.fps / fps).astype(int), len(take) - 1)
    pick = (lambda a: None if a is None else a[index])
    return replace(take, states=take.states[index], region_muscles=take.region_muscles[index],
                   led_status=take.led_status[index], fps=fps, frames=pick(take.frames),
                   triggers=pick(take.triggers), head=pick(take.head))


def export_take(project, take: Take, character: Character, kind: str, out: Path, *,
                background=None, size: tuple[int, int] | None = None, fps: float | None = None,
                force: bool = False, progress=None, cancel=None) -> Path:
    """Write a take as mp4 / mov / webm / PNG folder / GIF (rendered with `character`, moved
    by its recorded head motion, with its sound), states CSV/JSON or OpenFace-style CSV / JSON
    lines. The target is checked and written atomically by the model (model.outputs); `force`
    lets a PNG export replace an earlier sequence of ours. `size`, `fps` and `background`
    are `coart render`'s --size, --fps and --background."""
    if kind in ("csv", "json", "openface", "openface_json"):
        from model.outputs import check_output_target
        out = check_output_target(out, project=project)
    if kind == "csv":
        write_take_csv(take, out, project.template)
    elif kind in ("openface", "openface_json"):
        from model.openface import write_openface
        write_openface(out, take.frame_results(), take.fps,
                       "openface" if kind == "openface" else "json")
    elif kind == "json":
        write_take_json(take, out)
    else:
        from model.puppet import take_swaps
        from model.render import render_take
        shown = retimed(take, fps) if fps is not None else take
        with tempfile.TemporaryDirectory(prefix="coart-take-audio-") as folder:
            audio = None
            if take.audio is not None and kind in ("mp4", "mov", "webm"):
                from model.take_audio import write_wav
                audio = write_wav(Path(folder) / "sound.wav", take.audio, take.audio_rate)
            render_take(project, character, out, states=shown.states, fps=shown.fps,
                        background=background, size=size, force=force, audio_source=audio,
                        head=shown.head, progress=progress, cancel=cancel,
                        swaps=take_swaps(shown, {} if project is None
                                              else project.settings.get("puppet", {})))
    if progress is not None:
        progress(1.0, f"wrote {out}")
    return out
