"""PyAV video output read back: H.264 mp4, alpha mov/webm, sound in sync, FFV1, GIF timing."""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

av = pytest.importorskip("av")

from model.errors import RenderError
from model.video_av import (gif_durations, gif_frame_plan, lossless_recorder, open_video_writer,
                            write_lossless_video, write_video_av)

FPS = 30
FLASH_FRAME = 30          # the source shows a white frame here, and its tone starts then
SAMPLE_RATE = 48000


def _frames(n: int, size=(64, 48), flash: int | None = None) -> list[np.ndarray]:
    w, h = size
    frames = []
    for i in range(n):
        img = np.full((h, w, 3), 40, np.uint8)
        img[:, : (i * 2) % w] = (200, 60, 30)
        if flash is not None and i >= flash:
            img[:] = 255
        frames.append(img)
    return frames


def _source_with_tone(path, n_frames=60, flash=FLASH_FRAME) -> None:
    """An mp4 (H.264 + AAC) whose picture turns white at `flash` and whose 1 kHz tone starts at
    the same instant (silence before)."""
    with av.open(str(path), "w") as out:
        video = out.add_stream("libx264", rate=FPS)
        video.width, video.height, video.pix_fmt = 64, 48, "yuv420p"
        audio = out.add_stream("aac", rate=SAMPLE_RATE)
        audio.layout = "mono"
        for i, img in enumerate(_frames(n_frames, flash=flash)):
            frame = av.VideoFrame.from_ndarray(img, format="rgb24")
            frame.pts = i
            frame.time_base = Fraction(1, FPS)
            out.mux(video.encode(frame))
        out.mux(video.encode(None))
        total = n_frames * SAMPLE_RATE // FPS
        t = np.arange(total) / SAMPLE_RATE
        tone = np.where(t >= flash / FPS, 0.5 * np.sin(2 * np.pi * 1000 * t), 0.0).astype(np.float32)
        for start in range(0, total, 1024):
            chunk = tone[start:start + 1024]
            frame = av.AudioFrame.from_ndarray(chunk[None, :], format="fltp", layout="mono")
            frame.sample_rate = SAMPLE_RATE
            frame.pts = start
            frame.time_base = Fraction(1, SAMPLE_RATE)
            out.mux(audio.encode(frame))
        out.mux(audio.encode(None))


def _video_info(path):
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(s)]
        return s.codec_context.name, s.codec_context.pix_fmt, frames


def _flash_time(path) -> float:
    with av.open(str(path)) as c:
        for f in c.decode(video=0):
            if f.to_ndarray(format="rgb24").mean() > 200:
                return float(f.pts * f.time_base)
    raise AssertionError("no white frame")


def _tone_onset(path) -> float:
    with av.open(str(path)) as c:
        s = c.streams.audio[0]
        for f in c.decode(s):
            peak = np.abs(f.to_ndarray().astype(np.float64)).max(axis=0)
            scale = 32768.0 if f.format.name.startswith("s16") else 1.0
            loud = np.nonzero(peak / scale > 0.1)[0]
            if len(loud):
                step = 1 if f.format.is_planar else len(f.layout.channels)
                return float(f.pts * f.time_base) + loud[0] // step / f.sample_rate
    raise AssertionError("no tone")


def _audio_duration(path) -> float:
    with av.open(str(path)) as c:
        return sum(f.samples / f.sample_rate for f in c.decode(audio=0))


def test_mp4_is_h264_yuv420p_with_every_frame(tmp_path):
    out = tmp_path / "take.mp4"
    assert write_video_av(out, _frames(45, size=(65, 49)), FPS) == 45
    codec, pix_fmt, frames = _video_info(out)
    assert (codec, pix_fmt) == ("h264", "yuv420p")
    assert len(frames) == 45
    assert frames[0].shape == (50, 66, 3)            # padded to even for 4:2:0
    with av.open(str(out)) as c:
        first = next(c.decode(video=0))
        assert first.color_range == 1                # limited range, not yuvj420p
        assert abs(float(c.streams.video[0].average_rate) - FPS) < 1e-6
    # The content survives: frame 20's red band is where it was drawn.
    assert abs(int(frames[20][10, 5, 0]) - 200) < 16


def test_rgba_frames_in_mp4_are_flattened_over_the_background(tmp_path):
    rgba = np.zeros((32, 32, 4), np.uint8)
    out = tmp_path / "flat.mp4"
    write_video_av(out, [rgba] * 3, FPS, background=(0, 255, 0))
    _, _, frames = _video_info(out)
    assert frames[0][16, 16, 1] > 230 and frames[0][16, 16, 0] < 30


def _transparent_character(n=8, size=(64, 48)) -> list[np.ndarray]:
    w, h = size
    out = []
    for i in range(n):
        img = np.zeros((h, w, 4), np.uint8)
        img[12:36, 16 + i:40 + i] = (220, 40, 40, 255)
        out.append(img)
    return out


