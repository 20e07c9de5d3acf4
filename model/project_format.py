"""The project document's format (``project.json``): its constants, the default settings, and
the checks that decode each field (every check names the field; the caller adds the file).

Pure functions, no file access: model/project_files.py reads and writes the folder, the
``Project`` class (model/project.py) holds the decoded document.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from model.errors import CoartError, ProjectLoadError
from model.registration import METHODS as REGISTRATIONS
from model.training import METHODS

DOCUMENT_KIND = "coart-studio-project"
DEFAULT_SETTINGS: dict[str, Any] = {
    "laplacian_ksize": 3,      # Laplacian kernel of the lighting normalisation (odd)
    "method": "ica",           # basis used by train(): ica | pca | pixels
    "stabilisation": False,    # temporal stabilisation of CR states (off: measured, analysis.py)
    "feather_width": 10,       # px over which a sample's mask falls from 1 to 0: the one feather
                               # width of every composite (model.compositor.feather_of)
    "max_interpolated_gap": 10,  # offline: longest gap of lost frames interpolated (registration)
    "lost_hold_s": 0.5,        # live: a lost frame holds the last state this long, then ...
    "lost_ease_s": 0.5,        # ... eases to neutral over this long (analysis)
    "registration": "leds",    # how frames are registered: leds | markerless (model.registration)
    "puppet": {},              # smoothing, curves, behaviours, triggers (model.puppet; all off)
}
# Optional settings, absent by default: "neutral_median" (bool, a 3-frame median of the CR
# states, off: measured worse, model.analysis.NeutralMedian).
VIDEO_KEY = "media/session"
CHARACTERS_DIR = "characters"
DERIVED_MARK = "written_from_project"   # in a character.json written after a save (derived)
REPORTS_KEY = "train_reports"  # extra: {CR: cross-validation report}, see validation_report
TRAINED_ON_KEY = "trained_on"  # extra: {CR: model.trainer.training_record of its model}
LED_SEEDS_KEY = "led_seeds"   # extra: {frame: [[x, y] x 4]} clicked on the Capture page


# ---- decoding (every check names the field; the caller adds the file) -------------------------

MAX_SEED_FRAME = 10_000_000


def parse_stored_seeds(raw) -> dict[int, np.ndarray]:
    """extra["led_seeds"] ({"frame": [[x, y] x4]}) as {frame: (4, 2) float64}; anything
    malformed (not a mapping, a bad frame key, not four finite points) is skipped, never raised."""
    seeds: dict[int, np.ndarray] = {}
    if not isinstance(raw, dict):
        return seeds
    for frame, points in raw.items():
        try:
            text = str(frame)
            if not (text.isascii() and text.isdigit() and len(text) <= 8):
                continue
            pts = np.asarray(points, np.float64)
            if pts.shape == (4, 2) and np.isfinite(pts).all() and int(text) <= MAX_SEED_FRAME:
                seeds[int(text)] = pts
        except (TypeError, ValueError, OverflowError):
            continue
    return seeds


def upgrade_model_arrays(arrays: dict[str, np.ndarray], settings: dict) -> dict[str, np.ndarray]:
    """Models saved before training.py recorded each part of its descriptor were trained
    without that part (no blur, no feather weighting) on the project's Laplacian: record
    exactly that, so they keep analysing as they were trained."""
    as_trained = {"laplacian_ksize": np.array(settings["laplacian_ksize"], np.int64),
                  "blur": np.array(0.0, np.float64), "feather_width": np.array(0.0, np.float64)}
    return {**as_trained, **arrays}


def decode_leds(value) -> np.ndarray | None:
    if value is None:
        return None
    leds = np.asarray(value, dtype=np.float64)
    if leds.shape != (4, 2) or not np.isfinite(leds).all():
        raise ProjectLoadError("led_reference must be four finite [x, y] points")
    return leds


def decode_settings(value) -> dict:
    if not isinstance(value, dict):
        raise ProjectLoadError("settings must be an object")
    settings = {**DEFAULT_SETTINGS, **value}
    k = settings["laplacian_ksize"]
    if type(k) is not int or k % 2 == 0 or not 1 <= k <= 31:
        raise ProjectLoadError(f"settings: laplacian_ksize must be an odd integer 1..31, got {k!r}")
    if settings["method"] not in METHODS:
        raise ProjectLoadError(f"settings: method must be one of {', '.join(METHODS)}")
    if type(settings["stabilisation"]) is not bool:
        raise ProjectLoadError("settings: stabilisation must be true or false")
    if type(settings.get("neutral_median", False)) is not bool:
        raise ProjectLoadError("settings: neutral_median must be true or false")
    width = settings["feather_width"]
    if type(width) not in (int, float) or not 0 <= width <= 1000:
        raise ProjectLoadError(f"settings: feather_width must be a number 0..1000, got {width!r}")
    if settings["registration"] not in REGISTRATIONS:
        raise ProjectLoadError(f"settings: registration must be one of {', '.join(REGISTRATIONS)}")
    if settings["puppet"] == {}:   # the defaults, valid: no need to import model.puppet (6 ms)
        return settings
    from model.puppet import check_puppet_settings   # late: model.puppet imports the analysis
    try:   # validated, but kept as written (its users fill in the defaults): saves stay byte-identical
        check_puppet_settings(settings["puppet"])
    except CoartError as err:
        raise ProjectLoadError(str(err)) from None
    return settings


def check_references(doc: dict) -> None:
    models, videos, extra_assets = doc["models"], doc["videos"], doc.get("extra_assets", [])
    if not (isinstance(models, dict) and all(isinstance(v, str) for v in models.values())):
        raise ProjectLoadError("models must map region names to asset names")
    if not (isinstance(videos, list) and all(
            isinstance(v, dict) and len(v) == 1 and isinstance(next(iter(v.values())), str)
            and next(iter(v)) in ("asset", "path", "missing") for v in videos)):
        raise ProjectLoadError("videos must be a list of {\"asset\"|\"path\"|\"missing\": NAME}")
    if not (isinstance(extra_assets, list) and all(isinstance(k, str) for k in extra_assets)):
        raise ProjectLoadError("extra_assets must be a list of asset names")
    characters = doc.get("characters")
    if characters is None:
        return
    if not isinstance(characters, dict):
        raise ProjectLoadError("characters must map names to character entries")
    for name, entry in characters.items():
        if not (isinstance(entry, dict) and isinstance(entry.get("folder"), str)
                and isinstance(entry.get("manifest"), dict)
                and isinstance(entry.get("files"), dict)
                and all(isinstance(r, str) and isinstance(k, str)
                        and k.startswith(entry["folder"] + "/")
                        for r, k in entry["files"].items())):
            raise ProjectLoadError(f"character {name[:80]!r}: needs a folder, a manifest and "
                                   "files inside that folder")



# ---- file-safe names of the assets ------------------------------------------------------------

def safe_name(name: str, index: int) -> str:
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)[:40]
    return safe if safe and safe[0].isalnum() else f"region{index}"



def free_folder(name: str, taken: set[str]) -> str:
    """``characters/NAME`` with NAME made a safe file name, unique among ``taken``."""
    safe = "".join(c if plain_char(c) else "_" for c in name)[:60].lstrip(".-")
    safe = safe or "character"
    folder, n = f"{CHARACTERS_DIR}/{safe}", 2
    while folder in taken:
        folder, n = f"{CHARACTERS_DIR}/{safe}_{n}", n + 1
    taken.add(folder)
    return folder


def plain_char(c: str) -> bool:
    return (c.isascii() and c.isalnum()) or c in "-_."


def safe_rel(rel: str, index: int) -> str:
    parts = []
    for part in rel.split("/"):
        safe = "".join(c if plain_char(c) else "_" for c in part)
        parts.append(safe if safe and (safe[0].isalnum() or safe[0] == "_") else f"_{safe}")
    return "/".join(parts) or f"file{index}"

