"""Sequential reading of a video takes the decoder's luma plane where it gives exactly the
grey of the BGR path (a grey video), and the BGR path where it does not (colour, other
decoders' rounding, no luma plane): either way the frames are those of random access, which
always goes through BGR (issue 12)."""
import cv2
import numpy as np
import pytest

from model.frames import (FULL_RANGE_GREY, LIMITED_RANGE_GREY, VideoFileSource, luma_to_grey_lut,
                          write_video)


def _grey_frames(n=12, seed=3):
    """Every grey level (a gradient) with noise and a moving bright blob."""
    rng = np.random.default_rng(seed)
    gradient = np.tile(np.linspace(0, 255, 320), (240, 1))
    frames = []
    for i in range(n):
        frame = gradient + rng.normal(0, 4, gradient.shape)
        cv2.circle(frame, (40 + 20 * i, 120), 12, 255, -1)
        frames.append(np.clip(frame, 0, 255).astype(np.uint8))
    return frames


def _write_opencv(path, frames, fourcc):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), 30.0, (320, 240))
    for frame in frames:
        writer.write(frame if frame.ndim == 3 else cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    writer.release()


def _sequential_and_random(path):
    with VideoFileSource(path) as source:
        return np.stack(list(source)), np.stack([source.read(i) for i in range(len(source))])


def _luma_of(path):
    with VideoFileSource(path) as source:
        cap, lut, first = source._sequential_capture()
        cap.release()
    return lut


def test_a_grey_h264_video_is_read_from_its_luma_plane_with_the_same_frames(tmp_path):
    path = tmp_path / "grey.mp4"
    write_video(path, _grey_frames(), fps=30)   # the studio's own writer: H.264 yuv420p
    assert _luma_of(path) is LIMITED_RANGE_GREY
    sequential, random_access = _sequential_and_random(path)
    assert sequential.shape == (12, 240, 320) and len(np.unique(sequential)) > 200
    np.testing.assert_array_equal(sequential, random_access)


def test_a_colour_video_is_read_through_bgr_with_the_same_frames(tmp_path):
    rng = np.random.default_rng(0)
    colour = [rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(6)]
    path = tmp_path / "colour.mp4"
    write_video(path, colour, fps=30)
    assert _luma_of(path) is None
    sequential, random_access = _sequential_and_random(path)
    np.testing.assert_array_equal(sequential, random_access)


@pytest.mark.parametrize("fourcc, suffix", [("mp4v", ".mp4"), ("MJPG", ".avi")])
def test_other_decoders_give_the_frames_of_random_access(tmp_path, fourcc, suffix):
    # OpenCV's mp4v and MJPEG files of a grey video carry a little chroma, so their BGR grey
    # is no function of the luma: they are read through BGR.
    path = tmp_path / f"grey{suffix}"
    _write_opencv(path, _grey_frames(8), fourcc)
    sequential, random_access = _sequential_and_random(path)
    np.testing.assert_array_equal(sequential, random_access)


def test_the_lut_is_chosen_only_when_it_is_exact():
    levels = np.arange(256, dtype=np.uint8).reshape(16, 16)
    assert luma_to_grey_lut(levels, cv2.LUT(levels, LIMITED_RANGE_GREY)) is LIMITED_RANGE_GREY
    assert luma_to_grey_lut(levels, levels.copy()) is FULL_RANGE_GREY
    off_by_one = cv2.LUT(levels, LIMITED_RANGE_GREY)
    off_by_one[3, 3] += 1
    assert luma_to_grey_lut(levels, off_by_one) is None
    assert luma_to_grey_lut(levels[:8], cv2.LUT(levels, LIMITED_RANGE_GREY)) is None   # shape
    assert luma_to_grey_lut(None, levels) is None
    assert LIMITED_RANGE_GREY[16] == 0 and LIMITED_RANGE_GREY[235] == 255
    assert LIMITED_RANGE_GREY[0] == 0 and LIMITED_RANGE_GREY[255] == 255


def test_reading_planes_leaves_opencv_logging_as_it_was(tmp_path):
    path = tmp_path / "grey.mp4"
    write_video(path, _grey_frames(4), fps=30)
    before = cv2.utils.logging.getLogLevel()
    with VideoFileSource(path) as source:
        first_two = iter(source)
        next(first_two)
        first_two.close()   # stopped early
        list(source)
    assert cv2.utils.logging.getLogLevel() == before


def test_the_decision_is_kept_for_the_next_reads(tmp_path):
    grey, colour = tmp_path / "grey.mp4", tmp_path / "colour.mp4"
    write_video(grey, _grey_frames(6), fps=30)
    rng = np.random.default_rng(1)
    write_video(colour, [rng.integers(0, 256, (240, 320, 3), dtype=np.uint8) for _ in range(4)], fps=30)
    for path, luma in ((grey, LIMITED_RANGE_GREY), (colour, None)):
        with VideoFileSource(path) as source:
            first = np.stack(list(source))
            assert source._luma_grey is luma and source._first_grey is None
            np.testing.assert_array_equal(np.stack(list(source)), first)
            np.testing.assert_array_equal(first, np.stack([source.read(i) for i in range(len(source))]))
