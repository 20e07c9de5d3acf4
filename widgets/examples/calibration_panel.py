"""CalibrationPanel example: a camera is open, the session can start; clicks are printed.

    python -m widgets.examples.calibration_panel [--screenshot OUT.png]
"""
from widgets.calibration_panel import CalibrationPanel
from widgets.common import run_example


def build() -> CalibrationPanel:
    panel = CalibrationPanel()
    panel.set_live(True, True)
    panel.start_requested.connect(lambda: print("start", panel.takes_per_gesture(), "takes"))
    panel.stop_requested.connect(lambda: print("stop"))
    panel.resize(310, 150)
    return panel


if __name__ == "__main__":
    raise SystemExit(run_example(build, "CalibrationPanel example"))
