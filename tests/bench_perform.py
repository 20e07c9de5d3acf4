"""Benchmark (not a test): the Perform page offscreen on the demo performance.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m tests.bench_perform [--seconds 10] [--speed max|1]

Plays the demo performance through the real page (analysis + compositing in the live thread,
every pane updated in the GUI thread) in a MainWindow, and measures:
- frames shown per second: results the GUI put on screen (the character pane's paint count,
  and the page's own count of displayed results),
- the longest stall of the GUI thread: the largest gap between ticks of a 10 ms QTimer, minus
  its 10 ms period.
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
        last = [time.perf_counter()]

        def tick() -> None:
            now = time.perf_counter()
            gaps.append(now - last[0])
            last[0] = now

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
        latencies = []
        timer.start()
        last[0] = start = time.perf_counter()
        while time.perf_counter() - start < args.seconds:
            app.processEvents()
            latencies.append(page.last_latency_ms)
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
    # Paced at the video's speed, the page can show no more than the video's frames.
    target_fps = TARGET_FPS if args.speed == "max" else 0.95 * video_fps
    ok = painted_fps >= target_fps and stall_ms <= TARGET_STALL_MS
    print(f"  targets: >= {target_fps:.0f} fps shown, stall <= {TARGET_STALL_MS:.0f} ms: "
          f"{'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
