"""`coart bench` runs end to end and reports every stage the targets are stated for (the
figures themselves are read from the bench, not asserted: timings belong to benchmarks). The
quick run keeps this smoke test short; the full one adds start-up and training at scale."""
import copy

import pytest

from model.bench import format_report, run_bench


@pytest.fixture(scope="module")
def quick_report():
    return run_bench(n_frames=30, sklearn_frames=5, quick=True)


def test_bench_reports_every_stage_and_the_scikit_learn_path(quick_report):
    report = quick_report
    for stage in ("led_tracking", "normalisation", "classification"):
        assert report["stages"][stage]["median_ms"] > 0
    assert report["total"]["median_ms"] > 0 and report["composite"]["median_ms"] > 0
    assert report["sklearn"]["frames"] == 5 and report["sklearn"]["regions"] == 1
    assert report["speedup_vs_sklearn"]["classification"] > 1
    assert report["training"]["calibration_frames"] > 1000 and report["training"]["seconds"] > 0
    assert report["training"]["regions"] == 1 and report["training"]["scaled"] == []
    assert report["frames"] == 30 and report["regions"] == 9 and report["lost_frames"] == 0
    assert report["offline"]["frames"] == 30 and report["offline"]["mean_ms"] > 0
    assert report["offline"]["median_ms"] > 0 and report["startup"] is None
    assert report["train_command"] is None   # the full bench only
    for case in ("tracked_frame", "reacquire_failed_dark", "reacquire_failed_one_off",
                 "lost_frame_update"):  # the failed-detection cost (issue 9)
        assert report["registration"][case]["median_ms"] > 0
    assert report["registration"]["markerless"]["median_ms"] > 0
    assert report["registration"]["markerless"]["lost_frames"] == 0
    text = format_report(report)
    assert "total analysis" in text and "scikit-learn" in text and "re-acquire, all off" in text
    assert "markerless" in text and "offline analyze, decode included" in text
    assert report["composite_1024"]["size"][1] >= 1024 and "composite 1024 px" in text


def test_the_full_report_formats_start_up_and_training_at_scale(quick_report):
    report = copy.deepcopy(quick_report)
    report["training"].update(regions=9, scaled=[{"frames": 9000, "seconds": 4.2, "peak_mb": 300.0}])
    report["startup"] = {"median_s": 0.25, "runs": 3, "first_s": 0.31}
    report["train_command"] = {"frames": 9000, "seconds": 4.5, "peak_rss_mb": 390.0}
    text = format_report(report)
    assert "coart train of a 9000-frame calibration" in text and "4.50 s, peak RSS 390 MB" in text
    report["train_command"]["peak_rss_mb"] = None   # no /proc (not Linux)
    assert "4.50 s, peak RSS n/a" in format_report(report)
    assert "training all CRs at 9000 frames: 4.20 s, peak 300 MB" in text
    assert "start-up, coart analyze of 10 frames: 0.25 s" in text and "empty cache: 0.31 s" in text
