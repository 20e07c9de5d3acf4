"""Benchmark (not a test): GUI speeds that `make test` no longer asserts (they fail on a loaded
machine), measured here with their targets.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m tests.bench_gui

- StateBars: one update + repaint (target < 1/60 s);
- PreviewPane: one new uint8 frame + repaint at 640x480 (target < 1/60 s);
- the event loop while a Worker runs numpy work: the longest gap between 10 ms ticks
  (target <= 100 ms).

The Perform page itself (>= 60 fps, no stall > 50 ms of its own, frame intervals, run-queue
waits of a loaded host told apart from the app's time) is measured by tests/bench_perform.py.
"""
from __future__ import annotations

import os
import time

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

FRAME_S = 1 / 60
MAX_GAP_MS = 100


def bench_bars() -> float:
    import numpy as np
    from widgets.state_bars import StateBars
    bars = StateBars([("CR3", (4, 6)), ("CR5", (9, 11, 13)), ("CR8", (15,))], levels=4)
    bars.resize(460, bars.sizeHint().height())
    bars.show()
    rng = np.random.default_rng(0)
    start = time.perf_counter()
    for i in range(300):
        bars.set_state(rng.random(16).astype(np.float32), [(4 + i % 3, 1 + i % 4), (9, 2), (-1, 0)])
        bars.repaint()
    return (time.perf_counter() - start) / 300


def bench_preview() -> float:
    import numpy as np
    from widgets.preview import PreviewPane
    pane = PreviewPane()
    pane.resize(640, 480)
    pane.show()
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (240, 320, 4), dtype=np.uint8) for _ in range(4)]
    start = time.perf_counter()
    for i in range(120):
        pane.set_image(frames[i % 4])
        pane.repaint()
    return (time.perf_counter() - start) / 120


def bench_worker_gap(app) -> int:
    from PySide6.QtCore import QEventLoop, QTimer
    from app.workers import Worker
    from tests.test_workers import TickGapMeter, long_numeric_job
    meter, loop = TickGapMeter(), QEventLoop()
    worker = Worker(long_numeric_job, 1.0)
    worker.signals.finished.connect(loop.quit)
    QTimer.singleShot(10_000, loop.quit)
    meter.start()
    worker.start()
    loop.exec()
    meter.stop()
    return meter.max_gap_ms


def main() -> int:
    from app.main import create_application
    app = create_application()
    bars, preview, gap = bench_bars(), bench_preview(), bench_worker_gap(app)
    ok = bars < FRAME_S and preview < FRAME_S and gap <= MAX_GAP_MS
    print(f"GUI speeds, {os.cpu_count()} cores")
    print(f"  state bars update+repaint: {bars * 1000:6.2f} ms (target < {FRAME_S * 1000:.1f})")
    print(f"  preview frame+repaint:     {preview * 1000:6.2f} ms (target < {FRAME_S * 1000:.1f})")
    print(f"  event loop gap, worker:    {gap:6d} ms (target <= {MAX_GAP_MS})")
    print(f"  targets {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
