"""Analysis results as OpenFace 2's per-frame action-unit CSV, or the same as JSON lines.

OpenFace 2's FeatureExtraction writes, per frame, ``frame, face_id, timestamp, confidence,
success`` then ``AUxx_r`` intensities (0-5, two decimals) and ``AUxx_c`` presences (0/1, one
decimal), AU names sorted, every field separated by ", ". We write that layout with the AUs our
16 muscles map to (README, "Sending the face to other tools"):

- ``frame`` is 1-based as in OpenFace (our states CSV is 0-based: frame = index + 1);
  ``timestamp`` = index / fps, seconds, three decimals; ``face_id`` 0.
- ``success`` 0 on a frame whose registration was lost; its AUs are written 0 and its confidence
  0 (our states CSV holds the previous pose there; a tool that reads AUs should not).
- ``confidence`` = registration factor x mean over the CRs of the nearest signature's cosine
  similarity (1 - d^2 / 2 for unit signatures at distance d), clipped to [0, 1]; for a recorded
  take, which keeps no distances, the registration factor alone.
- An AU's intensity is 5 x the largest intensity of its muscles; present when that is > 0 (our
  classifier decides neutral itself, so no second threshold).
"""
from __future__ import annotations

import io
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import TextIO

import numpy as np

from model.catalogue import MUSCLES, muscle_by_name
from model.errors import CoartError
from model.fileio import atomic_write_bytes

FORMATS = ("csv", "openface", "json")
SEPARATOR = ", "

# FACS action unit -> the muscles (catalogue names) that produce it.
AU_MUSCLES: dict[str, tuple[str, ...]] = {
    "AU01": ("frontalis_medial",),                              # inner brow raiser
    "AU02": ("frontalis_left", "frontalis_right"),              # outer brow raiser
    "AU04": ("corrugator",),                                    # brow lowerer
    "AU06": ("orbicularis_oculi_left", "orbicularis_oculi_right"),  # cheek raiser (squint)
    "AU09": ("levator_labii",),                                 # nose wrinkler (snarl)
    "AU12": ("zygomatic_left", "zygomatic_right"),              # lip corner puller (smile)
    "AU15": ("triangularis_left", "triangularis_right"),        # lip corner depressor (frown)
    "AU17": ("mentalis",),                                      # chin raiser
    "AU20": ("risorius_left", "risorius_right"),                # lip stretcher (cheek pinch)
    "AU45": ("palpebral_left", "palpebral_right"),              # blink
}
ACTION_UNITS: tuple[str, ...] = tuple(sorted(AU_MUSCLES))
AU_INTENSITY_MAX = 5.0

# How much a frame's registration is trusted (model.leds / markerless statuses).
REGISTRATION_CONFIDENCE = {"tracked": 1.0, "seeded": 1.0, "redetected": 0.9,
                           "interpolated": 0.6, "lost": 0.0}

_AU_INDEX = {au: tuple(muscle_by_name(m).id for m in muscles) for au, muscles in AU_MUSCLES.items()}
assert {i for ids in _AU_INDEX.values() for i in ids} == {m.id for m in MUSCLES}

HEADER = ("frame", "face_id", "timestamp", "confidence", "success",
          *(f"{au}_r" for au in ACTION_UNITS), *(f"{au}_c" for au in ACTION_UNITS))


class ExportError(CoartError):
    """An analysis export that cannot be written (unknown format, bad frame rate)."""


def au_intensities(state: np.ndarray) -> dict[str, float]:
    """AU -> intensity 0..5 from a 16-muscle state vector."""
    state = np.clip(np.nan_to_num(np.asarray(state, np.float64)), 0.0, 1.0)
    return {au: AU_INTENSITY_MAX * float(max(state[i] for i in ids)) for au, ids in _AU_INDEX.items()}


