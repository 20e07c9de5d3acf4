"""Pixel blending shared by the studio (Qt-free): straight-alpha "over" of a colour or an image
through a per-pixel coverage, erasing, and the precomputed premultiplied form of "over" that the
compositor's hot path blends onto opaque drawings. RGBA images are uint8 (h, w, 4), straight
(not premultiplied) alpha, as in the character format. This module is the one place for the
blend formula: the paint canvas and the compositor call it."""
from __future__ import annotations

import cv2
import numpy as np


def composite_over(base: np.ndarray, rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Straight-alpha 'over': paint colour `rgb` ((3,) or per pixel (h, w, 3), in [0, 1]) with
    per-pixel `alpha` (h, w) in [0, 1] over `base` (h, w, 4) uint8. Pixels with alpha 0 come
    back bit-identical."""
    rgb = np.asarray(rgb, np.float32)
    if rgb.ndim == 1:
        rgb = rgb[None, None, :]
    base_f = base.astype(np.float32) / 255.0
    dst_a = base_f[..., 3]
    out_a = alpha + dst_a * (1.0 - alpha)
    safe_a = np.where(out_a > 0, out_a, 1.0)
    out_rgb = (rgb * alpha[..., None]
               + base_f[..., :3] * (dst_a * (1.0 - alpha))[..., None]) / safe_a[..., None]
    out = np.empty_like(base)
    out[..., :3] = np.rint(np.clip(out_rgb, 0.0, 1.0) * 255.0)
    out[..., 3] = np.rint(np.clip(out_a, 0.0, 1.0) * 255.0)
    return np.where((alpha > 0)[..., None], out, base)


def over_colour(image: np.ndarray, colour) -> np.ndarray:
    """RGB uint8 of `image` (h, w, 4), straight alpha, 'over' a flat `colour` (r, g, b); an RGB
    image, or an opaque one, comes back as its colour channels unchanged."""
    rgb = np.ascontiguousarray(image[:, :, :3])
    if image.shape[2] == 3 or image[:, :, 3].min() == 255:
        return rgb
    weight = image[:, :, 3].astype(np.float32) * np.float32(1.0 / 255.0)
    ground = np.empty_like(rgb)
    ground[:] = colour
    return cv2.blendLinear(rgb, ground, weight, 1.0 - weight)


def premultiply(rgba: np.ndarray) -> np.ndarray:
    """float32 (h, w, 4): colour times alpha, alpha kept 0..255; resampled in this form, a
    picture's edges do not darken (undo with `unpremultiply`)."""
    rgba = rgba.astype(np.float32)
    alpha = rgba[:, :, 3:4] / 255.0
    return np.concatenate([rgba[:, :, :3] * alpha, rgba[:, :, 3:4]], axis=2)


def unpremultiply(premult: np.ndarray) -> np.ndarray:
    """uint8 straight-alpha RGBA from `premultiply`'s form (e.g. after a resize or warp);
    colour 0 where alpha is 0."""
    a = premult[:, :, 3:4] / 255.0
    rgb = np.divide(premult[:, :, :3], a, out=np.zeros_like(premult[:, :, :3]), where=a > 0)
    return np.clip(np.rint(np.concatenate([rgb, premult[:, :, 3:4]], axis=2)), 0, 255).astype(np.uint8)


def erase(base: np.ndarray, strength: np.ndarray) -> np.ndarray:
    """Lower alpha by `strength` (h, w) in [0, 1] (1 = fully transparent); colour is kept."""
    out = base.copy()
    new_alpha = np.rint(base[..., 3].astype(np.float32) * (1.0 - strength))
    out[..., 3] = np.where(strength > 0, new_alpha, base[..., 3]).astype(np.uint8)
    return out


def premultiplied_layer(rgba: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`rgba` (h, w, 4) 'over' through `weight` (h, w) in [0, 1] (already including the
    image's own alpha), precomputed for opaque destinations: (keep, premult), uint8 (h, w, 4),
    keep = 255 (1 - weight) and premult = rgb * weight with alpha 255 - keep, so
    blend_premultiplied keeps an opaque drawing exactly opaque."""
    w = weight[:, :, None] if weight.ndim == 2 else weight
    keep = np.repeat(np.rint(255.0 * (1.0 - w)).astype(np.uint8), 4, axis=2)
    premult = np.rint(rgba * w).astype(np.uint8)
    premult[:, :, 3] = 255 - keep[:, :, 3]
    return keep, premult


def blend_premultiplied(dst: np.ndarray, keep: np.ndarray, premult: np.ndarray) -> None:
    """In place, uint8, saturating: dst = dst * keep / 255 + premult (opaque destinations)."""
    cv2.multiply(dst, keep, dst=dst, scale=1.0 / 255.0)
    cv2.add(dst, premult, dst=dst)
