"""Jobs of the Perform page's workers, Qt-free: finishing a recorded take and exporting one."""
from __future__ import annotations

from pathlib import Path

from model.character import Character
from model.takes import Take, TakeRecorder, encode_take, info_for, write_take_csv, write_take_json


def finish_take(recorder: TakeRecorder, name: str):
    """(TakeInfo, npz bytes) of a finished recording: slow with frames, run in a worker."""
    take = recorder.take(name)
    return info_for(take), encode_take(take)


def export_take(project, take: Take, character: Character, kind: str, out: Path, *,
                background=None, force: bool = False, progress=None, cancel=None) -> Path:
    """Write a take as mp4 / PNG folder / GIF (rendered with `character`), states CSV/JSON or
    OpenFace-style CSV / JSON lines. The target is checked and written atomically by the model
    (model.outputs); `force` lets a PNG export replace an earlier sequence of ours."""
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
        render_take(project, character, out, states=take.states, fps=take.fps,
                    background=background, force=force, progress=progress, cancel=cancel,
                    swaps=take_swaps(take, project.settings.get("puppet", {})))
    if progress is not None:
        progress(1.0, f"wrote {out}")
    return out