def test_mov_is_prores_4444_with_alpha(tmp_path):
    out = tmp_path / "alpha.mov"
    write_video_av(out, _transparent_character(), FPS)
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.codec_context.name == "prores"
        assert s.codec_context.pix_fmt.startswith("yuva444p")
        frames = [f.to_ndarray(format="rgba") for f in c.decode(s)]
    assert len(frames) == 8
    assert frames[0][2, 2, 3] == 0                    # surround transparent
    assert frames[0][24, 28, 3] == 255                # character opaque
    assert abs(int(frames[0][24, 28, 0]) - 220) < 8


def test_webm_is_vp9_with_alpha(tmp_path):
    out = tmp_path / "alpha.webm"
    write_video_av(out, _transparent_character(), FPS)
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.codec_context.name == "vp9"
        assert s.metadata.get("alpha_mode") == "1"
        decoder = av.CodecContext.create("libvpx-vp9", "r")   # FFmpeg's own vp9 drops alpha
        frames = [f.to_ndarray(format="rgba") for p in c.demux(s) for f in decoder.decode(p)]
    assert len(frames) == 8
    assert frames[3][2, 2, 3] < 8
    assert frames[3][24, 30, 3] > 247


def test_alpha_in_mp4_is_refused(tmp_path):
    with pytest.raises(RenderError, match="no alpha"):
        open_video_writer(tmp_path / "x.mp4", FPS, (32, 32), alpha=True)


@pytest.mark.parametrize("suffix", [".mp4", ".mov", ".webm"])
def test_source_sound_is_kept_in_sync(tmp_path, suffix):
    source = tmp_path / "source.mp4"
    _source_with_tone(source)
    assert abs(_tone_onset(source) - _flash_time(source)) < 1.0 / FPS
    out = tmp_path / f"render{suffix}"
    write_video_av(out, _frames(60, flash=FLASH_FRAME), FPS, audio_source=source)
    flash, onset = _flash_time(out), _tone_onset(out)
    assert abs(flash - FLASH_FRAME / FPS) < 1e-6
    assert abs(onset - flash) <= 1.0 / FPS
    assert abs(_audio_duration(out) - 60 / FPS) <= 1.0 / FPS


def test_sound_follows_an_offset_start(tmp_path):
    """Rendering from source frame 10 on: frame 20 is the flash, and so is the tone."""
    source = tmp_path / "source.mp4"
    _source_with_tone(source)
    out = tmp_path / "cut.mp4"
    write_video_av(out, _frames(60, flash=FLASH_FRAME)[10:], FPS, audio_source=source,
                   audio_offset_frames=10)
    assert abs(_flash_time(out) - 20 / FPS) < 1e-6
    assert abs(_tone_onset(out) - 20 / FPS) <= 1.0 / FPS
    assert abs(_audio_duration(out) - 50 / FPS) <= 1.0 / FPS


def test_a_source_without_sound_gives_a_silent_video(tmp_path):
    silent = tmp_path / "silent.mp4"
    write_video_av(silent, _frames(10), FPS)
    out = tmp_path / "out.mp4"
    with open_video_writer(out, FPS, (64, 48), audio_source=silent) as writer:
        assert not writer.has_audio
        for f in _frames(10):
            writer.write(f)
    with av.open(str(out)) as c:
        assert not c.streams.audio


def test_ffv1_recording_is_lossless(tmp_path):
    rng = np.random.default_rng(0)
    grey = [rng.integers(0, 256, (48, 64), dtype=np.uint8) for _ in range(5)]
    out = tmp_path / "calibration.mkv"
    assert write_lossless_video(out, grey, FPS) == 5
    with av.open(str(out)) as c:
        assert c.streams.video[0].codec_context.name == "ffv1"
        back = [f.to_ndarray(format="gray") for f in c.decode(video=0)]
    assert len(back) == 5 and all(np.array_equal(a, b) for a, b in zip(grey, back))
    # The engine's frame sources (OpenCV) read it too.
    from model.frames import open_source
    src = open_source(out, working_size=(64, 48))
    try:
        assert len(src) == 5 and np.array_equal(src.read(3), grey[3])
    finally:
        src.close()


def test_lossless_recorder_streams_frames(tmp_path):
    out = tmp_path / "live.mkv"
    with lossless_recorder(out, 25, (32, 24)) as rec:
        for i in range(4):
            rec.write(np.full((24, 32), i * 60, np.uint8))
    with av.open(str(out)) as c:
        assert [int(f.to_ndarray(format="gray")[0, 0]) for f in c.decode(video=0)] == [0, 60, 120, 180]


def test_writer_errors_are_one_render_error(tmp_path):
    with pytest.raises(RenderError, match="unknown video type"):
        open_video_writer(tmp_path / "x.avi", FPS, (32, 32))
    with pytest.raises(RenderError, match="no frames"):
        write_video_av(tmp_path / "empty.mp4", [], FPS)
    (tmp_path / "a_file").write_text("not a folder")
    with pytest.raises(RenderError, match="x.mp4"):
        open_video_writer(tmp_path / "a_file" / "x.mp4", FPS, (32, 32))
    (tmp_path / "folder.mp4").mkdir()
    with pytest.raises(RenderError, match="is a folder"):
        open_video_writer(tmp_path / "folder.mp4", FPS, (32, 32))
    writer = open_video_writer(tmp_path / "size.mp4", FPS, (32, 32))
    with pytest.raises(RenderError, match="is 16x16"):
        writer.write(np.zeros((16, 16, 3), np.uint8))
    writer.abort()


