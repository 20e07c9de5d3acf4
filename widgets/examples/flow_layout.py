"""FlowLayout example: a control bar of groups that wraps onto a second row when narrow.

    python -m widgets.examples.flow_layout [--screenshot OUT.png]
"""
from PySide6.QtWidgets import QCheckBox, QComboBox, QLabel, QPushButton, QWidget

from widgets.common import run_example
from widgets.flow_layout import FlowLayout, row_widget


def build() -> QWidget:
    bar = QWidget()
    flow = FlowLayout(bar, spacing=10)
    source = QComboBox()
    source.addItems(["Demo performance", "Video file", "Camera"])
    character = QComboBox()
    character.addItems(["pip", "actor"])
    for group in ((QLabel("Source"), source), (QPushButton("▶ Play"),),
                  (QLabel("Character"), character), (QPushButton("● Record"), QCheckBox("with frames")),
                  (QCheckBox("OSC out"), QPushButton("Output window"))):
        flow.addWidget(row_widget(group))
    bar.resize(420, flow.heightForWidth(420))
    return bar


if __name__ == "__main__":
    raise SystemExit(run_example(build, "FlowLayout example"))
