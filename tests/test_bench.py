"""`coart bench` runs end to end and reports every stage the targets are stated for (the
figures themselves are read from the bench, not asserted: timings belong to benchmarks)."""
from model.bench import format_report, run_bench


def test_bench_reports_every_stage_and_the_scikit_learn_path():
    report = run_bench(n_frames=30, sklearn_frames=5)
    for stage in ("led_tracking", "normalisation", "classification"):
        assert report["stages"][stage]["median_ms"] > 0
    assert report["total"]["median_ms"] > 0 and report["composite"]["median_ms"] > 0
    assert report["sklearn"]["frames"] == 5
    assert report["speedup_vs_sklearn"]["classification"] > 1
    assert report["training"]["calibration_frames"] > 1000 and report["training"]["seconds"] > 0
    assert report["frames"] == 30 and report["regions"] == 9 and report["lost_frames"] == 0
    for case in ("tracked_frame", "reacquire_failed_dark", "reacquire_failed_one_off",
                 "lost_frame_update"):  # the failed-detection cost (issue 9)
        assert report["registration"][case]["median_ms"] > 0
    assert report["registration"]["markerless"]["median_ms"] > 0
    assert report["registration"]["markerless"]["lost_frames"] == 0
    text = format_report(report)
    assert "total analysis" in text and "scikit-learn" in text and "re-acquire, all off" in text
    assert "markerless" in text
