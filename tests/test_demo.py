"""The demo cache: generated once into COART_CACHE_DIR, reused, never half-complete."""
import json

import cv2
import numpy as np
import pytest

from model import demo
from model.errors import CancelledError


@pytest.fixture
def small_demo(tmp_path, monkeypatch):
    """A short demo (one take per gesture, 40 performance frames) in a private cache folder."""
    monkeypatch.setenv("COART_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(demo, "CALIBRATION_REPS", 1)
    monkeypatch.setattr(demo, "PERFORMANCE_FRAMES", 40)
    return tmp_path / "cache"


def count_frames(path):
    video = cv2.VideoCapture(str(path))
    n = 0
    while True:
        ok, frame = video.read()
        if not ok:
            break
        assert frame.shape == (240, 320, 3)
        n += 1
    video.release()
    return n


def test_demo_is_created_once_then_reused(small_demo):
    paths = demo.ensure_demo()
    assert paths.folder == small_demo
    labels = json.loads(paths.labels_json.read_text())
    last_frame = max(s["end"] for s in labels["segments"])
    assert count_frames(paths.train_video) > last_frame
    assert count_frames(paths.performance_video) == 40
    truth = np.load(paths.performance_truth_npy, allow_pickle=False)
    assert truth.shape == (40, 16) and truth.dtype == np.float32
    assert [r["name"] for r in json.loads(paths.regions_json.read_text())["regions"]] == \
        [f"CR{i}" for i in range(9)]
    stamps = {p: p.stat().st_mtime_ns for p in paths.files()}
    messages = []
    again = demo.ensure_demo(progress=lambda fraction, text: messages.append(text))
    assert again == paths
    assert {p: p.stat().st_mtime_ns for p in paths.files()} == stamps
    assert messages == ["demo ready"]
    assert sorted(p.name for p in small_demo.iterdir()) == sorted(
        [p.name for p in paths.files()] + [demo.STAMP_NAME])


def test_cancelled_generation_leaves_no_complete_looking_cache(small_demo):
    calls = []

    def cancel_on_the_second_check():
        calls.append(1)
        return len(calls) >= 2

    with pytest.raises(CancelledError):
        demo.ensure_demo(cancel=cancel_on_the_second_check)
    paths = demo.DemoPaths.in_folder(small_demo)
    assert not demo.is_complete(paths)
    assert not (small_demo / demo.STAMP_NAME).exists()
    assert not [p for p in small_demo.iterdir() if "partial" in p.name]
    demo.ensure_demo()
    assert demo.is_complete(paths)


def test_missing_file_or_other_version_is_regenerated(small_demo, monkeypatch):
    paths = demo.ensure_demo()
    paths.performance_truth_npy.unlink()
    assert not demo.is_complete(paths)
    demo.ensure_demo()
    assert demo.is_complete(paths)
    monkeypatch.setattr(demo, "PERFORMANCE_FRAMES", 41)
    assert not demo.is_complete(paths)
    demo.ensure_demo()
    assert np.load(paths.performance_truth_npy).shape == (41, 16)


def test_default_folder_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("COART_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert demo.demo_folder() == tmp_path / "coart-studio" / f"demo-v{demo.DEMO_VERSION}"
