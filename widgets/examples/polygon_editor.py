"""PolygonEditor example: two CR polygons over the sample face; press D to draw a new one.

    python -m widgets.examples.polygon_editor [--screenshot OUT.png]
"""
import numpy as np
from PySide6 import QtGui

from widgets.common import run_example
from widgets.examples.sample_data import difference, face
from widgets.polygon_editor import PolygonEditor


def build() -> PolygonEditor:
    editor = PolygonEditor(face())
    editor.set_overlay(difference(), opacity=0.6)
    editor.set_polygons([
        ("CR5", np.array([[112, 160], [158, 165], [158, 200], [116, 198]], float)),
        ("CR6", np.array([[162, 165], [208, 160], [204, 198], [162, 200]], float)),
    ])
    editor.set_selected_index(1)
    editor.polygonAdded.connect(lambda name, pts: print("added", name, pts.round(1).tolist()))
    editor.polygonChanged.connect(lambda i, old, new: print("changed", i, new.round(1).tolist()))
    editor.polygonRemoved.connect(lambda i, name, pts: print("removed", i, name))
    QtGui.QShortcut(QtGui.QKeySequence("D"), editor, activated=lambda: editor.start_drawing())
    editor.resize(640, 480)
    return editor


if __name__ == "__main__":
    raise SystemExit(run_example(build, "PolygonEditor example (D: draw)"))
