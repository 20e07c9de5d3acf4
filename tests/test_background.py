"""Backgrounds for export: parsing, filling the transparent surround, fitting to a size; the
bundled pip's transparent surround; `coart render --size --background`."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from model.background import (TRANSPARENT, Background, apply_background, export_frame,
                              fill_surround, fit_frame, parse_background, parse_size)
from model.character import load_character
from model.compositor import Compositor
from model.errors import RenderError


def test_parse_background():
    assert parse_background("#00FF7f") == Background((0, 255, 127))
    assert parse_background("transparent") is TRANSPARENT or parse_background("transparent").transparent
    assert parse_background(None) == Background((255, 255, 255))
    assert parse_background(None, default=None) is None
    for bad in ("green", "#12345", "#1234567", "rgb(0,0,0)"):
        with pytest.raises(RenderError, match="#RRGGBB"):
            parse_background(bad)


def test_parse_size():
    assert parse_size("640x700") == (640, 700)
    assert parse_size(None) is None
    for bad in ("640", "0x10", "10x-1", "axb", "9000x10"):
        with pytest.raises(RenderError, match="--size"):
            parse_size(bad)


def _disc() -> np.ndarray:
    img = np.zeros((40, 60, 4), np.uint8)
    yy, xx = np.mgrid[0:40, 0:60]
    inside = (xx - 30) ** 2 + (yy - 20) ** 2 < 15 ** 2
    img[inside] = (200, 30, 30, 255)
    return img


def test_background_fills_exactly_the_transparent_surround():
    img = _disc()
    green = apply_background(img, Background((0, 255, 0)))
    assert green.shape == (40, 60, 3)
    assert tuple(green[0, 0]) == (0, 255, 0)
    assert tuple(green[20, 30]) == (200, 30, 30)
    assert apply_background(img, TRANSPARENT) is img
    filled = fill_surround(img, Background((0, 0, 255)))
    assert filled.shape == (40, 60, 4) and (filled[:, :, 3] == 255).all()


def test_fit_keeps_aspect_and_pads_transparent():
    out = fit_frame(_disc(), (120, 120))
    assert out.shape == (120, 120, 4)
    assert out[5, 60, 3] == 0 and out[60, 60, 3] == 255      # letterbox margin, disc centre
    # No dark fringe: edge pixels keep the disc's colour (premultiplied resize).
    edge = (out[:, :, 3] > 0) & (out[:, :, 3] < 255)
    assert edge.any() and (out[edge, 0] > 150).all()
    assert export_frame(_disc(), (120, 120), Background((0, 0, 0))).shape == (120, 120, 3)


def test_pip_is_transparent_outside_the_character():
    pip = load_character("pip")
    neutral = pip.neutral
    h, w = neutral.shape[:2]
    assert neutral[0, 0, 3] == 0 and neutral[h - 1, w - 1, 3] == 0 and neutral[h // 2, 2, 3] == 0
    assert neutral[h // 2, w // 2, 3] == 255                    # the face is opaque
    assert 0.2 < (neutral[:, :, 3] == 0).mean() < 0.7
    # Compositing a full face keeps the silhouette: samples do not thicken its edge.
    state = np.ones(16, np.float32) * 0.9
    composite = Compositor(pip).composite(state)
    np.testing.assert_array_equal(composite[:, :, 3], neutral[:, :, 3])


def test_render_size_and_background(tmp_path):
    from app.cli import main
    from tests.test_render import take_states, write_csv

    states = write_csv(tmp_path / "take.csv", take_states(4))
    # A states render needs a project only for its template: the CLI always opens one, so use
    # the model API here and the CLI for the argument errors.
    from model.render import render_take
    result = render_take(None, load_character("pip"), tmp_path / "frames", states=states,
                         size=(200, 100), background=parse_background("#00ff00"))
    assert result.frames == 4
    first = np.asarray(Image.open(tmp_path / "frames" / "frame_00000.png"))
    assert first.shape == (100, 200, 4)
    assert tuple(first[0, 0]) == (0, 255, 0, 255) and tuple(first[50, 5]) == (0, 255, 0, 255)
    keep = render_take(None, load_character("pip"), tmp_path / "alpha", states=states,
                       background=TRANSPARENT)
    assert keep.frames == 4
    assert np.asarray(Image.open(tmp_path / "alpha" / "frame_00000.png"))[0, 0, 3] == 0
    with pytest.raises(Exception, match="transparent background needs alpha"):
        render_take(None, load_character("pip"), tmp_path / "t.mp4", states=states, background=TRANSPARENT)
    assert main(["render", str(tmp_path / "nope.coart"), "--states", str(states), "--character", "pip",
                 "--out", str(tmp_path / "x.mp4"), "--background", "greenish"]) == 2
