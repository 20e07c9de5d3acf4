"""CalibrationPrompt example: the third smile of six, holding, 1.4 s left.

    python -m widgets.examples.calibration_prompt [--screenshot OUT.png]
"""
from model.calibration import calibration_script
from widgets.calibration_prompt import CalibrationPrompt
from widgets.common import run_example


def build() -> CalibrationPrompt:
    script = calibration_script(30.0, 6)
    prompt = next(p for p in script if p.gesture is not None)
    widget = CalibrationPrompt()
    widget.show_prompt(prompt, 1.4)
    widget.resize(640, 140)
    return widget


if __name__ == "__main__":
    raise SystemExit(run_example(build, "CalibrationPrompt example"))
