"""Shared test setup: Qt offscreen, and every per-user folder (cache, data, config) redirected to a
fresh temporary folder for the session, so no test reads or writes the user's real folders."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

# Set before anything imports Qt or model.settings: both read the environment once.
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
_SESSION_HOME = Path(tempfile.mkdtemp(prefix="coart-tests-"))
for _var, _sub in (("COART_CACHE_DIR", "cache"), ("COART_DATA_DIR", "data"),
                   ("COART_CONFIG_DIR", "config")):
    os.environ[_var] = str(_SESSION_HOME / _sub)
    (_SESSION_HOME / _sub).mkdir()
