"""ImageView example: the sample face with the smile difference image as a faded overlay.

    python -m widgets.examples.image_view [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.examples.sample_data import difference, face
from widgets.image_view import ImageView


def build() -> ImageView:
    view = ImageView(face())
    view.set_overlay(difference(), opacity=0.8)
    view.imageClicked.connect(lambda x, y: print(f"clicked image at ({x:.1f}, {y:.1f})"))
    view.resize(640, 480)
    return view


if __name__ == "__main__":
    raise SystemExit(run_example(build, "ImageView example"))
