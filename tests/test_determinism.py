"""The same project and video give the same bits in every run (issue 12's identity checks rest
on it): the CR feathers and the folded projections do not depend on where the heap put their
buffers (model.aligned). Before, two analyzers built one after the other in one process could
differ in the last bits of a feather, and the states CSV by 1e-4 from run to run (seen with
`coart analyze` pinned to one core, and with and without the reader thread: three different
CSVs of one video; the heap churn here did not reproduce it, so these tests guard the
property rather than replay that failure)."""
import hashlib

import numpy as np

from model.aligned import ALIGNMENT, aligned_empty


def _digest(array):
    return hashlib.sha1(np.ascontiguousarray(array).tobytes()).hexdigest()


def test_aligned_arrays_start_at_the_alignment():
    for shape, dtype in (((3, 5), np.float32), ((7,), np.uint8), ((2, 3, 4), np.float64), ((0,), np.float32)):
        a = aligned_empty(shape, dtype)
        assert a.shape == shape and a.dtype == dtype and a.flags.c_contiguous
        assert a.ctypes.data % ALIGNMENT == 0 or a.size == 0


def _heap_noise(i):
    return [np.empty(1000 + i * 3331, np.uint8), np.empty(77 + i * 13, np.float32)]


def _folding_every_build(monkeypatch):
    """Analyzers that fold their projections themselves (no per-user cache of the folds)."""
    import model.analysis
    monkeypatch.setattr(model.analysis, "cached_folds", lambda key, rows, fold: fold())


def test_feathers_are_the_same_whatever_the_heap(monkeypatch):
    """The photographed face's template: its feathers came out two ways in twelve builds."""
    _folding_every_build(monkeypatch)
    from model.regions import Template
    from tests.realface import FaceRig
    template = Template.from_dict(FaceRig().regions())
    from model.demo_project import ensure_demo_project
    from model.project import Project
    project = Project.open(ensure_demo_project(), read_only=True)
    size = tuple(template.frame_size)
    feathers, noise = set(), []
    for i in range(12):
        feathers.add(tuple(_digest(r.feather(size, 16.0)) for r in template.regions))
        noise += _heap_noise(i)
        project.analyzer()   # the heap churn of a real build between two feathers
    assert len(feathers) == 1


def test_projections_are_the_same_in_every_build(monkeypatch):
    _folding_every_build(monkeypatch)
    from model.demo_project import ensure_demo_project
    from model.project import Project
    project = Project.open(ensure_demo_project(), read_only=True)
    projections, noise = set(), []
    for i in range(8):
        analyzer = project.analyzer()
        projections.add(_digest(np.concatenate([r.projection.ravel() for r in analyzer.classifier.regions])))
        noise += _heap_noise(i)
    assert len(projections) == 1
