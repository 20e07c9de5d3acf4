"""What fills a character's transparent surround on export: a colour, or nothing (alpha kept).

`--background '#RRGGBB'|transparent` (render, the export dialog, the Output window's chroma key)
parses to a Background; `apply_background` turns a composited RGBA frame into what the output
gets, and `fit_frame` scales a frame into an output size (`--size WxH`) with the aspect kept,
the margin transparent so the background fills it too. Resizing is done on premultiplied colour,
so transparent pixels never bleed their (meaningless) colour into the character's edge.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import cv2
import numpy as np

from model.errors import RenderError
from model.imaging import over_colour, premultiply, unpremultiply

_HEX = re.compile(r"#?([0-9a-fA-F]{6})")
_SIZE = re.compile(r"(\d+)[xX](\d+)")
MAX_SIDE = 8192


@dataclass(frozen=True)
class Background:
    colour: tuple[int, int, int] | None    # None = transparent (alpha kept)

    @property
    def transparent(self) -> bool:
        return self.colour is None

    def __str__(self) -> str:
        return "transparent" if self.colour is None else "#%02x%02x%02x" % self.colour


TRANSPARENT = Background(None)
WHITE = Background((255, 255, 255))


def parse_background(text: str | None, default: Background = WHITE) -> Background:
    """'#RRGGBB' (or RRGGBB) or 'transparent'; None gives `default`. RenderError otherwise."""
    if text is None:
        return default
    value = str(text).strip()
    if value.lower() in ("transparent", "none", "alpha"):
        return TRANSPARENT
    match = _HEX.fullmatch(value)
    if not match:
        raise RenderError(f"--background {text!r}: use '#RRGGBB' (e.g. '#00ff00') or transparent")
    digits = match.group(1)
    return Background(tuple(int(digits[i:i + 2], 16) for i in (0, 2, 4)))


def parse_size(text: str | None) -> tuple[int, int] | None:
    """'WxH' -> (w, h); None stays None. RenderError for anything else."""
    if text is None:
        return None
    match = _SIZE.fullmatch(str(text).strip())
    if not match:
        raise RenderError(f"--size {text!r}: use WIDTHxHEIGHT, e.g. 640x700")
    w, h = int(match.group(1)), int(match.group(2))
    if not (0 < w <= MAX_SIDE and 0 < h <= MAX_SIDE):
        raise RenderError(f"--size {text!r}: each side must be between 1 and {MAX_SIDE}")
    return w, h


def apply_background(rgba: np.ndarray, background: Background) -> np.ndarray:
    """RGBA (alpha kept) for a transparent background, else RGB over the colour."""
    if background.transparent:
        return rgba
    return over_colour(rgba, background.colour)


def fill_surround(rgba: np.ndarray, background: Background | None) -> np.ndarray:
    """RGBA with the transparent surround filled by the colour (then opaque), or unchanged for a
    transparent background or None: for writers that take RGBA whatever they write."""
    if background is None or background.transparent:
        return rgba
    rgb = apply_background(rgba, background)
    if rgb is rgba:
        return rgba
    return np.concatenate([rgb, np.full(rgb.shape[:2] + (1,), 255, np.uint8)], axis=2)


def fit_frame(rgba: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """`rgba` scaled to fit (w, h) with its aspect kept and centred; the margin transparent."""
    if size is None:
        return rgba
    h, w = rgba.shape[:2]
    out_w, out_h = size
    if (w, h) == (out_w, out_h):
        return rgba
    scale = min(out_w / w, out_h / h)
    new_w, new_h = max(1, round(w * scale)), max(1, round(h * scale))
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    scaled_rgba = unpremultiply(cv2.resize(premultiply(rgba), (new_w, new_h),
                                           interpolation=interpolation))
    out = np.zeros((out_h, out_w, 4), np.uint8)
    x0, y0 = (out_w - new_w) // 2, (out_h - new_h) // 2
    out[y0:y0 + new_h, x0:x0 + new_w] = scaled_rgba
    return out


def export_frame(rgba: np.ndarray, size: tuple[int, int] | None, background: Background) -> np.ndarray:
    """The composited character as an output frame: fitted to `size`, surround filled."""
    return apply_background(fit_frame(rgba, size), background)
