"""Takes keep the source's sound and the head motion (issues 15 and 16), Qt-free: a take
recorded from a video with a tone exports with the tone in sync (±1 frame), also when frames
were skipped or the video looped; export at a chosen size / fps / background reads back with
those; the head motion a take recorded is stored, reloaded and moves the exported character."""
from __future__ import annotations

import av
import numpy as np
import pytest
from PIL import Image

from model.head_motion import AXES, HeadPose, apply_to_image
from model.take_audio import frame_runs, take_audio
from model.take_export import ExportOptions, TakeSound, export_take, finish_take, retimed
from model.takes import Take, TakeRecorder, decode_take, encode_take, info_for
from tests.test_video_av import FLASH_FRAME, FPS, _source_with_tone, _tone_onset

REGIONS = ("CR0",)


@pytest.fixture(scope="module")
def pip():
    from model.character import BUNDLED_DIR, load_character
    return load_character(BUNDLED_DIR / "pip")


def record(times, head=None, fps=FPS) -> TakeRecorder:
    rec = TakeRecorder(REGIONS, fps, keep_frames=False)
    for i, t in enumerate(times):
        state = np.zeros(16, np.float32)
        rec.append(state, [-1], "tracked", triggers=(), time=t,
                   head=None if head is None else head[i])
    return rec


def sound_of(rec, source, name="take_1") -> Take:
    info, data = finish_take(rec, name, TakeSound(source))
    assert info.has_audio
    return decode_take(info, data)


def test_frame_runs_split_at_skips_and_loops():
    times = [i / FPS for i in (10, 11, 12, 14, 15, 0, 1)]
    assert frame_runs(times, FPS) == [(0, 3, 10 / FPS), (3, 2, 14 / FPS), (5, 2, 0.0)]


def test_a_take_from_a_video_with_a_tone_exports_with_the_tone_in_sync(tmp_path, pip):
    source = tmp_path / "tone.mp4"
    _source_with_tone(source)                     # tone from frame 30 (1 s) on
    first = 10
    take = sound_of(record([(first + i) / FPS for i in range(40)]), source)
    assert take.audio_rate == 48000 and len(take.audio) == round(40 * 48000 / FPS)
    onset = np.nonzero(np.abs(take.audio[:, 0]) > 3000)[0][0] / take.audio_rate
    assert abs(onset - (FLASH_FRAME - first) / FPS) <= 1 / FPS
    out = tmp_path / "take.mp4"
    export_take(None, take, pip, "mp4", out)
    assert abs(_tone_onset(out) - (FLASH_FRAME - first) / FPS) <= 1 / FPS


def test_skipped_frames_keep_each_frame_on_its_own_sound():
    rate, fps = 48000, 30.0
    samples = (np.arange(rate * 3) // (rate // 30)).astype(np.int16)[:, None]  # sample = frame no.
    times = [i / fps for i in (0, 1, 2, 5, 6, 7)]        # frames 3 and 4 were skipped
    audio = take_audio(samples, rate, 0.0, times, fps)
    per = rate // 30
    assert [int(audio[k * per + per // 2, 0]) for k in range(6)] == [0, 1, 2, 5, 6, 7]


def test_export_at_a_chosen_size_fps_and_background_reads_back_with_those(tmp_path, pip):
    size, fps, background = ExportOptions("320x240", 15, "#00ff00").parsed()
    take = record([i / FPS for i in range(30)]).take("take_1")
    out = tmp_path / "small.mp4"
    export_take(None, take, pip, "mp4", out, size=size, fps=fps, background=background)
    with av.open(str(out)) as c:
        stream = c.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(stream)]
        assert float(stream.average_rate) == pytest.approx(15.0)
    assert len(frames) == 15 and frames[0].shape == (240, 320, 3)     # same 1 s duration
    corner = frames[0][2, 2].astype(int)
    assert corner[1] > 200 and corner[0] < 60 and corner[2] < 60
    folder = tmp_path / "frames"
    export_take(None, take, pip, "png", folder, size=(160, 120),
                background=ExportOptions(background="transparent").parsed()[2])
    first = np.asarray(Image.open(sorted(folder.glob("*.png"))[0]))
    assert first.shape == (120, 160, 4) and first[0, 0, 3] == 0


def test_bad_export_options_are_one_clear_error():
    from model.errors import CoartError
    for options in (ExportOptions("big"), ExportOptions(background="green"),
                    ExportOptions(fps=-1)):
        with pytest.raises(CoartError) as err:
            options.parsed()
        assert "\n" not in str(err.value)


def test_head_motion_is_stored_in_the_take_and_moves_the_export(tmp_path, pip):
    poses = [HeadPose(roll=2.0 * i, x=0.01 * i) for i in range(6)]
    rec = record([i / FPS for i in range(6)], head=poses)
    take = rec.take("take_1")
    assert take.head.shape == (6, len(AXES))
    again = decode_take(info_for(take), encode_take(take))
    np.testing.assert_allclose(again.head, take.head)
    assert again.head_at(5) == HeadPose(*(float(v) for v in take.head[5]))
    moved, still = tmp_path / "moved", tmp_path / "still"
    export_take(None, again, pip, "png", moved,
                background=ExportOptions(background="transparent").parsed()[2])
    export_take(None, record([i / FPS for i in range(6)]).take("take_2"), pip, "png", still,
                background=ExportOptions(background="transparent").parsed()[2])
    a = [np.asarray(Image.open(p)) for p in sorted(moved.glob("*.png"))]
    b = [np.asarray(Image.open(p)) for p in sorted(still.glob("*.png"))]
    np.testing.assert_array_equal(a[0], b[0])                       # frame 0: no motion
    expected = apply_to_image(b[5], again.head_at(5))
    assert np.abs(a[5].astype(int) - expected.astype(int)).max() <= 1
    assert (a[5] != b[5]).any()


def test_a_take_without_motion_stores_no_head_and_retimes_keep_duration():
    take = record([i / FPS for i in range(30)]).take("take_1")
    assert take.head is None and take.audio is None
    half = retimed(take, 15.0)
    assert len(half) == 15 and half.fps == 15.0
