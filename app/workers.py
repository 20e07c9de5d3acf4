"""Run long model functions off the GUI thread (superqt-style workers on QThreadPool).

A model function takes keyword-only `progress(fraction, text)` and `cancel() -> bool` callbacks
(docs/ARCHITECTURE.md). `Worker` supplies both: progress becomes a throttled Qt signal (a model
reporting every frame must not flood the GUI's event queue), cancel reads a flag the GUI sets.
A function that stops with `CancelledError` is reported through `cancelled`, not `errored`.

    worker = Worker(project.train, method="ica")
    worker.signals.progress.connect(bar.set_progress)
    worker.signals.returned.connect(on_done)
    worker.start()
    ...
    worker.cancel()
"""
from __future__ import annotations

import functools
import os
import threading
import time
from typing import Any, Callable

from PySide6.QtCore import QObject, QRunnable, Qt, QThreadPool, Signal, Slot
from PySide6.QtWidgets import QProgressDialog, QWidget
from shiboken6 import isValid
from threadpoolctl import threadpool_limits

from model.errors import CancelledError

# Emitting faster than this only queues paint work the user cannot see.
PROGRESS_INTERVAL_S = 0.03


def while_alive(owner: QObject, slot: Callable[..., Any]) -> Callable[..., None]:
    """`slot` for a worker's signal, called only while `owner` (the page or window that started
    the worker) still exists: a lambda slot is not disconnected when its owner is deleted, and
    a result arriving after a page closed would touch deleted widgets."""
    def deliver(*args: Any) -> None:
        if isValid(owner):
            slot(*args)
    return deliver


@functools.cache
def leave_a_core_for_the_gui() -> None:
    """Cap BLAS/OpenMP threads at one fewer than the cores, once per process. With a thread on
    every core, BLAS spin-waits starve the GUI thread: on 2 cores a worker's numpy loop stalled
    the event loop for 260 ms; capped, the longest gap stays under 100 ms."""
    threadpool_limits(limits=max(1, (os.cpu_count() or 2) - 1))


class WorkerSignals(QObject):
    """Signals of one Worker; they live in the thread that created the worker (the GUI thread),
    so connected slots run there (queued connections)."""
    started = Signal()
    progress = Signal(float, str)
    returned = Signal(object)
    errored = Signal(object)      # the exception instance
    cancelled = Signal()
    finished = Signal()           # always last, whatever the outcome


class Worker(QRunnable):
    """One call of `fn(*args, progress=..., cancel=..., **kwargs)` on a thread pool.

    Pass `callbacks=False` for a function that takes no progress/cancel keywords."""

    # Workers in flight: QRunnable wrappers must outlive their run() on the pool thread.
    _running: set["Worker"] = set()

    def __init__(self, fn: Callable[..., Any], *args: Any, callbacks: bool = True, **kwargs: Any):
        super().__init__()
        self.setAutoDelete(False)
        self.signals = WorkerSignals()
        self._fn = fn
        self._args = args
        self._kwargs = kwargs
        self._callbacks = callbacks
        self._cancel_requested = threading.Event()
        self._last_progress_time = 0.0
        self.signals.finished.connect(self._forget)

    # -- GUI side ---------------------------------------------------------------------------
    def start(self, pool: QThreadPool | None = None) -> "Worker":
        leave_a_core_for_the_gui()
        Worker._running.add(self)
        (pool or QThreadPool.globalInstance()).start(self)
        return self

    def cancel(self) -> None:
        """Ask the function to stop at its next `cancel()` check."""
        self._cancel_requested.set()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel_requested.is_set()

    @Slot()
    def _forget(self) -> None:
        Worker._running.discard(self)

    @classmethod
    def running_count(cls) -> int:
        return len(cls._running)

    @classmethod
    def stop_all(cls, pool: QThreadPool | None = None, timeout_ms: int = 10_000) -> bool:
        """At shutdown: ask every running worker to cancel and wait for the pool to drain, so
        no thread outlives the objects its signals belong to. False if one did not stop."""
        for worker in list(cls._running):
            worker.cancel()
        return (pool or QThreadPool.globalInstance()).waitForDone(timeout_ms)

    # -- pool thread side -------------------------------------------------------------------
    def _report_progress(self, fraction: float, text: str = "") -> None:
        now = time.monotonic()
        if fraction < 1.0 and now - self._last_progress_time < PROGRESS_INTERVAL_S:
            return
        self._last_progress_time = now
        self.signals.progress.emit(float(fraction), str(text))

    def _is_cancelled(self) -> bool:
        return self._cancel_requested.is_set()

    def run(self) -> None:
        self.signals.started.emit()
        kwargs = dict(self._kwargs)
        if self._callbacks:
            kwargs.update(progress=self._report_progress, cancel=self._is_cancelled)
        try:
            result = self._fn(*self._args, **kwargs)
        except CancelledError:
            self.signals.cancelled.emit()
        except Exception as err:  # reported to the GUI, which decides how to show it
            self.signals.errored.emit(err)
        else:  # finished despite a late cancel request: the work is done, report it as such
            self.signals.returned.emit(result)
        finally:
            self.signals.finished.emit()


class ProgressDialog(QProgressDialog):
    """A window-modal progress dialog bound to one worker: shows its progress and text, and its
    Cancel button asks the worker to stop. The event loop keeps running underneath."""

    STEPS = 1000

    def __init__(self, worker: Worker, title: str, parent: QWidget | None = None):
        super().__init__(title, "Cancel", 0, self.STEPS, parent)
        self.setWindowTitle(title)
        self.setWindowModality(Qt.WindowModality.WindowModal if parent else
                               Qt.WindowModality.ApplicationModal)
        self.setMinimumDuration(300)      # quick jobs finish without a flash of dialog
        self.setMinimumWidth(380)
        self.setAutoClose(False)
        self.setAutoReset(False)
        self.setValue(0)
        self._title = title
        self.worker = worker
        self.canceled.connect(self._on_cancel_clicked)
        worker.signals.progress.connect(self.show_progress)
        worker.signals.finished.connect(self._on_worker_finished)

    @Slot(float, str)
    def show_progress(self, fraction: float, text: str) -> None:
        self.setValue(int(round(min(max(fraction, 0.0), 1.0) * self.STEPS)))
        if text:
            self.setLabelText(f"{self._title}\n{text}")

    @Slot()
    def _on_worker_finished(self) -> None:
        self.canceled.disconnect(self._on_cancel_clicked)  # closing emits `canceled` too
        self.close()

    @Slot()
    def _on_cancel_clicked(self) -> None:
        self.setLabelText(f"{self._title}\nCancelling…")
        self.worker.cancel()


def run_with_progress(worker: Worker, title: str, parent: QWidget | None = None) -> ProgressDialog:
    """Start `worker` with a ProgressDialog; connect to worker.signals for the outcome."""
    dialog = ProgressDialog(worker, title, parent)
    worker.start()
    return dialog
