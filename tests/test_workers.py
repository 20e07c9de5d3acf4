"""Background workers: the GUI thread keeps answering while a long model function runs, Cancel
stops it and is reported as cancelled, errors arrive as errors."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QElapsedTimer, Qt, QTimer
from PySide6.QtWidgets import QPushButton

from app.workers import ProgressDialog, Worker, run_with_progress
from model.errors import CancelledError, TrainingError

pytestmark = pytest.mark.gui
ROOT = Path(__file__).resolve().parents[1]


def long_numeric_job(seconds: float, *, progress=None, cancel=None) -> float:
    """Stands in for a model function: numpy work in small steps, reporting and checking cancel
    between steps, as the engine's long functions do."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((120, 120))
    total = 0.0
    t0 = time.monotonic()
    while (elapsed := time.monotonic() - t0) < seconds:
        if cancel and cancel():
            raise CancelledError("long_numeric_job cancelled")
        total += float(np.linalg.svd(a, compute_uv=False)[0])
        if progress:
            progress(min(elapsed / seconds, 1.0), f"step {elapsed:.2f} s")
    if progress:
        progress(1.0, "done")
    return total


def failing_job(*, progress=None, cancel=None):
    raise TrainingError("CR5: no positive frames")


class TickGapMeter:
    """A 10 ms QTimer on the GUI thread; records the largest gap between its ticks."""

    def __init__(self):
        self.timer = QTimer()
        self.timer.setInterval(10)
        self.clock = QElapsedTimer()
        self.ticks = 0
        self.max_gap_ms = 0
        self.timer.timeout.connect(self._tick)

    def start(self):
        self.clock.start()
        self.timer.start()

    def _tick(self):
        self.max_gap_ms = max(self.max_gap_ms, self.clock.restart())
        self.ticks += 1

    def stop(self):
        self.timer.stop()


MEASURE_IN_A_FRESH_PROCESS = r"""
import json, sys
from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QApplication
from app.workers import Worker
from tests.test_workers import TickGapMeter, long_numeric_job
app = QApplication([])
meter, loop, out = TickGapMeter(), QEventLoop(), {}
worker = Worker(long_numeric_job, 0.8)
worker.signals.progress.connect(lambda f, t: out.setdefault("progress", []).append(f))
worker.signals.returned.connect(lambda value: out.update(value=value))
worker.signals.finished.connect(loop.quit)
QTimer.singleShot(10_000, loop.quit)
meter.start()
worker.start()
loop.exec()
meter.stop()
print(json.dumps({**out, "ticks": meter.ticks, "max_gap_ms": meter.max_gap_ms}))
"""


def test_event_loop_keeps_answering_while_worker_runs():
    # Measured in a fresh interpreter: in a long test session, garbage and threads other tests
    # left behind make pauses of their own that say nothing about the worker.
    out = subprocess.run([sys.executable, "-c", MEASURE_IN_A_FRESH_PROCESS], cwd=ROOT,
                         capture_output=True, text=True, timeout=120,
                         env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["value"] > 0
    # The loop answered while the worker ran (how promptly is load-sensitive: tests/bench_gui.py).
    assert result["ticks"] >= 3, f"only {result['ticks']} ticks while the worker ran"
    progress_seen = result["progress"]
    assert progress_seen and progress_seen[-1] == 1.0
    # throttled: a handful of updates, not one per step
    assert len(progress_seen) < 0.8 / 0.03 + 5


def test_cancel_stops_the_worker_and_reports_cancelled_not_error(qtbot):
    worker = Worker(long_numeric_job, 30.0)
    errors, returns = [], []
    worker.signals.errored.connect(errors.append)
    worker.signals.returned.connect(returns.append)
    with qtbot.waitSignal(worker.signals.started, timeout=5000):
        worker.start()
    with qtbot.waitSignals([worker.signals.cancelled, worker.signals.finished], timeout=5000):
        QTimer.singleShot(100, worker.cancel)
    assert not errors and not returns


def test_model_error_is_reported_through_errored(qtbot):
    worker = Worker(failing_job)
    with qtbot.waitSignal(worker.signals.errored, timeout=5000) as errored:
        worker.start()
    assert isinstance(errored.args[0], TrainingError)
    assert "CR5" in str(errored.args[0])


def test_progress_dialog_cancel_button_cancels_the_worker(qtbot):
    meter = TickGapMeter()
    worker = Worker(long_numeric_job, 30.0)
    dialog = run_with_progress(worker, "Training")
    qtbot.addWidget(dialog)
    meter.start()
    qtbot.waitUntil(lambda: dialog.isVisible() and dialog.value() > 0, timeout=5000)
    assert isinstance(dialog, ProgressDialog)
    with qtbot.waitSignal(worker.signals.cancelled, timeout=5000):
        qtbot.mouseClick(dialog.findChild(QPushButton), Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: not dialog.isVisible(), timeout=2000)
    meter.stop()
    assert worker.cancel_requested and meter.ticks > 0   # the loop ran while the dialog was up


def test_stop_all_cancels_running_workers_and_waits_for_them(qtbot):
    workers = [Worker(long_numeric_job, 30.0) for _ in range(2)]
    for worker in workers:
        with qtbot.waitSignal(worker.signals.started, timeout=5000):
            worker.start()
    assert Worker.running_count() == 2
    assert Worker.stop_all(timeout_ms=5000)
    assert all(worker.cancel_requested for worker in workers)
    qtbot.waitUntil(lambda: Worker.running_count() == 0, timeout=2000)  # finished delivered


def test_a_result_after_its_owner_is_deleted_is_dropped(qtbot):
    # A page closed while its worker ran must not receive the result (its widgets are gone).
    from PySide6.QtWidgets import QWidget
    from shiboken6 import delete
    from app.workers import while_alive
    owner, calls = QWidget(), []
    slot = while_alive(owner, lambda value: calls.append(value))
    slot(1)
    delete(owner)
    slot(2)
    assert calls == [1]
