"""LedParamsPanel example: default LED parameters on a frame whose automatic threshold is 231;
every requested change is printed and shown (as the Capture page would after its undo step).

    python -m widgets.examples.led_params_panel [--screenshot OUT.png]
"""
from model.leds import LedParams
from widgets.common import run_example
from widgets.led_params_panel import LedParamsPanel


def build() -> LedParamsPanel:
    panel = LedParamsPanel()
    panel.show_params(LedParams(), frame_threshold=231)
    panel.show_feedback("Threshold 231 (automatic, first try): 5 bright blobs, 4 within the LED "
                        "size range. LEDs found.")

    def accept(params, text, key):
        print(text, key)
        panel.show_params(params, 231)
    panel.params_edited.connect(accept)
    panel.seed_requested.connect(lambda: print("seed"))
    panel.resize(310, 300)
    return panel


if __name__ == "__main__":
    raise SystemExit(run_example(build, "LedParamsPanel example"))
