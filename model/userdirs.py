"""The one place that knows where per-user folders live on each system (settings, recovery
copies, the demo cache), so every module agrees and Windows and macOS get their own places.

Each folder can be overridden by an environment variable (tests and portable installs):
``COART_CONFIG_DIR``, ``COART_DATA_DIR``, ``COART_CACHE_DIR``.

| kind   | Linux (XDG)                          | macOS                            | Windows                  |
|--------|--------------------------------------|----------------------------------|--------------------------|
| config | $XDG_CONFIG_HOME or ~/.config        | ~/Library/Application Support    | %APPDATA%                |
| data   | $XDG_DATA_HOME or ~/.local/share     | ~/Library/Application Support    | %LOCALAPPDATA%           |
| cache  | $XDG_CACHE_HOME or ~/.cache          | ~/Library/Caches                 | %LOCALAPPDATA%\\...\\Cache |
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

APP_DIR = "coart-studio"
OVERRIDES = {"config": "COART_CONFIG_DIR", "data": "COART_DATA_DIR", "cache": "COART_CACHE_DIR"}
_XDG = {"config": ("XDG_CONFIG_HOME", ".config"), "data": ("XDG_DATA_HOME", ".local/share"),
        "cache": ("XDG_CACHE_HOME", ".cache")}


def user_dir(kind: str, *, platform: str | None = None, environ=None) -> Path:
    """The per-user folder of `kind` ("config", "data" or "cache") for CoArt Studio; the
    COART_*_DIR override is returned as is (without the application folder)."""
    if kind not in OVERRIDES:
        raise ValueError(f"unknown kind of folder {kind!r} (use {', '.join(OVERRIDES)})")
    env = os.environ if environ is None else environ
    platform = platform or sys.platform
    if env.get(OVERRIDES[kind]):
        return Path(env[OVERRIDES[kind]]).expanduser()
    home = Path(env.get("HOME") or env.get("USERPROFILE") or Path.home())
    if platform.startswith("win"):
        roaming = env.get("APPDATA") or str(home / "AppData" / "Roaming")
        local = env.get("LOCALAPPDATA") or str(home / "AppData" / "Local")
        base = {"config": Path(roaming), "data": Path(local), "cache": Path(local)}[kind]
        return base / APP_DIR / ("Cache" if kind == "cache" else "")
    if platform == "darwin":
        library = home / "Library"
        return (library / "Caches" if kind == "cache" else library / "Application Support") \
            / APP_DIR
    variable, default = _XDG[kind]
    return Path(env.get(variable) or home / default) / APP_DIR
