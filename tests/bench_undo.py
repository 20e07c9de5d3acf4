"""Benchmark (not a test): GUI-thread time of a trivial undoable edit on the demo project.

    QT_QPA_PLATFORM=offscreen .venv/bin/python -m tests.bench_undo [--repeats 20]

The whole studio (all six pages) holds the demo project; with each page in front in turn, a
trivial edit (the stabilisation setting toggled through one SetValueCommand) is pushed and
undone, and the time from push to an idle event queue is measured (median of the repeats).
Target: <= 10 ms per edit whichever page is shown.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

TARGET_MS = 10.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()

    from app.commands import SetValueCommand
    from app.main import create_application
    from app.window import Dialogs, MainWindow
    from model.demo_project import ensure_demo_project
    from model.project import Project
    from model.settings import AppSettings

    class Discard(Dialogs):
        def ask_save_changes(self, parent, name):
            return "discard"

    app = create_application()
    work = Path(tempfile.mkdtemp(prefix="coart-bench-undo-"))
    worst = 0.0
    try:
        shutil.copytree(ensure_demo_project(), work / "demo.coart")
        window = MainWindow(AppSettings(autosave_interval_s=0), dialogs=Discard())
        window.resize(1280, 800)
        window.show()
        project = Project.open(work / "demo.coart")
        window.set_project(project)
        settings = project.settings

        def toggle() -> None:
            window.undo_stack.push(SetValueCommand.from_getter(
                project, lambda: settings["stabilisation"],
                lambda value: settings.__setitem__("stabilisation", value),
                not settings["stabilisation"], "Toggle stabilisation", aspects=("settings",)))

        print(f"trivial undoable edit (toggle a setting), demo project, {os.cpu_count()} cores")
        for key in window.pages:
            window.show_page(key)
            for _ in range(5):
                app.processEvents()
            times = []
            for _ in range(args.repeats):
                for step in (toggle, window.undo_stack.undo):
                    start = time.perf_counter()
                    step()
                    app.processEvents()
                    times.append((time.perf_counter() - start) * 1000.0)
            median = statistics.median(times)
            worst = max(worst, median)
            print(f"  {key:<10} page shown: median {median:6.1f} ms, max {max(times):6.1f} ms")
        window.close()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    ok = worst <= TARGET_MS
    print(f"  target <= {TARGET_MS:.0f} ms on every page: {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
