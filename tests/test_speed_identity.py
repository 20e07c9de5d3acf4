"""The offline fast path gives the states of frame-at-a-time analysis: classification in
batches (Analyzer.iter_analysis) changes how fast, never what (issue 12)."""
import math

import numpy as np
import pytest

from model.analysis import Analyzer, Stabiliser
from model.bench import _load_frames, _without_leds
from model.demo import ensure_demo
from model.demo_project import ensure_demo_project
from model.project import Project
from model.registration import fill_gaps_stream


@pytest.fixture(scope="module")
def demo():
    project = Project.open(ensure_demo_project())
    frames = _load_frames(ensure_demo().performance_video, 150, tuple(project.template.frame_size))
    analyzer = project.analyzer()
    points = [analyzer.registrar.update(img, i).points for i, img in enumerate(frames)]
    assert all(p is not None for p in points)
    frames = frames.copy()
    # A short gap (interpolated), a long one (lost, held) and a lost frame inside a batch.
    for i in (20, 21, *range(60, 75), 101):
        frames[i] = _without_leds(frames[i], points[i])
    return project, frames


def frame_at_a_time(analyzer: Analyzer, frames) -> list:
    """The reference: registration, gap filling, then analyze_registered one frame at a time."""
    analyzer.reset()
    registered = (((i, img), analyzer.registrar.update(img, i)) for i, img in enumerate(frames))
    return [analyzer.analyze_registered(img, i, reg)
            for (i, img), reg in fill_gaps_stream(registered, analyzer.max_gap)]


def assert_same_results(batched, single):
    assert [r.index for r in batched] == [r.index for r in single]
    assert [r.led_status for r in batched] == [r.led_status for r in single]
    for b, s in zip(batched, single):
        np.testing.assert_allclose(b.state, s.state, atol=1e-5, rtol=0)
        assert [x.muscle for x in b.regions.values()] == [x.muscle for x in s.regions.values()]
        for x, y in zip(b.regions.values(), s.regions.values()):
            # Squared: near an exact match sqrt(2 - 2 s) magnifies the float32 rounding of s.
            assert (math.isnan(x.distance) and math.isnan(y.distance)) or abs(x.distance ** 2 - y.distance ** 2) < 1e-6
        assert (b.points is None) == (s.points is None)
        if b.points is not None:
            assert np.array_equal(b.points, s.points)


@pytest.mark.parametrize("batch", [1, 7, 16, 64])
def test_batched_offline_analysis_equals_frame_at_a_time(demo, batch):
    project, frames = demo
    analyzer = project.analyzer()
    single = frame_at_a_time(analyzer, frames)
    assert {r.led_status for r in single} >= {"tracked", "interpolated", "lost"}
    assert len({tuple(r.state) for r in single}) > 10   # the performance moves
    analyzer.reset()
    batched = [r for _, r in analyzer.iter_analysis(iter(frames), batch=batch)]
    assert_same_results(batched, single)


@pytest.mark.parametrize("option", ["neutral_median", "stabiliser"])
def test_batched_analysis_keeps_the_temporal_options(demo, option):
    project, frames = demo
    analyzer = project.analyzer()
    if option == "neutral_median":
        from model.analysis import NeutralMedian
        analyzer.median = NeutralMedian(len(analyzer.region_names))
    else:
        analyzer.stabiliser = Stabiliser(hold_frames=3, margin=0.02, smoothing=0.3)
    single = frame_at_a_time(analyzer, frames)
    analyzer.reset()
    batched = analyzer.analyze_source(frames)
    assert_same_results(batched, single)

