"""Versions of the studio and of the libraries it runs on (`coart --version`, Help ▸ About).
Qt-free: the command line imports it; the libraries are imported by name, only when asked."""
from __future__ import annotations

import importlib
import platform
from importlib import metadata
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"
DISTRIBUTION = "coart-studio"
LIBRARIES = (("PySide6", "PySide6"), ("Qt", "PySide6.QtCore"), ("pyqtgraph", "pyqtgraph"),
             ("numpy", "numpy"), ("scikit-learn", "sklearn"), ("OpenCV", "cv2"), ("PyAV", "av"))


def studio_version() -> str:
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:  # run from a checkout that is not installed
        for line in PYPROJECT.read_text(encoding="utf-8").splitlines():
            if line.startswith("version"):
                return line.split("=", 1)[1].strip().strip('"')
        return "unknown"


def library_versions() -> dict[str, str]:
    versions = {"Python": platform.python_version()}
    for name, module_name in LIBRARIES:
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        version = getattr(module, "__version__", None) or getattr(module, "qVersion", str)()
        if version:
            versions[name] = str(version)
    return versions


def version_text() -> str:
    """`coart --version`: the studio, then one library a line."""
    lines = [f"coart {studio_version()}"]
    lines += [f"  {name} {version}" for name, version in library_versions().items()]
    return "\n".join(lines)
