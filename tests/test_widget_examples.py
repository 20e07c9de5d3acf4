"""Every widget has a runnable example: `python -m widgets.examples.X --screenshot OUT.png`
runs offscreen, exits 0 and paints something (not a blank picture)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p.stem for p in (ROOT / "widgets" / "examples").glob("*.py")
                  if p.stem not in ("__init__", "sample_data"))

pytestmark = pytest.mark.gui


def test_every_widget_module_has_an_example():
    widgets = {p.stem for p in (ROOT / "widgets").glob("*.py")} - {"__init__", "common"}
    assert widgets <= set(EXAMPLES), sorted(widgets - set(EXAMPLES))


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_runs_offscreen_and_paints(name, tmp_path):
    from PySide6.QtGui import QImage
    out = tmp_path / f"{name}.png"
    run = subprocess.run([sys.executable, "-m", f"widgets.examples.{name}", "--screenshot",
                          str(out)], cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "QT_QPA_PLATFORM": "offscreen"})
    assert run.returncode == 0, run.stderr
    image = QImage(str(out))
    assert not image.isNull() and image.width() > 50 and image.height() >= 8
    colours = {image.pixel(x, y) for x in range(0, image.width(), 7)
               for y in range(0, image.height(), 3)}
    assert len(colours) > 3, f"{name}: the example painted a blank picture"
