"""ConfusionHeatmap and SignatureScatter."""
import numpy as np
import pytest
from PySide6 import QtCore

from widgets.plots import ConfusionHeatmap, SignatureScatter, project_2d

pytestmark = pytest.mark.gui
LEFT = QtCore.Qt.MouseButton.LeftButton


def shown(qtbot, w):
    w.resize(500, 400)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    return w


def view_point(w, x, y):
    vb = w.plotItem.getViewBox()
    return w.mapFromScene(vb.mapViewToScene(QtCore.QPointF(x, y)))


def test_heatmap_row_normalises_and_reports_clicked_cell(qtbot):
    counts = np.array([[8, 2, 0], [0, 5, 5], [0, 0, 0]])
    heat = shown(qtbot, ConfusionHeatmap(counts, ["neutral", "a", "b"]))
    np.testing.assert_allclose(heat.image.image, [[0.8, 0.2, 0], [0, 0.5, 0.5], [0, 0, 0]])
    assert heat.accuracy() == pytest.approx(13 / 20)
    assert sorted(t.toPlainText() for t in heat._texts) == ["2", "5", "5", "8"]
    with qtbot.waitSignal(heat.cellClicked) as blocker:
        qtbot.mouseClick(heat.viewport(), LEFT, pos=view_point(heat, 2, 1))
    assert blocker.args == [1, 2]


def test_heatmap_refuses_mismatched_labels():
    with pytest.raises(ValueError, match="labels"):
        ConfusionHeatmap(np.eye(3), ["a", "b"])


def test_scatter_colours_by_muscle_and_sizes_by_intensity(qtbot):
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]])
    scatter = shown(qtbot, SignatureScatter(pts, [-1, 9, 9], [0.0, 0.5, 1.0]))
    sizes = scatter.scatter.data["size"]
    assert sizes[0] < sizes[1] < sizes[2]
    brushes = [b.color().getRgb()[:3] for b in scatter.scatter.data["brush"]]
    assert brushes[1] == brushes[2] != brushes[0]
    assert len(scatter.legend.items) == 2
    with qtbot.waitSignal(scatter.pointClicked) as blocker:
        qtbot.mouseClick(scatter.viewport(), LEFT, pos=view_point(scatter, 2.0, 0.5))
    assert blocker.args == [2]


def test_project_2d_keeps_the_main_spread():
    rng = np.random.default_rng(0)
    x = np.c_[rng.normal(0, 5, 50), rng.normal(0, 0.01, (50, 3))]
    coords = project_2d(x)
    assert coords.shape == (50, 2)
    assert abs(np.corrcoef(coords[:, 0], x[:, 0])[0, 1]) > 0.99
    assert project_2d(x[:, :1]).shape == (50, 2)
