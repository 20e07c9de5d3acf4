"""Benchmark (not a test): the Perform page offscreen on the demo performance.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m tests.bench_perform [--seconds 10] [--speed max|1]

Plays the demo performance through the real page (analysis + compositing in the live thread,
every pane updated in the GUI thread) in a MainWindow, and measures:
- frames shown per second: results the GUI put on screen (the character pane's paint count,
  and the page's own count of displayed results),
- the longest stall of the GUI thread: the largest gap between ticks of a 10 ms QTimer, minus
  its 10 ms period; and of each gap, the part the GUI thread spent waiting for a core (its
  run-queue wait from /proc/thread-self/schedstat, a loaded host's doing) apart from the rest
  (the app's own: its work, or waiting for the GIL or a lock), so the stall "of its own" is the
  gap minus the period minus that wait; the GUI thread's CPU time in the worst gap beside it;
- the intervals between frames shown (median, 99th percentile, longest).
Targets: >= 60 fps shown as fast as possible (>= 95 % of the video's fps when paced at 1x), no
stall over 50 ms. Uses the cached demo project (built on first use).
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

TICK_MS = 10
SCHEDSTAT = Path("/proc/thread-self/schedstat")


def process_run_queue_wait_s() -> float:
    """Run-queue waits of all the process's threads so far (Linux), 0 elsewhere: a thread that
    holds the GIL while it waits for a core stalls the GUI thread too."""
    total = 0
    for stat in Path("/proc/self/task").glob("*/schedstat"):
        try:
            total += int(stat.read_text().split()[1])
        except (OSError, IndexError, ValueError):
            continue
    return total / 1e9


def run_queue_wait_s() -> float:
    """The calling thread's total wait on a run queue so far (Linux schedstat), 0 elsewhere."""
    try:
        return int(SCHEDSTAT.read_text().split()[1]) / 1e9
    except (OSError, IndexError, ValueError):
        return 0.0
