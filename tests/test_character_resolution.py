"""A character's resolution is its own (issue 13 item 7): drawing sizes, the CR mapping from the
analysis frame, combinations of states, the brush engine's stroke maths, the state sheet."""
import numpy as np
import pytest

from model.character import (Character, blank_drawing, check_drawing_size, default_drawing_size,
                             load_character, scaled_template_rects)
from model.character_editing import (PointerSmoother, combination_vector, dab_shape,
                                     state_sheet)
from model.errors import CharacterError
from model.regions import load_default_template


def test_default_size_is_1024_high_with_the_templates_aspect():
    template = load_default_template()
    assert default_drawing_size(template) == (1365, 1024)
    assert default_drawing_size(template, 600) == (800, 600)


@pytest.mark.parametrize("size, message", [((20, 500), "64..16384"),
                                           (("a", 5), "whole numbers"), ((500, 20000), "64..16384"),
                                           ((10000, 8000), "Mpixel")])
def test_bad_drawing_sizes_are_one_clear_error(size, message):
    with pytest.raises(CharacterError, match=message):
        check_drawing_size(*size)


def test_a_blank_drawing_is_transparent_and_its_rects_map_the_template():
    template = load_default_template()
    w, h = default_drawing_size(template)
    blank = blank_drawing(w, h)
    assert blank.shape == (h, w, 4) and not blank[:, :, 3].any()
    ch = Character.new("big", template, blank)
    sx, sy = w / template.frame_size[0], h / template.frame_size[1]
    for region in template.regions:
        x0, y0, x1, y1 = region.bbox(tuple(template.frame_size))
        x, y, rw, rh = ch.rects[region.name]
        assert abs(x - x0 * sx) <= sx and abs(y - y0 * sy) <= sy
        assert abs(rw - (x1 - x0) * sx) <= 2 * sx and abs(rh - (y1 - y0) * sy) <= 2 * sy
    assert ch.rects == scaled_template_rects(template, w, h)


def test_combination_vector_one_muscle_per_cr_and_the_selected_state_wins():
    v = combination_vector({"CR5": (9, 0.9), "CR0": (0, 0.4)}, (("CR5", 11, 2), 0.3))
    assert v[9] == 0 and v[11] == pytest.approx(0.3) and v[0] == pytest.approx(0.4)
    assert combination_vector({}).sum() == 0


def test_pointer_smoothing_and_pressure_shapes():
    smoother = PointerSmoother((0.0, 0.0), 1.0, smoothing=0.5)
    point, pressure = smoother.follow((10.0, 0.0), 0.0)
    assert point.tolist() == [5.0, 0.0] and pressure == 0.5
    assert PointerSmoother((0, 0), smoothing=0.0).follow((3, 4))[0].tolist() == [3.0, 4.0]
    assert dab_shape(20, 1.0, True, True) == (20, 1.0)
    diameter, strength = dab_shape(20, 0.2, True, False)
    assert diameter == pytest.approx(20 * (0.1 + 0.9 * 0.2)) and strength == 1.0
    assert dab_shape(20, 0.2, False, True) == (20, 0.2)


def test_the_bundled_character_is_drawn_at_1024_px_with_a_transparent_surround():
    pip = load_character("pip")
    w, h = pip.size
    assert h >= 1024 and pip.problems == [] and len(pip.samples) == 64
    alpha = pip.neutral[:, :, 3]
    assert alpha[0, 0] == 0 and alpha[h // 2, w // 2] == 255
    edge = alpha[(alpha > 0) & (alpha < 255)]
    assert edge.size > 1000                                       # anti-aliased silhouette


def test_state_sheet_tiles_every_state_at_the_drawings_resolution():
    pip = load_character("pip")
    sheet = state_sheet(pip)
    widest = max(w for _, _, w, _ in pip.rects.values())
    assert sheet.ndim == 3 and sheet.shape[2] == 3
    assert sheet.shape[1] >= pip.levels * widest                  # tiles at full resolution
    rows = sum(len(r.muscles) for r in pip.regions)
    assert sheet.shape[0] >= rows * min(h for *_, h in pip.rects.values())


def test_a_mostly_empty_character_warns_and_names_its_blank_crs():
    from model.regions import load_default_template
    template = load_default_template()
    ch = Character.new("sketch", template, np.zeros((240, 320, 4), np.uint8))
    warning = ch.emptiness_warning()
    total = len(ch.states())
    assert warning.startswith(f"sketch has 0 of {total} states drawn") and "CR1" in warning
    for region, muscle, level in ch.states()[: total // 2 + 1]:
        x, y, w, h = ch.rects[region]
        ch.set_sample(region, muscle, level, np.full((h, w, 4), 255, np.uint8))
    assert ch.emptiness_warning() is None
