"""Run: python -m widgets.examples.state_bars [--screenshot OUT.png] — the nine default CRs'
bars fed with a synthetic performance at 60 fps."""
import math
import sys

import numpy as np
from PySide6.QtCore import QElapsedTimer, QTimer
from PySide6.QtWidgets import QWidget

from model.catalogue import DEFAULT_REGION_TITLES, MUSCLES, N_MUSCLES
from widgets.common import run_example
from widgets.state_bars import StateBars

LEVELS = 4


def default_regions() -> list[tuple[str, tuple[int, ...]]]:
    return [(name, tuple(m.id for m in MUSCLES if m.default_region == name))
            for name in DEFAULT_REGION_TITLES]


def synthetic_frame(regions, t: float) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Each CR cycles through its muscles, each rising and falling over two seconds."""
    state = np.zeros(N_MUSCLES, np.float32)
    region_states = []
    for index, (_, muscles) in enumerate(regions):
        phase = t / 2.0 + index * 0.37
        muscle = muscles[int(phase) % len(muscles)]
        intensity = max(0.0, math.sin(math.pi * (phase % 1.0)) * 1.2 - 0.2)
        if intensity <= 0:
            region_states.append((-1, 0))
            continue
        state[muscle] = min(intensity, 1.0)
        region_states.append((muscle, min(LEVELS, max(1, math.ceil(state[muscle] * LEVELS)))))
    return state, region_states


def build() -> QWidget:
    regions = default_regions()
    bars = StateBars(regions, levels=LEVELS)
    bars.resize(480, bars.sizeHint().height())
    clock = QElapsedTimer()
    clock.start()
    timer = QTimer(bars)
    timer.setInterval(16)
    timer.timeout.connect(lambda: bars.set_state(*synthetic_frame(regions, clock.elapsed() / 1000 + 1.3)))
    timer.start()
    bars.set_state(*synthetic_frame(regions, 1.3))
    return bars


if __name__ == "__main__":
    sys.exit(run_example(build, "StateBars example"))
