"""Output safety (DESIGN §5): an output is never an input, the session video, a file inside a
project, a symlink or a special file; every output is written under a temporary name, verified
and renamed, so an error, a cancel or Ctrl-C leaves nothing and an earlier file untouched."""
from __future__ import annotations

import errno
import hashlib
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from model import outputs
from model.analysis import read_states_csv, write_states_csv
from model.character import load_character
from model.errors import CancelledError, CoartError
from model.frames import count_video_frames, write_video
from model.outputs import OutputError, atomic_file, check_output_target
from model.render import render_take, write_gif
from tests.project_helpers import write_tiny_session
from tests.test_cli import assert_one_line_error, coart
from tests.test_render import take_states, write_csv

ROOT = Path(__file__).resolve().parents[1]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.fixture(scope="module")
def pip():
    return load_character("pip")


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """A project (video copied in), a linked project (session video outside), the source video
    and a states CSV, all in one folder."""
    folder = tmp_path_factory.mktemp("outputs")
    video, regions = write_tiny_session(folder)
    (folder / "regions.json").write_text(__import__("json").dumps(regions))
    for name, extra in (("p.coart", ()), ("linked.coart", ("--link-video",))):
        out = coart("new", folder / name, "--video", video, "--regions", folder / "regions.json", *extra)
        assert out.returncode == 0, out.stderr
    write_csv(folder / "take.csv", take_states())
    return folder


# ---- refused targets -------------------------------------------------------------------------

def test_readme_example_render_over_its_source_video_is_refused(setup):
    video = setup / "calib.mp4"
    before = digest(video)
    out = coart("render", setup / "p.coart", video, "--character", "pip", "--out", video)
    assert out.returncode == 2
    assert_one_line_error(out, "input")
    assert digest(video) == before and count_video_frames(video) == 40


def test_analyze_over_the_video_or_into_the_project_is_refused(setup):
    video, project = setup / "calib.mp4", setup / "p.coart"
    before, manifest = digest(video), digest(project / "project.json")
    for target in (video, project / "project.json", project / "states.csv", project / "media" / "x.csv"):
        out = coart("analyze", project, video, "--out", target)
        assert out.returncode == 2, target
        assert_one_line_error(out)
    assert digest(video) == before and digest(project / "project.json") == manifest
    assert not (project / "states.csv").exists()


def test_the_linked_session_video_is_refused(setup):
    video = setup / "calib.mp4"
    before = digest(video)
    out = coart("render", setup / "linked.coart", "--states", setup / "take.csv", "--character", "pip",
                "--out", video)
    assert_one_line_error(out, "input")
    assert digest(video) == before


def test_a_hard_link_to_an_input_is_refused(setup, tmp_path):
    alias = tmp_path / "alias.csv"
    os.link(setup / "take.csv", alias)
    with pytest.raises(OutputError, match="input"):
        check_output_target(alias, inputs=[setup / "take.csv"])


def test_symlinks_and_special_files_are_refused(setup, tmp_path):
    real = tmp_path / "real.mp4"
    real.write_bytes(b"keep me")
    link = tmp_path / "link.mp4"
    link.symlink_to(real)
    fifo = tmp_path / "pipe.gif"
    os.mkfifo(fifo)
    for target, needle in ((link, "symbolic link"), (fifo, "special file"), (Path("/dev/null"), "special")):
        out = coart("render", setup / "p.coart", "--states", setup / "take.csv", "--character", "pip",
                    "--out", target)
        assert_one_line_error(out, needle)
    assert real.read_bytes() == b"keep me" and link.is_symlink()


