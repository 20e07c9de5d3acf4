"""RegistrationReadout example: a markerless frame registered with confidence 0.72, a weak one
(0.31), an LED frame (status only) and a lost frame.

    python -m widgets.examples.registration_readout [--screenshot OUT.png]
"""
from PySide6 import QtWidgets

from widgets.common import run_example
from widgets.registration_readout import RegistrationReadout


def build() -> QtWidgets.QWidget:
    box = QtWidgets.QWidget()
    column = QtWidgets.QVBoxLayout(box)
    for status, confidence, method in (("tracked", 0.72, "markerless"),
                                       ("tracked", 0.31, "markerless"),
                                       ("redetected", None, "LEDs"), ("lost", 0.0, "markerless")):
        readout = RegistrationReadout()
        readout.show_registration(status, confidence, method)
        column.addWidget(readout)
    box.resize(420, 120)
    return box


if __name__ == "__main__":
    raise SystemExit(run_example(build, "RegistrationReadout example"))