# ---- GIF -----------------------------------------------------------------------------------

def test_gif_durations_alternate_and_sum_to_the_take():
    d = gif_durations(30, 30)
    assert set(d) == {30, 40}
    assert sum(d) == 1000
    assert sum(gif_durations(31, 30)) == 1030
    assert gif_durations(5, 25) == [40] * 5
    assert sum(gif_durations(100, 29.97)) == round(100 / 29.97 * 100) * 10


def test_gif_above_50_fps_drops_frames_rather_than_playing_slow():
    plan = gif_frame_plan(120, 60)
    assert all(d >= 20 for _, d in plan)
    assert sum(d for _, d in plan) == 2000
    assert 2000 // 30 <= len(plan) <= 2000 // 20     # every kept frame lasts 20 or 30 ms


def test_gif_total_duration_within_2_percent(tmp_path):
    from PIL import Image

    from model.render import write_gif      # the one GIF writer (streamed)
    out = tmp_path / "take.gif"
    n = 45
    write_gif(out, _frames(n), FPS)
    with Image.open(out) as gif:
        total = 0
        for k in range(gif.n_frames):
            gif.seek(k)
            total += gif.info["duration"]
    assert abs(total - n / FPS * 1000) <= 0.02 * n / FPS * 1000


def test_an_unreadable_audio_source_is_one_render_error(tmp_path):
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(b"not a video at all")
    with pytest.raises(RenderError, match="bad.mp4"):
        open_video_writer(tmp_path / "out.mp4", FPS, (32, 32), audio_source=bad)


def test_lazy_writer_has_the_render_writers_protocol(tmp_path):
    from model.video_av import LazyVideoWriter
    frames = _transparent_character(4)
    mov = LazyVideoWriter(tmp_path / "take.mov", FPS)
    for f in frames:
        mov.write(f)
    mov.close()
    assert mov.count == 4
    with av.open(str(tmp_path / "take.mov")) as c:
        assert c.streams.video[0].codec_context.pix_fmt.startswith("yuva")
    mp4 = LazyVideoWriter(tmp_path / "take.mp4", FPS, background=(0, 0, 255))
    for f in frames:
        mp4.write(f)
    mp4.close()
    _, pix_fmt, back = _video_info(tmp_path / "take.mp4")
    assert pix_fmt == "yuv420p" and len(back) == 4 and back[0][2, 2, 2] > 230   # blue surround
    with pytest.raises(RenderError, match="no frames"):
        LazyVideoWriter(tmp_path / "none.mp4", FPS).close()
    with pytest.raises(RenderError, match="unknown video type"):
        LazyVideoWriter(tmp_path / "x.flv", FPS)


def test_alpha_of_the_bundled_transparent_character_survives_mov_and_webm(tmp_path):
    from model.character import load_character
    from model.compositor import Compositor
    pip = load_character("pip")
    state = np.zeros(16, np.float32)
    state[[9, 10]] = 0.8
    frames = [Compositor(pip).composite(state)] * 3
    alpha = frames[0][:, :, 3].astype(int)
    write_video_av(tmp_path / "pip.mov", frames, FPS)
    with av.open(str(tmp_path / "pip.mov")) as c:
        back = next(c.decode(video=0)).to_ndarray(format="rgba")
    assert np.abs(back[:, :, 3].astype(int) - alpha).max() <= 1        # ProRes alpha: lossless
    write_video_av(tmp_path / "pip.webm", frames, FPS)
    with av.open(str(tmp_path / "pip.webm")) as c:
        decoder = av.CodecContext.create("libvpx-vp9", "r")
        back = next(f for p in c.demux(c.streams.video[0]) for f in decoder.decode(p)).to_ndarray(format="rgba")
    diff = np.abs(back[:, :, 3].astype(int) - alpha)
    assert diff.mean() < 3 and diff[alpha == 0].max() < 16 and diff[alpha == 255].mean() < 2


def test_sound_shorter_than_the_video_is_padded_with_silence(tmp_path):
    source = tmp_path / "source.mp4"
    _source_with_tone(source)                 # 2 s of sound
    out = tmp_path / "long.mov"
    write_video_av(out, _frames(20), FPS, audio_source=source, audio_offset_frames=1000)
    assert abs(_audio_duration(out) - 20 / FPS) <= 1.0 / FPS
    out = tmp_path / "longer.mp4"
    write_video_av(out, _frames(90), FPS, audio_source=source)          # 3 s of picture
    assert abs(_audio_duration(out) - 90 / FPS) <= 1.0 / FPS
