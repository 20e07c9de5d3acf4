"""RegistrationPanel example: a markerless project, its current frame tracked with confidence
0.81 and the whole video tracked; a chosen method is printed and shown.

    python -m widgets.examples.registration_panel [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.registration_panel import RegistrationPanel


def build() -> RegistrationPanel:
    panel = RegistrationPanel()
    panel.show_method("markerless")
    panel.readout.show_registration("tracked", 0.81, "markerless")
    panel.set_progress(1.0)
    panel.set_summary("597 tracked, 3 lost; 12 with a low confidence")
    panel.method_chosen.connect(lambda m: (print("method", m), panel.show_method(m)))
    panel.track_requested.connect(lambda: print("track"))
    panel.resize(310, 220)
    return panel


if __name__ == "__main__":
    raise SystemExit(run_example(build, "RegistrationPanel example"))
