"""PhaseLegend: P, A and N in the timeline's band colours with their names (positive = onset,
apex = hold, negative = release), for the Labels page."""
from __future__ import annotations

from PySide6.QtWidgets import QLabel

from widgets.common import PHASE_COLOURS, PHASE_LETTERS


def phase_legend_html() -> str:
    """P, A, N in their band colours with their names (the bands carry the letters too)."""
    parts = []
    for letter, phase in PHASE_LETTERS.items():
        r, g, b = PHASE_COLOURS[phase]
        parts.append(f'<span style="background-color: rgb({r},{g},{b}); color: white;">'
                     f'&nbsp;<b>{letter}</b>&nbsp;</span>&nbsp;{phase}')
    return "&nbsp;&nbsp;".join(parts)


class PhaseLegend(QLabel):
    def __init__(self, parent=None):
        super().__init__(phase_legend_html(), parent)
        self.setObjectName("phaseLegend")
        self.setToolTip("Keys P, A, N start that phase of the chosen gesture at the playhead")