@pytest.mark.parametrize("name, needle", [
    ("adir", "is a folder"),
    ("missing/out", "does not exist"),
    ("afile.txt/out", "is a file, not a folder"),
])
def test_unusable_paths_are_one_line(setup, tmp_path, name, needle):
    for suffix in (".csv", ".gif", ".mp4"):
        (tmp_path / f"adir{suffix}").mkdir()
    (tmp_path / "afile.txt").write_text("x")
    for suffix in (".gif", ".mp4"):
        out = coart("render", setup / "p.coart", "--states", setup / "take.csv", "--character",
                    "pip", "--out", tmp_path / f"{name}{suffix}")
        assert_one_line_error(out, needle)
    out = coart("analyze", setup / "p.coart", setup / "calib.mp4", "--out", tmp_path / f"{name}.csv")
    assert_one_line_error(out, needle)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused(setup, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        out = coart("render", setup / "p.coart", "--states", setup / "take.csv", "--character", "pip",
                    "--out", ro / "x.gif")
        assert_one_line_error(out, "read-only")
    finally:
        ro.chmod(0o755)


def test_output_inside_the_character_or_input_folder_is_refused(tmp_path, pip):
    folder = tmp_path / "chars" / "mine"
    pip.duplicate("mine", folder)
    with pytest.raises(OutputError, match="input folder"):
        render_take(None, folder, folder / "x.gif", states=take_states())


# ---- atomic writes ---------------------------------------------------------------------------

def test_cancel_mid_render_leaves_nothing_and_keeps_an_earlier_file(tmp_path, pip):
    for name in ("a.mp4", "a.gif", "frames"):
        target = tmp_path / name
        render_take(None, pip, target, states=take_states(6))
        before = listing(tmp_path)
        calls = [0]

        def cancel():
            calls[0] += 1
            return calls[0] > 4

        with pytest.raises(CancelledError):
            render_take(None, pip, target, states=take_states(), cancel=cancel, force=True)
        assert listing(tmp_path) == before, name
        if name == "frames":
            assert len(list(target.iterdir())) == 6
        else:
            assert target.stat().st_size > 0


def test_keyboard_interrupt_mid_write_leaves_nothing(tmp_path, pip):
    def interrupt(fraction, text):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_take(None, pip, tmp_path / "x.gif", states=take_states(30), progress=interrupt)
    with pytest.raises(KeyboardInterrupt):
        render_take(None, pip, tmp_path / "x.mp4", states=take_states(30), progress=interrupt)
    assert listing(tmp_path) == []


def test_error_in_a_gif_leaves_no_partial(tmp_path):
    def frames():
        yield np.zeros((20, 20, 4), np.uint8)
        yield np.zeros((30, 20, 4), np.uint8)   # another size: an error after a frame is written

    with pytest.raises(CoartError, match="frame 1"):
        write_gif(tmp_path / "x.gif", frames(), 10)
    assert listing(tmp_path) == []


def test_gif_streams_every_frame_with_the_first_frames_palette(tmp_path, pip):
    states = take_states(8)
    result = render_take(None, pip, tmp_path / "x.gif", states=states, fps=10)
    with Image.open(tmp_path / "x.gif") as gif:
        assert gif.n_frames == result.frames == 8
        assert gif.info["loop"] == 0 and gif.info["duration"] == 100
        gif.seek(3)
        third = np.asarray(gif.convert("RGB"))
    assert third.shape == (pip.size[1], pip.size[0], 3)


def test_video_writer_verifies_the_frame_count(tmp_path, monkeypatch):
    target = tmp_path / "v.mp4"
    write_video(target, [np.zeros((48, 64), np.uint8)] * 3, 10)
    before = digest(target)
    from model import video_av
    real_write = video_av.VideoWriterAV.write

    def dropping_write(self, frame):   # a muxer that loses frames without an error
        if self.count < 2:
            real_write(self, frame)
        else:
            self.count += 1

    monkeypatch.setattr(video_av.VideoWriterAV, "write", dropping_write)
    with pytest.raises(OutputError, match="2 of 10 frames"):
        write_video(target, [np.zeros((48, 64), np.uint8)] * 10, 10)
    assert digest(target) == before and listing(tmp_path) == ["v.mp4"]


def test_disk_full_while_writing_a_csv_is_one_error_and_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "s.csv"
    target.write_text("old")

    def full(*a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(outputs, "_fsync_file", full)
    from model.regions import load_default_template
    with pytest.raises(OutputError, match="disk is full"):
        write_states_csv(target, [], load_default_template())
    assert target.read_text() == "old" and listing(tmp_path) == ["s.csv"]


FULL_DISK_SCRIPT = textwrap.dedent("""
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)       # writes past the limit fail with EFBIG
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), int(sys.argv[2])))
    from app.cli import main
    sys.exit(main(sys.argv[3:]))
""")


@pytest.mark.parametrize("suffix", [".mp4", ".gif", "/"])
def test_full_disk_render_exits_2_and_leaves_nothing(setup, tmp_path, suffix):
    """A file-size limit stands in for a full disk (the writes fail part-way)."""
    states = tmp_path / "long.csv"
    write_csv(states, take_states(60))
    target = str(tmp_path / "out") + suffix
    run = subprocess.run([sys.executable, "-c", FULL_DISK_SCRIPT, "x", "20000", "render",
                          str(setup / "p.coart"), "--states", str(states), "--character", "pip",
                          "--out", target], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 2, run.stderr
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert listing(tmp_path) == ["long.csv"]


# ---- PNG sequences ---------------------------------------------------------------------------

def test_png_sequence_needs_an_empty_folder_or_force_over_our_own_frames(tmp_path, pip):
    folder = tmp_path / "frames"
    render_take(None, pip, folder, states=take_states(10))
    with pytest.raises(OutputError, match="not empty"):
        render_take(None, pip, folder, states=take_states(4))
    result = render_take(None, pip, folder, states=take_states(4), force=True)
    assert result.frames == 4 and sorted(p.name for p in folder.iterdir()) == [
        f"frame_{i:05d}.png" for i in range(4)]   # no stale frames 4..9
    (folder / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match="notes.txt"):
        render_take(None, pip, folder, states=take_states(4), force=True)
    assert (folder / "notes.txt").read_text() == "mine" and len(list(folder.iterdir())) == 5
    empty = tmp_path / "empty"
    empty.mkdir()
    assert render_take(None, pip, empty, states=take_states(3)).frames == 3


def test_cli_force_replaces_an_earlier_png_sequence(setup, tmp_path):
    folder = tmp_path / "seq"
    args = ("render", setup / "p.coart", "--states", setup / "take.csv", "--character", "pip",
            "--out", folder)
    assert coart(*args).returncode == 0
    assert_one_line_error(coart(*args), "not empty")
    assert coart(*args, "--force").returncode == 0
    assert len(list(folder.iterdir())) == 12


# ---- stale temporaries and interruption ---------------------------------------------------------

def test_a_killed_writers_partial_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "s.csv"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".s.csv.{dead}-abcd1234.partial.csv"
    stale.write_text("half")
    with atomic_file(target) as tmp:
        tmp.write_text("whole")
    assert listing(tmp_path) == ["s.csv"] and target.read_text() == "whole"


def test_a_sequence_moved_aside_by_a_killed_writer_is_put_back(tmp_path, pip):
    target = tmp_path / "frames"
    render_take(None, pip, target, states=take_states(2))
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    target.rename(tmp_path / f".frames.{dead}-abcd1234.old")
    outputs.remove_stale_partials(target)
    assert listing(tmp_path) == ["frames", "frames/frame_00000.png", "frames/frame_00001.png"]


RENDER_SCRIPT = textwrap.dedent("""
    import sys, numpy as np
    from model.render import render_take
    from tests.test_render import take_states
    print("ready", flush=True)
    render_take(None, "pip", sys.argv[1], states=take_states(int(sys.argv[2])), force=True)
""")


def kill_during_render(target: Path, frames: int, delay: float, sig=signal.SIGKILL) -> bool:
    """Start a render of `frames` frames to `target`, signal it `delay` s after it started;
    True when the signal came while it was still rendering."""
    proc = subprocess.Popen([sys.executable, "-c", RENDER_SCRIPT, str(target), str(frames)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()
    try:
        proc.wait(timeout=delay)
        return False
    except subprocess.TimeoutExpired:
        proc.send_signal(sig)
        proc.wait(timeout=60)
        return True
    finally:
        proc.stdout.close()
        proc.stderr.close()


def check_after_kill(folder: Path, target: Path, before: str | None, frames: int) -> None:
    """The target is the earlier output untouched, or the complete new one; nothing else is
    visible (a killed writer's hidden temporary may remain until the next write)."""
    visible = [p for p in folder.iterdir() if not p.name.startswith(".")]
    assert visible == [target], visible
    if target.is_dir():
        assert len(list(target.iterdir())) in (2, frames)
    elif digest(target) != before:
        if target.suffix == ".mp4":
            assert count_video_frames(target) == frames
        else:
            with Image.open(target) as gif:
                assert gif.n_frames == frames


def run_kill_trials(tmp_path: Path, kills: int, seed: int = 0, frames: int = 120) -> int:
    rng = np.random.default_rng(seed)
    killed = trial = 0
    while killed < kills and trial < 2 * kills + 10:
        suffix = (".mp4", ".gif", "")[trial % 3]
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        target = folder / f"out{suffix}"
        render_take(None, "pip", target, states=take_states(2))
        before = None if target.is_dir() else digest(target)
        sig = signal.SIGINT if trial % 4 == 3 else signal.SIGKILL
        killed += kill_during_render(target, frames, float(rng.uniform(0.0, 2.0)), sig)
        check_after_kill(folder, target, before, frames)
        # The next render cleans the killed one's temporaries away.
        render_take(None, "pip", target, states=take_states(3), force=True)
        assert [p.name for p in folder.iterdir()] == [target.name]
        trial += 1
    return killed


def test_kill_during_render_a_few_times(tmp_path):
    assert run_kill_trials(tmp_path, 3) == 3


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_kill_during_render_200_times(tmp_path):
    assert run_kill_trials(tmp_path, 200, seed=1) >= 200


def test_ctrl_c_during_cli_render_exits_130_and_leaves_nothing(setup, tmp_path):
    states = tmp_path / "long.csv"
    write_csv(states, take_states(400))
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "render", str(setup / "p.coart"),
                             "--states", str(states), "--character", "pip", "--out",
                             str(tmp_path / "x.gif")], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    # Wait until the temporary GIF exists, i.e. rendering has started.
    for _ in range(600):
        if any(p.name.startswith(".x.gif.") for p in tmp_path.iterdir()) or proc.poll() is not None:
            break
        __import__("time").sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode in (130, 0), err
    if proc.returncode == 130:
        assert listing(tmp_path) == ["long.csv"], err
        assert "Traceback" not in err


def test_states_csv_round_trip_streamed(tmp_path):
    from model.regions import load_default_template
    from model.takes import Take
    states = take_states(50)
    take = Take("t", states, ("CR0",), np.zeros((50, 1)), np.zeros(50), 30.0)
    n = write_states_csv(tmp_path / "s.csv", take.frame_results(), load_default_template())
    frames, read = read_states_csv(tmp_path / "s.csv")
    assert n == 50 and (frames == np.arange(50)).all()
    np.testing.assert_allclose(read, states, atol=1e-4)


def test_take_exports_are_checked_and_atomic(setup, tmp_path, pip):
    from app.pages.perform import export_take
    from model.project import Project
    from model.takes import Take
    project = Project.open(setup / "linked.coart")      # its session video is calib.mp4
    take = Take("t1", take_states(5), tuple(project.template.names()),
                np.full((5, len(project.template.names())), -1), np.zeros(5), 30.0)
    real = tmp_path / "real.csv"
    real.write_text("keep")
    (tmp_path / "link.csv").symlink_to(real)
    before = digest(setup / "calib.mp4")
    for kind, target in (("csv", tmp_path / "link.csv"), ("json", setup / "linked.coart" / "t.json"),
                         ("mp4", setup / "calib.mp4")):
        with pytest.raises(OutputError):
            export_take(project, take, pip, kind, target)
    assert real.read_text() == "keep" and not (setup / "linked.coart" / "t.json").exists()
    assert digest(setup / "calib.mp4") == before
    export_take(project, take, pip, "json", tmp_path / "t.json")
    assert __import__("json").loads((tmp_path / "t.json").read_text())["name"] == "t1"
    export_take(project, take, pip, "csv", tmp_path / "t.csv")
    assert read_states_csv(tmp_path / "t.csv")[1].shape == (5, 16)
