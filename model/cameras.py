"""Which cameras open (for the Perform page's camera choice): device indices whose capture opens
and delivers a frame. On Linux only the indices of existing /dev/video* nodes are tried, so a
machine without a camera answers at once; elsewhere the first few indices are tried."""
from __future__ import annotations

import glob
import re
import sys
from collections.abc import Callable, Iterable

import cv2

MAX_PROBED = 8


def candidate_indices() -> list[int]:
    if sys.platform.startswith("linux"):
        found = (re.fullmatch(r"/dev/video(\d+)", p) for p in glob.glob("/dev/video*"))
        return sorted(int(m.group(1)) for m in found if m and int(m.group(1)) < 64)
    return list(range(MAX_PROBED))


def camera_opens(index: int) -> bool:
    """True when device `index` opens and delivers a frame."""
    cap = cv2.VideoCapture(index)
    try:
        if not cap.isOpened():
            return False
        ok, frame = cap.read()
        return bool(ok) and frame is not None
    finally:
        cap.release()


def list_cameras(indices: Iterable[int] | None = None,
                 opens: Callable[[int], bool] = camera_opens) -> list[tuple[str, int]]:
    """(label, device index) of every camera that opens."""
    return [(f"Camera {i}", i) for i in (candidate_indices() if indices is None else indices)
            if opens(i)]


NO_CAMERA = "No camera found: connect one and press ↻ (or play a video file)"
