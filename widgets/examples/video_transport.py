"""VideoTransport example: a 300-frame video at frame 40, its registration tracked with a lost
stretch and a few weak frames; requests are printed.

    python -m widgets.examples.video_transport [--screenshot OUT.png]
"""
import numpy as np

from widgets.common import run_example
from widgets.video_transport import VideoTransport


def build() -> VideoTransport:
    transport = VideoTransport()
    transport.set_frame_count(300)
    statuses = ["tracked"] * 300
    statuses[120:140] = ["lost"] * 20
    confidence = np.full(300, 0.9)
    confidence[200:215] = 0.3
    transport.strip.set_track(statuses, confidence)
    transport.scrubber.setValue(40)
    transport.show_frame_text("frame 41 / 300 · tracked", 40)
    transport.frame_requested.connect(lambda f: print("frame", f))
    transport.play_toggled.connect(lambda playing: print("playing", playing))
    transport.resize(760, 50)
    return transport


if __name__ == "__main__":
    raise SystemExit(run_example(build, "VideoTransport example"))
