"""Frame sources and video writing (model/frames.py)."""
import cv2
import numpy as np
import pytest

from model.errors import RenderError, SourceError
from model.frames import (ArraySource, CameraSource, ImageFolderSource, VideoFileSource, open_source,
                          write_video)


def numbered_frames(n, size=(320, 240)):
    """Frames that tell each other apart: a bright bar whose position is the frame number."""
    w, h = size
    frames = np.full((n, h, w), 40, np.uint8)
    for i in range(n):
        frames[i, :, 10 + 12 * i: 10 + 12 * i + 8] = 220
    return frames


def bar_position(frame):
    return int(np.argmax(frame.mean(axis=0) > 130))


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "take.mp4"
    write_video(path, numbered_frames(20), fps=25)
    return path


def test_video_round_trip(video):
    src = open_source(video)
    assert isinstance(src, VideoFileSource)
    assert len(src) == 20 and src.size == (320, 240) and src.scale == 1.0 and src.fps == 25
    frames = list(src)
    assert len(frames) == 20
    original = numbered_frames(20)
    for i, frame in enumerate(frames):
        assert frame.dtype == np.uint8 and frame.shape == (240, 320)
        assert np.abs(frame.astype(int) - original[i]).mean() < 3
        assert bar_position(frame) == 10 + 12 * i
    src.close()


def test_video_random_access_matches_sequential(video):
    with VideoFileSource(video) as src:
        sequential = list(src)
        for i in (15, 3, 4, 19, 0, 7, 6):
            np.testing.assert_array_equal(src.read(i), sequential[i])
        with pytest.raises(SourceError, match="frame 20"):
            src.read(20)


def test_colour_and_odd_size_are_scaled_to_the_working_size(tmp_path):
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[:, :320, 0] = 200  # a red left half
    write_video(tmp_path / "colour.mp4", [rgb] * 3, fps=30)
    src = open_source(tmp_path / "colour.mp4")
    assert src.size == (320, 240) and src.scale == 0.5
    frame = src.read(1)
    red_gray = cv2.cvtColor(np.array([[[200, 0, 0]]], np.uint8), cv2.COLOR_RGB2GRAY)[0, 0]
    assert abs(int(frame[120, 80]) - int(red_gray)) < 8 and frame[120, 240] < 8

    odd = ArraySource(np.zeros((2, 250, 333, 3), np.uint8))
    assert odd.size == (320, 240) and odd.scale == pytest.approx(320 / 333)
    assert odd.read(0).shape == (240, 320)
    wide = ArraySource(np.zeros((1, 360, 640), np.uint8))
    assert wide.size == (320, 180) and wide.scale == 0.5


def test_array_source_converts_rgb_like_opencv():
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (3, 240, 320, 3), dtype=np.uint8)
    src = open_source(frames)
    assert isinstance(src, ArraySource) and len(src) == 3
    np.testing.assert_array_equal(src.read(2), cv2.cvtColor(frames[2], cv2.COLOR_RGB2GRAY))
    assert len(list(src)) == 3


def test_image_folder_in_natural_order_ignores_other_files(tmp_path):
    frames = numbered_frames(12)
    for i, frame in enumerate(frames):
        ext = (".png", ".bmp", ".tif", ".png")[i % 4]
        cv2.imwrite(str(tmp_path / f"frame{i}{ext}"), frame)
    (tmp_path / "notes.txt").write_text("not an image")
    src = open_source(tmp_path)
    assert isinstance(src, ImageFolderSource) and len(src) == 12
    assert [bar_position(f) for f in src] == [10 + 12 * i for i in range(12)]
    np.testing.assert_array_equal(src.read(10), frames[10])


def test_image_folder_colour_jpeg_scaled(tmp_path):
    img = np.full((300, 400, 3), (30, 90, 200), np.uint8)  # BGR on disk
    cv2.imwrite(str(tmp_path / "a.jpg"), img)
    src = open_source(tmp_path / "a.jpg")
    assert src.size == (320, 240) and src.scale == pytest.approx(0.8)
    assert abs(int(src.read(0)[100, 100]) - int(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)[0, 0])) <= 3


def test_camera_interface_driven_by_a_video_file(video):
    cam = CameraSource(str(video))
    assert cam.count is None
    with pytest.raises(TypeError):
        len(cam)
    first = cam.read(0)
    rest = list(cam)
    assert bar_position(first) == 10 and len(rest) == 19 and bar_position(rest[-1]) == 10 + 12 * 19
    with pytest.raises(SourceError, match="stopped"):
        cam.read(0)
    cam.close()


def test_missing_camera_is_a_source_error():
    with pytest.raises(SourceError, match="camera 57"):
        open_source("camera:57")


def test_bad_inputs_raise_source_error_naming_the_path(tmp_path):
    missing = tmp_path / "nope.mp4"
    with pytest.raises(SourceError, match="nope.mp4"):
        open_source(missing)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(SourceError, match="empty"):
        open_source(empty)
    (empty / "readme.md").write_text("no images here")
    with pytest.raises(SourceError, match="no images"):
        open_source(empty)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"this is not a video" * 50)
    with pytest.raises(SourceError, match="junk.mp4"):
        open_source(junk)
    zero = tmp_path / "zero.mp4"
    zero.write_bytes(b"")
    with pytest.raises(SourceError, match="zero.mp4"):
        open_source(zero)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "x.png").write_bytes(b"\x89PNG garbage")
    with pytest.raises(SourceError, match="x.png"):
        open_source(broken)
    with pytest.raises(SourceError):
        open_source(np.zeros((0, 240, 320), np.uint8))
    with pytest.raises(SourceError):
        open_source(np.zeros((240, 320), np.uint8))
    with pytest.raises(SourceError):
        open_source(3.5)


def test_a_bad_image_inside_a_folder_names_the_file(tmp_path):
    cv2.imwrite(str(tmp_path / "1.png"), np.zeros((240, 320), np.uint8))
    cv2.imwrite(str(tmp_path / "2.png"), np.zeros((100, 100), np.uint8))
    (tmp_path / "3.png").write_bytes(b"broken")
    src = open_source(tmp_path)
    with pytest.raises(SourceError, match="2.png"):
        src.read(1)
    with pytest.raises(SourceError, match="3.png"):
        src.read(2)


def test_write_video_refuses_empty_and_mismatched_frames_leaving_nothing(tmp_path):
    with pytest.raises(RenderError, match="no frames"):
        write_video(tmp_path / "a.mp4", [], fps=30)
    with pytest.raises(RenderError, match="frame 1"):
        write_video(tmp_path / "b.mp4", [np.zeros((240, 320), np.uint8), np.zeros((100, 100), np.uint8)], 30)
    assert list(tmp_path.iterdir()) == []


def test_a_video_container_without_frames_is_a_source_error(tmp_path):
    path = tmp_path / "zero.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (320, 240))
    writer.release()
    with pytest.raises(SourceError, match="zero.mp4"):
        open_source(path)
