"""Compositor pixels: feather profile, several CRs at once, fallback, transparency, speed."""
import numpy as np
import pytest

from model.character import Character
from model.compositor import Compositor, bench_composite, fallback_level, rect_feather
from model.regions import load_default_template

W, H = 320, 240


@pytest.fixture
def template():
    return load_default_template()


def grey_character(template, neutral_value=100, alpha=None):
    neutral = np.full((H, W, 4), neutral_value, np.uint8)
    neutral[:, :, 3] = 255 if alpha is None else alpha
    return Character.new("grey", template, neutral)


def put(ch, region, muscle, level, value, alpha=255):
    w, h = ch.rects[region][2:]
    img = np.full((h, w, 4), value, np.uint8)
    img[:, :, 3] = alpha
    ch.set_sample(region, muscle, level, img)


def state(**by_muscle):
    s = np.zeros(16, np.float32)
    for k, v in by_muscle.items():
        s[int(k[1:])] = v
    return s


def test_feather_profile():
    f = rect_feather(40, 30, 10)
    assert f.dtype == np.float32 and f.shape == (30, 40)
    assert f[0, 20] == 0.0 and f[15, 0] == 0.0 and f[29, 39] == 0.0
    assert f[15, 5] == pytest.approx(0.5) and f[5, 20] == pytest.approx(0.5)
    assert f[15, 1] == pytest.approx(0.1)
    assert np.all(f[10:20, 10:30] == 1.0)
    assert rect_feather(40, 30, 4)[15, 4] == 1.0 and rect_feather(40, 30, 4)[15, 2] == 0.5


