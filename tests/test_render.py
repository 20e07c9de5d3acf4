"""Rendering: the bundled character, the three output kinds, two characters on one take, errors."""
import cv2
import numpy as np
import pytest
from PIL import Image

from model.character import Character, bundled_characters, load_character
from model.compositor import synthetic_character
from model.errors import CharacterError
from model.regions import load_default_template
from model.render import RenderError, contact_sheet, output_kind, render_take

N_FRAMES = 12


@pytest.fixture(scope="module")
def pip():
    return load_character("pip")


def take_states(n=N_FRAMES, seed=3) -> np.ndarray:
    """A little performance: each frame one random muscle per CR at a random intensity."""
    rng = np.random.default_rng(seed)
    template = load_default_template()
    states = np.zeros((n, 16), np.float32)
    for r in template.regions:
        states[np.arange(n), rng.choice(r.muscles, n)] = rng.uniform(0.0, 1.0, n)
    return states


def write_csv(path, states):
    rows = ["frame," + ",".join(f"m{i}" for i in range(16))]
    rows += [f"{i}," + ",".join(f"{v:.4f}" for v in s) for i, s in enumerate(states)]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_bundled_character_is_complete(pip):
    assert "pip" in bundled_characters()
    assert pip.problems == [] and len(pip.samples) == 64
    assert pip.fits(load_default_template()) == []
    sheet = contact_sheet(pip)
    w, h = pip.size
    assert sheet.shape == (17 * round(h / 2), 4 * round(w / 2), 3)


def test_render_bundled_character_to_png_folder(tmp_path, pip):
    states = take_states()
    result = render_take(None, pip, tmp_path / "frames", states=states)
    files = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert result.frames == len(files) == N_FRAMES and result.kind == "png"
    first = np.asarray(Image.open(files[0]))
    assert first.shape == (pip.size[1], pip.size[0], 4)
    assert not np.array_equal(first, pip.neutral)          # the take moves the face
    silent = render_take(None, pip, tmp_path / "silent", states=np.zeros((2, 16), np.float32))
    assert silent.frames == 2
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "silent" / "frame_00000.png")), pip.neutral)


def test_same_take_two_characters(tmp_path, pip):
    csv = write_csv(tmp_path / "take.csv", take_states())
    other = synthetic_character(load_default_template(), size=(200, 160))
    other.save(tmp_path / "other")
    a = render_take(None, pip, tmp_path / "pip.gif", states=csv)
    b = render_take(None, tmp_path / "other", tmp_path / "other.gif", states=csv)
    with Image.open(tmp_path / "pip.gif") as ga, Image.open(tmp_path / "other.gif") as gb:
        assert ga.n_frames == gb.n_frames == a.frames == b.frames == N_FRAMES
        assert ga.size == pip.size and gb.size == (200, 160)
        ga.seek(3)
        frame_a = np.asarray(ga.convert("RGB"))
    assert frame_a.std() > 10


def test_mp4_frame_count(tmp_path, pip):
    render_take(None, pip, tmp_path / "take.mp4", states=take_states(), fps=24)
    cap = cv2.VideoCapture(str(tmp_path / "take.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == N_FRAMES
    assert cap.get(cv2.CAP_PROP_FPS) == pytest.approx(24)
    cap.release()


def test_bad_requests_are_one_clear_error(tmp_path, pip):
    with pytest.raises(RenderError, match=r"\.avi"):
        output_kind(tmp_path / "x.avi")
    assert output_kind(tmp_path / "frames") == "png" and output_kind("a/b.GIF") == "gif"
    with pytest.raises(RenderError, match="nothing to render"):
        render_take(None, pip, tmp_path / "x.gif")
    with pytest.raises(RenderError, match="side by side"):
        render_take(None, pip, tmp_path / "x.gif", states=take_states(), side_by_side=True)
    with pytest.raises(CharacterError, match="not found"):
        render_take(None, "no-such-character", tmp_path / "x.gif", states=take_states())
    (tmp_path / "bad.csv").write_text("hello\n")
    from model.errors import CoartError
    with pytest.raises(CoartError, match="bad.csv"):
        render_take(None, pip, tmp_path / "x.gif", states=tmp_path / "bad.csv")


def test_progress_and_cancel(tmp_path, pip):
    from model.errors import CancelledError
    seen = []
    render_take(None, pip, tmp_path / "p.gif", states=take_states(), progress=lambda f, t: seen.append(f))
    assert seen[-1] == 1.0
    with pytest.raises(CancelledError):
        render_take(None, pip, tmp_path / "c.gif", states=take_states(), cancel=lambda: True)


def test_character_not_fitting_the_project_template(tmp_path, pip):
    class FakeProject:
        path = None
        template = load_default_template()
    odd = Character.new("odd", type("T", (), {"regions": FakeProject.template.regions[:3],
                                              "frame_size": (320, 240)})(), pip.neutral)
    with pytest.raises(CharacterError, match="no region 'CR3'"):
        render_take(FakeProject(), odd, tmp_path / "x.gif", states=take_states())


def test_gif_duration_is_the_takes(tmp_path, pip):
    """30 fps: delays alternate 30/40 ms (GIF counts centiseconds), summing to 1 s per 30 frames."""
    render_take(None, pip, tmp_path / "take.gif", states=take_states(30), fps=30)
    with Image.open(tmp_path / "take.gif") as gif:
        total = 0
        for k in range(gif.n_frames):
            gif.seek(k)
            total += gif.info["duration"]
    assert total == 1000
