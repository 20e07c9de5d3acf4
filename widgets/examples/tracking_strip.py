"""TrackingStrip example: 600 markerless frames, mostly tracked, a lost stretch (the face
covered) and a run of weak registrations (low confidence, violet in the lower half).

    python -m widgets.examples.tracking_strip [--screenshot OUT.png]
"""
import numpy as np

from widgets.common import run_example
from widgets.tracking_strip import TrackingStrip


def build() -> TrackingStrip:
    n = 600
    statuses = ["tracked"] * n
    statuses[0] = "seeded"
    statuses[250:280] = ["lost"] * 30
    confidence = np.full(n, 0.9)
    confidence[250:280] = 0.0
    confidence[400:460] = 0.35
    strip = TrackingStrip()
    strip.set_track(statuses, confidence)
    strip.set_current_frame(120)
    strip.frameClicked.connect(lambda f: print("jump to", f))
    strip.resize(640, 14)
    return strip


if __name__ == "__main__":
    raise SystemExit(run_example(build, "TrackingStrip example"))
