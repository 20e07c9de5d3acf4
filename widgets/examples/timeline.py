"""Timeline example: 600 frames, a motion-energy curve, P/A/N takes of three gestures.

    python -m widgets.examples.timeline [--screenshot OUT.png]
"""
import numpy as np

from widgets.common import run_example
from widgets.timeline import Timeline

GESTURE_TAKES = {"forehead_raise": (20, 110), "smile": (230, 320, 410), "eye_blink": (500, 550)}


def sample_segments() -> list[dict]:
    """labels.json-style segments: positive 10 frames, apex 8, negative 12, per take."""
    segments = []
    for gesture, starts in GESTURE_TAKES.items():
        for start in starts:
            for phase, length in (("positive", 10), ("apex", 8), ("negative", 12)):
                segments.append({"gesture": gesture, "phase": phase,
                                 "start": start, "end": start + length - 1})
                start += length
    segments[-1]["regions"] = ["CR3"]  # a per-CR override is drawn dashed
    return segments


def sample_energy(n_frames: int) -> np.ndarray:
    frames = np.arange(n_frames)
    takes = [s + 15 for starts in GESTURE_TAKES.values() for s in starts]
    bumps = sum(np.exp(-0.5 * ((frames - c) / 7.0) ** 2) for c in takes)
    return bumps + 0.05 * np.random.default_rng(1).random(n_frames)


def build() -> Timeline:
    timeline = Timeline()
    timeline.set_frame_count(600)
    timeline.set_energy(sample_energy(600))
    timeline.set_segments(sample_segments())
    timeline.set_problems([(440, "gap between smile takes"), (585, "past the last take")])
    timeline.set_playhead(262)
    timeline.set_selected_index(4)
    timeline.segmentEdited.connect(lambda i, old, new: print("edited", i, old, "->", new))
    timeline.playheadMoved.connect(lambda f: print("playhead", f))
    timeline.phaseStartRequested.connect(lambda phase, f: print("start", phase, "at", f))
    timeline.resize(900, 380)
    return timeline


if __name__ == "__main__":
    raise SystemExit(run_example(build, "Timeline example"))