def test_feathered_blend_pixels(template):
    ch = grey_character(template, 100)
    put(ch, "CR5", 9, 1, 200)
    x, y, w, h = ch.rects["CR5"]
    out = Compositor(ch).composite(state(m9=0.2))
    assert out.dtype == np.uint8 and out.shape == (H, W, 4)
    cy = y + h // 2
    assert out[cy, x + w // 2, 0] == 200                 # inside: the sample
    assert out[cy, x, 0] == 100                          # outermost pixel: neutral
    assert out[cy, x + 5, 0] == 150                      # half way through the border
    assert out[cy, x - 1, 0] == 100 and out[y - 1, x + w // 2, 0] == 100
    assert np.all(out[:, :, 3] == 255)


def test_sample_alpha_multiplies_the_feather(template):
    ch = grey_character(template, 100)
    put(ch, "CR5", 9, 1, 200, alpha=128)
    x, y, w, h = ch.rects["CR5"]
    out = Compositor(ch).composite(state(m9=0.1))
    assert abs(int(out[y + h // 2, x + w // 2, 0]) - 150) <= 1


def test_several_regions_in_one_frame(template):
    ch = grey_character(template, 100)
    put(ch, "CR3", 6, 4, 10)
    put(ch, "CR4", 5, 2, 60)
    put(ch, "CR8", 15, 3, 250)
    comp = Compositor(ch)
    out = comp.composite(state(m6=1.0, m5=0.4, m15=0.7))
    for region, value in (("CR3", 10), ("CR4", 60), ("CR8", 250)):
        x, y, w, h = ch.rects[region]
        assert out[y + h // 2, x + w // 2, 1] == value, region
    x, y, w, h = ch.rects["CR7"]
    assert out[y + h // 2, x + w // 2, 1] == 100
    assert comp.used_states(state(m6=1.0, m5=0.4, m15=0.7)) == [("CR3", 6, 4), ("CR4", 5, 2), ("CR8", 15, 3)]


def test_fallback_to_nearest_level_then_neutral(template):
    assert fallback_level({1, 4}, 2) == 1 and fallback_level({1, 4}, 3) == 4
    assert fallback_level({2, 4}, 3) == 2 and fallback_level(set(), 3) is None
    ch = grey_character(template, 100)
    put(ch, "CR5", 9, 1, 30)
    put(ch, "CR5", 9, 4, 220)
    comp = Compositor(ch)
    x, y, w, h = ch.rects["CR5"]
    centre = (y + h // 2, x + w // 2, 0)
    assert comp.composite(state(m9=0.4))[centre] == 30      # level 2 -> 1
    assert comp.composite(state(m9=0.6))[centre] == 220     # level 3 -> 4
    assert comp.composite(state(m13=0.9))[centre] == 100    # no frown at all -> neutral
    assert comp.composite(state())[centre] == 100


def test_strongest_muscle_of_a_region_wins(template):
    ch = grey_character(template, 100)
    put(ch, "CR5", 9, 2, 30)
    put(ch, "CR5", 13, 4, 220)
    x, y, w, h = ch.rects["CR5"]
    assert Compositor(ch).composite(state(m9=0.4, m13=0.9))[y + h // 2, x + w // 2, 0] == 220


def test_edits_show_on_next_frame(template):
    ch = grey_character(template, 100)
    comp = Compositor(ch)
    x, y, w, h = ch.rects["CR8"]
    assert comp.composite(state(m15=1))[y + h // 2, x + w // 2, 0] == 100
    put(ch, "CR8", 15, 4, 7)
    assert comp.composite(state(m15=1))[y + h // 2, x + w // 2, 0] == 7


def test_transparent_neutral_gets_over_alpha(template):
    ch = grey_character(template, 100, alpha=0)
    put(ch, "CR5", 9, 1, 200)
    x, y, w, h = ch.rects["CR5"]
    out = Compositor(ch).composite(state(m9=0.2))
    cy = y + h // 2
    assert tuple(out[cy, x + w // 2]) == (200, 200, 200, 255)
    assert out[cy, x + 5, 0] == 200 and abs(int(out[cy, x + 5, 3]) - 128) <= 1
    assert out[cy, x - 1, 3] == 0


def test_bad_state_shape(template):
    from model.errors import CharacterError
    with pytest.raises(CharacterError, match="16"):
        Compositor(grey_character(template)).composite(np.zeros(9))


def test_bench_nine_regions_is_fast():
    # The target is 0.2 ms; the bound here leaves room for a loaded shared CI machine.
    assert bench_composite(200) < 1.0


def test_the_projects_feather_width_is_the_one_every_render_uses(monkeypatch, tmp_path):
    """Setting "feather_width" is the feather of every composite of the project (issue 11)."""
    from types import SimpleNamespace

    import model.render as render
    from model.compositor import DEFAULT_FEATHER, feather_of
    assert feather_of(None) == DEFAULT_FEATHER
    project = SimpleNamespace(settings={"feather_width": 4})
    assert feather_of(project) == 4
    used = []

    class Recording(render.Compositor):
        def __init__(self, character, feather=DEFAULT_FEATHER):
            used.append(feather)
            super().__init__(character, feather)

    monkeypatch.setattr(render, "Compositor", Recording)
    states = np.zeros((2, 16), np.float32)
    render.render_take(None, "characters/pip", tmp_path / "a.gif", states=states)
    assert used == [DEFAULT_FEATHER]


def random_character(template, size, seed, transparent_corner=True):
    """Every state filled with random semi-transparent samples, a neutral with a transparent
    corner (the float path) and the template's rects (several overlap)."""
    rng = np.random.default_rng(seed)
    w, h = size
    neutral = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    neutral[:, :, 3] = 255
    if transparent_corner:
        neutral[: h // 3, : w // 3, 3] = rng.integers(0, 256, (h // 3, w // 3), dtype=np.uint8)
    ch = Character.new("random", template, neutral)
    for region, muscle, level in ch.states():
        if rng.random() < 0.8:            # a few empty states exercise the fallback
            _, _, rw, rh = ch.rects[region]
            ch.set_sample(region, muscle, level, rng.integers(0, 256, (rh, rw, 4), dtype=np.uint8))
    return ch


def random_states(template, n, rng):
    states = np.zeros((n, 16), np.float32)
    for r in template.regions:
        active = rng.random(n) < 0.6
        pick = rng.choice(np.asarray(r.muscles), size=n)
        states[np.arange(n)[active], pick[active]] = rng.uniform(0.0, 1.0, active.sum())
    # Hold some frames so that only a few CRs change between neighbours, as in a performance.
    hold = rng.random(n) < 0.5
    for i in np.flatnonzero(hold[1:]) + 1:
        keep = rng.random(16) < 0.8
        states[i, keep] = states[i - 1, keep]
    return states


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_incremental_composite_equals_the_full_composite_exactly(template, seed):
    ch = random_character(template, (200, 150), seed)
    rects = [ch.rects[r.name] for r in ch.regions]
    assert any(max(a[0], b[0]) < min(a[0] + a[2], b[0] + b[2])
               and max(a[1], b[1]) < min(a[1] + a[3], b[1] + b[3])
               for i, a in enumerate(rects) for b in rects[i + 1:]), "no overlapping rects"
    comp, reference = Compositor(ch), Compositor(ch)
    rng = np.random.default_rng(seed)
    out = None
    for s in random_states(template, 120, rng):
        fresh = comp.composite(s)                       # the internal frame, copied
        out = comp.composite(s, out) if out is not None else comp.composite(s, fresh.copy())
        full = reference.composite_full(s)
        np.testing.assert_array_equal(fresh, full)
        np.testing.assert_array_equal(out, full)


def test_incremental_composite_follows_edits_and_foreign_arrays(template):
    ch = random_character(template, (200, 150), 5, transparent_corner=False)
    comp = Compositor(ch)
    s = state(m9=0.9, m0=0.3)
    out = comp.composite(s, np.zeros((150, 200, 4), np.uint8))
    put(ch, "CR5", 9, 4, 11)                            # an edit rebuilds: the next frame is full
    np.testing.assert_array_equal(comp.composite(s, out), Compositor(ch).composite_full(s))
    other = np.full_like(out, 3)                        # not the array last filled: full composite
    np.testing.assert_array_equal(comp.composite(state(m0=0.3), other),
                                  Compositor(ch).composite_full(state(m0=0.3)))


def test_a_1024_px_character_composites_only_what_changed(template, monkeypatch):
    """Counted, not timed: an unchanged state blends nothing; one CR changing blends only the
    samples overlapping its rectangle."""
    from model.compositor import synthetic_character
    ch = synthetic_character(template, size=(1365, 1024))
    comp = Compositor(ch)
    blended = []
    real = Compositor._blend
    monkeypatch.setattr(Compositor, "_blend",
                        staticmethod(lambda dst, layer, src: (blended.append(layer.state),
                                                              real(dst, layer, src))))
    s = state(m0=0.5, m9=0.5, m15=0.9)
    out = comp.composite(s, np.empty((1024, 1365, 4), np.uint8))
    blended.clear()
    comp.composite(s, out)
    assert blended == []
    s2 = s.copy()
    s2[15] = 0.1                                       # CR8 changes level
    comp.composite(s2, out)
    assert {b[0] for b in blended} <= {"CR8", "CR5", "CR6", "CR7"} and ("CR8", 15, 1) in blended
    np.testing.assert_array_equal(out, Compositor(ch).composite_full(s2))


def test_an_edit_rebuilds_only_the_layer_of_the_sample_that_changed(template, monkeypatch):
    ch = random_character(template, (200, 150), 7, transparent_corner=False)
    comp = Compositor(ch)
    built = []
    real = Compositor._layer
    monkeypatch.setattr(Compositor, "_layer",
                        lambda self, state, *a: (built.append(state), real(self, state, *a))[1])
    s = state(m9=0.4, m0=0.9)
    comp.composite(s)
    assert sorted(built) == [("CR0", 0, 4), ("CR5", 9, 2)]   # built on first use only
    built.clear()
    put(ch, "CR5", 9, 2, 40)
    frame = comp.composite(s)
    assert built == [("CR5", 9, 2)]                     # the one edited; CR0's layer is kept
    np.testing.assert_array_equal(frame, Compositor(ch).composite_full(s))
    built.clear()
    x, y, w, h = ch.rects["CR0"]
    ch.set_rect("CR0", (x + 1, y, w, h))                # moved: that CR's layer, nothing else
    comp.composite(s)
    assert built == [("CR0", 0, 4)]
