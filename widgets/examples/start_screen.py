"""StartScreen example: the buttons, the walkthrough links and a recent project (the demo's
folder, if it has been built; else the list says there are none).

    python -m widgets.examples.start_screen [--screenshot OUT.png]
"""
from pathlib import Path

from widgets.common import run_example
from widgets.start_screen import StartScreen

DEMO = Path.home() / ".cache" / "coart-studio" / "demo-v2" / "demo.coart"


def build() -> StartScreen:
    screen = StartScreen()
    screen.set_recent([str(DEMO)])
    screen.recent_chosen.connect(lambda path: print(f"open {path}"))
    screen.new_requested.connect(lambda: print("new project"))
    screen.resize(900, 560)
    return screen


if __name__ == "__main__":
    raise SystemExit(run_example(build, "StartScreen example"))
