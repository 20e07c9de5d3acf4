"""Application settings (not project settings): ``settings.json`` in the per-user config folder.

Folder: ``$COART_CONFIG_DIR`` if set, else the system's per-user config folder
(model.userdirs). Pure Python, no Qt: the GUI turns ``window_geometry`` /
``window_state`` (bytes, stored as base64) into QByteArray itself.

Start-up is never blocked: ``load_settings()`` never raises. A file that is not valid JSON or
not an object is set aside as ``settings.json.corrupt-<time>`` and defaults are used; a single
field of the wrong type falls back to its default. ``AppSettings.set_aside`` tells the GUI to
warn once.

    s = load_settings(); s.add_recent("/work/a.coart"); save_settings(s)
"""
from __future__ import annotations

import base64
import binascii
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from model.errors import CoartError
from model.fileio import atomic_write_json
from model.userdirs import user_dir

SETTINGS_FILE = "settings.json"
MAX_RECENT = 10


class SettingsError(CoartError):
    """Settings that could not be written (loading never fails)."""


def config_dir() -> Path:
    return user_dir("config")


def settings_path() -> Path:
    return config_dir() / SETTINGS_FILE


@dataclass
class AppSettings:
    recent_files: list[str] = field(default_factory=list)   # most recent first
    window_geometry: bytes | None = None                   # QWidget.saveGeometry()
    window_state: bytes | None = None                      # QMainWindow.saveState()
    autosave_interval_s: int = 120                         # 0 turns autosave off
    last_page: str = "capture"
    last_folder: str = ""
    set_aside: Path | None = field(default=None, compare=False)  # corrupt file moved here

    def add_recent(self, path: str | os.PathLike) -> None:
        entry = str(Path(path).expanduser().resolve())
        self.recent_files = [entry] + [p for p in self.recent_files if p != entry]
        del self.recent_files[MAX_RECENT:]

    def remove_recent(self, path: str | os.PathLike) -> None:
        entry = str(Path(path).expanduser().resolve())
        self.recent_files = [p for p in self.recent_files if p != entry]

    def to_dict(self) -> dict:
        return {
            "recent_files": list(self.recent_files),
            "window_geometry": _b64(self.window_geometry),
            "window_state": _b64(self.window_state),
            "autosave_interval_s": self.autosave_interval_s,
            "last_page": self.last_page,
            "last_folder": self.last_folder,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "AppSettings":
        """Each field taken if it has the right type, else its default."""
        s = cls()
        recent = d.get("recent_files")
        if isinstance(recent, list):
            s.recent_files = [p for p in recent if isinstance(p, str)][:MAX_RECENT]
        s.window_geometry = _unb64(d.get("window_geometry"))
        s.window_state = _unb64(d.get("window_state"))
        interval = d.get("autosave_interval_s")
        if type(interval) is int and 0 <= interval <= 24 * 3600:
            s.autosave_interval_s = interval
        for name in ("last_page", "last_folder"):
            if isinstance(d.get(name), str):
                setattr(s, name, d[name])
        return s


def _b64(data: bytes | None) -> str | None:
    return None if data is None else base64.b64encode(data).decode("ascii")


def _unb64(text) -> bytes | None:
    if not isinstance(text, str):
        return None
    try:
        return base64.b64decode(text.encode("ascii"), validate=True)
    except (binascii.Error, UnicodeEncodeError):
        return None


def load_settings(path: Path | None = None) -> AppSettings:
    path = path or settings_path()
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return AppSettings()
    except OSError:
        return AppSettings()  # unreadable: defaults; the next save reports why it cannot write
    try:
        data = json.loads(raw.decode("utf-8"))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
    except (ValueError, UnicodeDecodeError, RecursionError):
        settings = AppSettings()
        settings.set_aside = _set_aside(path)
        return settings
    return AppSettings.from_dict(data)


def _set_aside(path: Path) -> Path | None:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    target = path.with_name(f"{path.name}.corrupt-{stamp}")
    n = 1
    while target.exists():
        n += 1
        target = path.with_name(f"{path.name}.corrupt-{stamp}-{n}")
    try:
        os.replace(path, target)
    except OSError:
        return None
    return target


def save_settings(settings: AppSettings, path: Path | None = None) -> None:
    path = path or settings_path()
    try:
        atomic_write_json(path, settings.to_dict())
    except OSError as err:
        raise SettingsError(f"{path}: could not save the settings ({err.strerror})") from err
