"""Microphone recording through the same code path as a sound device: lavfi's tone generator
stands in (no sound device on these machines); a missing device is one clear line."""
from __future__ import annotations

import numpy as np
import pytest

av = pytest.importorskip("av")

from model.audio_input import MicrophoneRecorder, sound_input_available
from model.errors import SourceError
from model.video_av import write_video_av


def test_missing_sound_device_is_one_clear_line(tmp_path):
    recorder = MicrophoneRecorder("hw:97,0")
    with pytest.raises(SourceError) as err:
        recorder.start(tmp_path / "mic.wav")
    message = str(err.value)
    assert "no sound input 'hw:97,0' (alsa)" in message and "\n" not in message
    assert not sound_input_available("hw:97,0")
    with pytest.raises(SourceError, match="never started"):
        MicrophoneRecorder().stop()


def test_recording_a_tone_and_muxing_it_into_a_take(tmp_path):
    recorder = MicrophoneRecorder("sine=frequency=1000:sample_rate=48000:duration=1", input_format="lavfi")
    recorder.start(tmp_path / "mic.wav")
    assert recorder.wait(timeout=20)         # the stand-in ends after 1 s of sound
    path = recorder.stop()
    assert recorder.seconds == pytest.approx(1.0, abs=0.05)
    with av.open(str(path)) as c:
        samples = np.concatenate([f.to_ndarray().reshape(-1) for f in c.decode(audio=0)])
    assert np.abs(samples).max() > 1000           # a tone, in s16
    frames = [np.full((32, 32, 3), 100, np.uint8)] * 15
    write_video_av(tmp_path / "take.mp4", frames, 30, audio_source=path)
    with av.open(str(tmp_path / "take.mp4")) as c:
        assert c.streams.audio and c.streams.audio[0].codec_context.name == "aac"
        seconds = sum(f.samples / f.sample_rate for f in c.decode(audio=0))
    assert seconds == pytest.approx(0.5, abs=1 / 30)
