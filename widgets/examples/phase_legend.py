"""PhaseLegend example: the P / A / N legend of the Labels page's timeline.

    python -m widgets.examples.phase_legend [--screenshot OUT.png]
"""
from widgets.common import run_example
from widgets.phase_legend import PhaseLegend


def build() -> PhaseLegend:
    legend = PhaseLegend()
    legend.resize(320, 24)
    return legend


if __name__ == "__main__":
    raise SystemExit(run_example(build, "PhaseLegend example"))