def frame_confidence(result) -> float:
    """Registration factor x mean cosine similarity of each CR's nearest signature."""
    factor = REGISTRATION_CONFIDENCE.get(result.led_status, 0.5)
    if factor == 0.0:
        return 0.0
    similarities = [1.0 - s.distance ** 2 / 2.0 for s in result.regions.values()
                    if s.distance is not None and math.isfinite(s.distance)]
    if not similarities:          # a recorded take keeps no distances: registration only
        return float(factor)
    return float(np.clip(factor * np.mean(similarities), 0.0, 1.0))


def openface_record(result, fps: float) -> dict:
    """One frame as the OpenFace fields (numbers), in HEADER order."""
    success = result.led_status != "lost"
    intensities = au_intensities(result.state) if success else dict.fromkeys(ACTION_UNITS, 0.0)
    record = {"frame": result.index + 1, "face_id": 0, "timestamp": result.index / fps,
              "confidence": frame_confidence(result), "success": int(success)}
    record.update({f"{au}_r": intensities[au] for au in ACTION_UNITS})
    record.update({f"{au}_c": 1.0 if intensities[au] > 0 else 0.0 for au in ACTION_UNITS})
    return record


def _csv_line(record: dict) -> str:
    fields = [str(record["frame"]), "0", f"{record['timestamp']:.3f}", f"{record['confidence']:.2f}",
              str(record["success"])]
    fields += [f"{record[f'{au}_r']:.2f}" for au in ACTION_UNITS]
    fields += [f"{record[f'{au}_c']:.1f}" for au in ACTION_UNITS]
    return SEPARATOR.join(fields) + "\n"


class OpenFaceWriter:
    """Streams FrameResults to a text file as OpenFace CSV ("openface") or JSON lines ("json").
    JSON lines carry the OpenFace fields plus our `led_status` and the 16 muscle intensities."""

    def __init__(self, stream: TextIO, fps: float, fmt: str = "openface"):
        if fmt not in ("openface", "json"):
            raise ExportError(f"unknown analysis export format {fmt!r} (use openface or json)")
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ExportError(f"the OpenFace timestamps need a positive frame rate, got {fps!r}")
        self.stream, self.fps, self.format = stream, float(fps), fmt
        self.count = 0
        if fmt == "openface":
            stream.write(SEPARATOR.join(HEADER) + "\n")

    def write(self, result) -> None:
        record = openface_record(result, self.fps)
        if self.format == "openface":
            self.stream.write(_csv_line(record))
        else:
            record["timestamp"] = round(record["timestamp"], 6)
            record["led_status"] = result.led_status
            record["muscles"] = {m.name: round(float(v), 4) for m, v in zip(MUSCLES, result.state)}
            self.stream.write(json.dumps(record, separators=(",", ":")) + "\n")
        self.count += 1


def openface_text(results: Iterable, fps: float, fmt: str = "openface") -> str:
    buf = io.StringIO()
    writer = OpenFaceWriter(buf, fps, fmt)
    for r in results:
        writer.write(r)
    return buf.getvalue()


def write_openface(path: str | Path, results: Iterable, fps: float, fmt: str = "openface") -> int:
    """Write the whole analysis to `path` at once (atomic); returns the frame count."""
    text = openface_text(list(results), fps, fmt)
    atomic_write_bytes(path, text.encode("utf-8"))
    return text.count("\n") - (1 if fmt == "openface" else 0)


def read_openface_csv(path: str | Path) -> tuple[list[str], np.ndarray]:
    """(column names, values (n, columns) float64) of an OpenFace-layout CSV (for tests and
    round trips; tolerant of OpenFace's ", " separator)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    if not lines:
        raise ExportError(f"{path}: empty OpenFace CSV")
    header = [h.strip() for h in lines[0].split(",")]
    try:
        rows = [[float(v) for v in line.split(",")] for line in lines[1:] if line.strip()]
    except ValueError as err:
        raise ExportError(f"{path}: malformed OpenFace CSV ({err})") from None
    return header, np.array(rows, np.float64).reshape(-1, len(header))
