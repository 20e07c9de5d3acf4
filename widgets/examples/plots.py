"""Plots example: a confusion heat map and a signature scatter for one CR (smile/cheek/frown).

    python -m widgets.examples.plots [--screenshot OUT.png]
"""
import numpy as np
from PySide6 import QtWidgets

from widgets.common import run_example
from widgets.plots import ConfusionHeatmap, SignatureScatter, project_2d

STATES = ["neutral", "zyg 0.5", "zyg 1.0", "ris 0.5", "ris 1.0", "tri 0.5", "tri 1.0"]


def sample_signatures(rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit signatures in 6-D: neutral near one direction, each muscle along its own."""
    muscle = np.repeat([-1, 9, 11, 13], 30)
    intensity = np.where(muscle < 0, 0.0, np.tile(np.linspace(1 / 30, 1, 30), 4))
    axes = {-1: 0, 9: 1, 11: 2, 13: 3}
    x = rng.normal(0, 0.15, (len(muscle), 6))
    x[:, 0] += 1.0
    x[np.arange(len(muscle)), [axes[m] for m in muscle]] += 2.5 * intensity
    return x / np.linalg.norm(x, axis=1, keepdims=True), muscle, intensity


def build() -> QtWidgets.QWidget:
    rng = np.random.default_rng(2)
    confusion = np.diag([40, 18, 20, 15, 19, 17, 20]) + rng.integers(0, 3, (7, 7)) * (
        rng.random((7, 7)) < 0.3)
    heatmap = ConfusionHeatmap(confusion, STATES)
    heatmap.cellClicked.connect(lambda i, j: print(f"true {STATES[i]} -> predicted {STATES[j]}"))
    signatures, muscle, intensity = sample_signatures(rng)
    scatter = SignatureScatter(project_2d(signatures), muscle, intensity)
    scatter.pointClicked.connect(lambda i: print("sample", i))
    pane = QtWidgets.QWidget()
    layout = QtWidgets.QHBoxLayout(pane)
    layout.addWidget(heatmap)
    layout.addWidget(scatter)
    pane.resize(1000, 420)
    return pane


if __name__ == "__main__":
    raise SystemExit(run_example(build, "Plots example"))