TARGET_FPS = 60.0
TARGET_STALL_MS = 50.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--speed", choices=("max", "1"), default="max",
                        help="max: as fast as the analysis goes; 1: paced at the video's fps")
    args = parser.parse_args()

    from PySide6.QtCore import QTimer
    from app.main import create_application
    from app.pages import Page
    from app.pages.perform import PerformPage
    from app.window import MainWindow
    from model.demo_project import ensure_demo_project
    from model.project import Project
    from model.settings import AppSettings

    app = create_application()
    work = Path(tempfile.mkdtemp(prefix="coart-bench-perform-"))
    try:
        shutil.copytree(ensure_demo_project(), work / "demo.coart")
        window = MainWindow(AppSettings(autosave_interval_s=0),
                            page_factory=lambda key: PerformPage() if key == "perform" else Page())
        window.resize(1280, 800)
        window.show()
        window.set_project(Project.open(work / "demo.coart"))
        window.show_page("perform")
        page = window.pages["perform"]
        page.set_speed(None if args.speed == "max" else 1.0)

        gaps: list[float] = []
        waits: list[float] = []      # of each gap, the GUI thread's run-queue wait
        cpus: list[float] = []       # of each gap, the GUI thread's CPU time
        all_waits: list[float] = []  # of each gap, every thread's run-queue waits summed

        def stamp() -> list[float]:
            return [time.perf_counter(), run_queue_wait_s(), time.thread_time(),
                    process_run_queue_wait_s()]
        last = stamp()

        def tick() -> None:
            now = stamp()
            gaps.append(now[0] - last[0])
            waits.append(now[1] - last[1])
            cpus.append(now[2] - last[2])
            all_waits.append(now[3] - last[3])
            last[:] = now

        timer = QTimer()
        timer.setInterval(TICK_MS)
        timer.timeout.connect(tick)
        page.play()
        # Warm-up: the live thread opens the video and builds the analyzer.
        end_warmup = time.perf_counter() + 1.0
        while time.perf_counter() < end_warmup:
            app.processEvents()
        shown0, processed0 = page.frames_shown, page.live.processed
        skipped0 = page.live.skipped
        painted0 = page.character_pane._painted_generation
        latencies, shown_at, seen = [], [], page.frames_shown
        timer.start()
        last[:] = stamp()
        start = last[0]
        while time.perf_counter() - start < args.seconds:
            app.processEvents()
            latencies.append(page.last_latency_ms)
            if page.frames_shown != seen:
                seen = page.frames_shown
                shown_at.append(time.perf_counter())
        elapsed = time.perf_counter() - start
        timer.stop()
        shown = page.frames_shown - shown0
        painted = page.character_pane._painted_generation - painted0
        processed = page.live.processed - processed0
        skipped = page.live.skipped - skipped0
        video_fps = page.live.feed.fps
        page.stop()
    finally:
        shutil.rmtree(work, ignore_errors=True)

    stall_ms = max(0.0, (max(gaps) - TICK_MS / 1000.0) * 1000.0) if gaps else float("nan")
    # The stall of the app's own: each gap less the period and the GUI thread's run-queue wait.
    own = [max(0.0, g - TICK_MS / 1000.0 - w) * 1000.0 for g, w in zip(gaps, waits)]
    own_ms = max(own) if own else float("nan")
    # Less also the other threads' waits (one holding the GIL while waiting blocks the GUI).
    own_all = [max(0.0, g - TICK_MS / 1000.0 - min(max(w, a), g)) * 1000.0
               for g, w, a in zip(gaps, waits, all_waits)]
    worst = max(range(len(gaps)), key=gaps.__getitem__) if gaps else None
    intervals = sorted(b - a for a, b in zip(shown_at, shown_at[1:]))
    shown_fps, painted_fps = shown / elapsed, painted / elapsed
    print(f"perform page, demo performance, speed {args.speed}, {elapsed:.1f} s, "
          f"{os.cpu_count()} cores")
    print(f"  analysed+composited: {processed / elapsed:6.1f} fps ({processed} frames, "
          f"{skipped} skipped as late)")
    print(f"  results shown:       {shown_fps:6.1f} fps ({shown} frames)")
    print(f"  character painted:   {painted_fps:6.1f} fps")
    print(f"  latency read->shown: median {sorted(latencies)[len(latencies) // 2]:.1f} ms")
    print(f"  GUI stall (10 ms timer): longest gap {max(gaps) * 1000:.1f} ms -> stall "
          f"{stall_ms:.1f} ms; {sum(g > 0.06 for g in gaps)} gaps over 60 ms of {len(gaps)}")
    if worst is not None:
        print(f"    worst gap: {waits[worst] * 1000:.1f} ms waiting for a core (run queue), "
              f"{cpus[worst] * 1000:.1f} ms GUI-thread CPU; total run-queue wait "
              f"{sum(waits):.2f} s of {elapsed:.1f} s")
    print(f"  stall of its own (gap - period - run-queue wait): longest {own_ms:.1f} ms; "
          f"{sum(o > TARGET_STALL_MS for o in own)} over {TARGET_STALL_MS:.0f} ms")
    if own:
        j = max(range(len(own)), key=own.__getitem__)
        print(f"    that gap: {gaps[j] * 1000:.1f} ms, {waits[j] * 1000:.1f} ms run-queue wait, "
              f"{cpus[j] * 1000:.1f} ms GUI-thread CPU (the rest: blocked, e.g. on the GIL); "
              f"all threads' run-queue waits in it {all_waits[j] * 1000:.1f} ms")
        print(f"  less every thread's run-queue wait too: longest {max(own_all):.1f} ms; "
              f"{sum(o > TARGET_STALL_MS for o in own_all)} over {TARGET_STALL_MS:.0f} ms")
    if intervals:
        print(f"  frame intervals shown: median {intervals[len(intervals) // 2] * 1000:.1f} ms, "
              f"p99 {intervals[int(0.99 * (len(intervals) - 1))] * 1000:.1f} ms, "
              f"longest {intervals[-1] * 1000:.1f} ms")
    # Paced at the video's speed, the page can show no more than the video's frames.
    target_fps = TARGET_FPS if args.speed == "max" else 0.95 * video_fps
    ok = painted_fps >= target_fps and own_ms <= TARGET_STALL_MS
    print(f"  targets: >= {target_fps:.0f} fps shown, stall of its own <= {TARGET_STALL_MS:.0f} ms: "
          f"{'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
