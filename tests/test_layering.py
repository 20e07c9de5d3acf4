"""The engine must run without Qt: every model module imports with PySide6/pyqtgraph blocked."""
import pkgutil
import subprocess
import sys
from pathlib import Path

import model

ROOT = Path(__file__).resolve().parents[1]

BLOCKER = r"""
import sys, importlib, pkgutil
class _Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('PySide6', 'pyqtgraph', 'shiboken6', 'widgets', 'app'):
            raise ImportError('blocked for the layering test: ' + name)
sys.meta_path.insert(0, _Block())
import model
for m in pkgutil.walk_packages(model.__path__, 'model.'):
    importlib.import_module(m.name)
print('ok')
"""


def test_every_model_module_imports_without_qt():
    out = subprocess.run([sys.executable, "-c", BLOCKER], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def test_cli_module_does_not_import_qt():
    code = ("import sys, app.cli; bad=[m for m in sys.modules if m.split('.')[0] in "
            "('PySide6','pyqtgraph')]; print(bad); assert not bad")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_import_linter_contracts_hold():
    lint = Path(sys.executable).with_name("lint-imports")
    out = subprocess.run([str(lint)], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_model_package_has_modules():
    assert len(list(pkgutil.walk_packages(model.__path__))) >= 3


def test_coart_analyze_loads_no_qt_module(tmp_path):
    """The analyze handler runs its imports (engine, frames, project) and fails on the missing
    project with exit status 2; no Qt module may have been loaded on the way."""
    code = ("import sys\nfrom app import cli\n"
            f"rc = cli.main(['analyze', {str(tmp_path / 'none.coart')!r}, 'v.mp4', '--out', "
            f"{str(tmp_path / 's.csv')!r}])\n"
            "import app.cli_commands, model.analysis\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('PySide6', 'pyqtgraph', "
            "'shiboken6', 'widgets')]\n"
            "print(rc, bad)\nassert rc == 2 and not bad, bad")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_no_page_imports_another_page():
    """The import-linter independence contract, read back here so a broken one names itself."""
    text = (ROOT / "pyproject.toml").read_text()
    assert 'type = "independence"' in text and "app.pages.perform" in text
