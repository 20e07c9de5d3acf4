"""SourceBar example: the Capture page's source buttons; choices are printed.

    python -m widgets.examples.source_bar [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.source_bar import SourceBar


def build() -> SourceBar:
    bar = SourceBar()
    bar.set_source_text("session video: session.mp4")
    bar.project_video_requested.connect(lambda: print("session video"))
    bar.path_chosen.connect(lambda path: print("open", path))
    bar.camera_requested.connect(lambda index: print("camera", index))
    bar.resize(760, 36)
    return bar


if __name__ == "__main__":
    raise SystemExit(run_example(build, "SourceBar example"))
