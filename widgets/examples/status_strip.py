"""StatusStrip example: 900 frames, mostly tracked, with re-detections and a lost stretch.

    python -m widgets.examples.status_strip [--screenshot OUT.png]
"""
import numpy as np

from widgets.common import run_example
from widgets.status_strip import StatusStrip


def sample_statuses(n: int = 900) -> list:
    rng = np.random.default_rng(3)
    statuses = np.array(["tracked"] * n, dtype=object)
    statuses[0] = "seeded"
    statuses[rng.choice(n, 25, replace=False)] = "redetected"
    statuses[400:430] = "lost"
    statuses[800:] = None  # not analysed yet
    return list(statuses)


def build() -> StatusStrip:
    strip = StatusStrip()
    strip.set_statuses(sample_statuses())
    strip.set_current_frame(300)
    strip.frameClicked.connect(lambda f: print("jump to", f))
    strip.resize(640, 14)
    return strip


if __name__ == "__main__":
    raise SystemExit(run_example(build, "StatusStrip example"))
