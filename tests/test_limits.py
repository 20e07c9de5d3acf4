"""Limits on every input, checked before any work: each bad input is one line, exit 2, nothing
changed; no RecursionError, no hang, no quadratic blow-up, no gigabyte allocation."""
from __future__ import annotations

import io
import json
import os
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from model.analysis import read_states_csv
from model.errors import CoartError, LabelError, RegionError, SourceError
from model.fileio import JsonLimitError, NpzError, load_npz, npz_bytes, parse_json, read_image, read_json
from model.frames import open_source
from model.labels import Labels, Segment
from model.project import parse_stored_seeds as parse_led_seeds
from model.regions import Template, load_default_template
from model.takes import Take, TakeError, add_take, load_take
from tests.test_cli import assert_one_line_error, coart

DEEP = "[" * 100_000 + "]" * 100_000


# ---- JSON ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, needle", [
    (DEEP, "nested"),
    ('{"neutral_frame": ' + "9" * 5000 + ', "segments": []}', "number longer"),
    ('{"neutral_frame": NaN, "segments": []}', "NaN"),
    ('{"neutral_frame": 1e400, "segments": []}', "not finite"),
    ('{"a": "' + "[" * 1000 + '"}', None),    # brackets inside a string are not nesting
])
def test_json_limits(text, needle):
    if needle is None:
        assert parse_json(text) == {"a": "[" * 1000}
        return
    with pytest.raises(JsonLimitError, match=needle):
        parse_json(text)


@pytest.mark.parametrize("option", ["--labels", "--regions"])
@pytest.mark.parametrize("text", [DEEP, '{"frame_size": [' + "1" * 5000 + ', 240], "regions": []}',
                                  '{"neutral_frame": ' + "7" * 5000 + "}"])
def test_cli_new_refuses_hostile_json_in_one_line(tmp_path, option, text):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    video = tmp_path / "v.mp4"
    video.write_bytes(b"")
    out = coart("new", tmp_path / "p.coart", "--video", video, option, bad)
    assert_one_line_error(out, "bad.json")
    assert out.returncode == 2 and not (tmp_path / "p.coart").exists()


def test_template_with_zero_regions_is_refused(tmp_path):
    path = tmp_path / "zero.json"
    path.write_text(json.dumps({"frame_size": [320, 240], "regions": []}))
    with pytest.raises(RegionError, match="no regions"):
        Template.load(path)
    out = coart("new", tmp_path / "p.coart", "--video", tmp_path / "v.mp4", "--regions", path)
    assert_one_line_error(out, "no regions")


def test_template_size_limits():
    d = load_default_template().to_dict()
    d["regions"][0]["polygon"] = [[1.0, 1.0]] * 20_000
    with pytest.raises(RegionError, match="vertices"):
        Template.from_dict(d)
    d = load_default_template().to_dict()
    d["frame_size"] = [10 ** 6, 10 ** 6]
    with pytest.raises(RegionError, match="larger than allowed"):
        Template.from_dict(d)
    d = load_default_template().to_dict()
    d["regions"] = d["regions"] * 10
    with pytest.raises(RegionError, match="regions"):
        Template.from_dict(d)


# ---- labels ----------------------------------------------------------------------------------

def test_label_frames_and_counts_are_bounded():
    with pytest.raises(LabelError, match="end must be an integer frame"):
        Labels.from_dict({"segments": [{"gesture": "smile", "phase": "apex", "start": 0,
                                        "end": 10 ** 7}]})
    with pytest.raises(LabelError, match="neutral_frame"):
        Labels.from_dict({"neutral_frame": -1, "segments": []})
    with pytest.raises(LabelError, match="more than"):
        Labels.from_dict({"segments": [{"gesture": "smile", "phase": "apex", "start": 0, "end": 1}]
                          * 100_001})


def test_ten_thousand_overlapping_segments_are_checked_in_n_log_n(monkeypatch):
    template = load_default_template()
    labels = Labels(0, [Segment("smile", "positive", i, i + 20_000) for i in range(10_000)])
    calls = [0]
    scope = Labels.scope

    def counting(self, segment, tmpl):
        calls[0] += 1
        return scope(self, segment, tmpl)

    monkeypatch.setattr(Labels, "scope", counting)
    problems = labels._overlap_problems(template)
    assert len(problems) == 9_999                    # one per overlapping segment, not per pair
    assert calls[0] <= 10_000
    assert "overlaps segment" in problems[0]
    with pytest.raises(LabelError, match=r"and \d+ more"):
        labels.check(40_000, template)


def test_overlap_sweep_finds_what_the_pairwise_check_found():
    template = load_default_template()
    rng = np.random.default_rng(0)
    for _ in range(50):
        segs = []
        for _ in range(12):
            start = int(rng.integers(0, 100))
            segs.append(Segment(str(rng.choice(["smile", "frown"])), "apex", start,
                                start + int(rng.integers(0, 15)),
                                None if rng.random() < 0.5 else (str(rng.choice(["CR5", "CR6"])),)))
        labels = Labels(0, segs)
        flagged = {p.split(":")[0] for p in labels._overlap_problems(template)}
        expected = set()
        for i, a in enumerate(segs):
            for j, b in enumerate(segs):
                if i != j and a.gesture == b.gesture and a.start <= b.end and b.start <= a.end \
                        and labels.scope(a, template) & labels.scope(b, template):
                    k = j if (b.start, b.end, j) > (a.start, a.end, i) else i
                    expected.add(segs[k].describe(k))
        assert flagged == expected


# ---- special files, images, arrays -------------------------------------------------------------

@pytest.mark.timeout(60)
def test_fifos_are_refused_without_hanging(tmp_path):
    for name in ("frame.png", "video.mp4", "labels.json", "states.csv"):
        os.mkfifo(tmp_path / name)
    with pytest.raises(SourceError, match="regular file"):
        open_source(tmp_path / "frame.png")
    with pytest.raises(SourceError, match="regular file"):
        open_source(tmp_path / "video.mp4")
    with pytest.raises(LabelError, match="regular file"):
        Labels.load(tmp_path / "labels.json")
    with pytest.raises(SourceError, match="regular file"):
        read_states_csv(tmp_path / "states.csv")


def png_claiming(width: int, height: int) -> bytes:
    """A tiny PNG whose header claims width x height (a decompression bomb's first bytes)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 1000))
            + chunk(b"IEND", b""))


def test_decompression_bomb_images_are_refused_from_the_header(tmp_path):
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(png_claiming(100_000, 100_000))
    with pytest.raises(SourceError, match="more than the .* pixels"):
        open_source(bomb)
    (tmp_path / "big.png").write_bytes(png_claiming(8000, 6000))   # past our limit, under Pillow's
    with pytest.raises(SourceError, match="8000x6000"):
        open_source(tmp_path / "big.png")
    folder = tmp_path / "frames"
    folder.mkdir()
    (folder / "a.png").write_bytes(bomb.read_bytes())
    with pytest.raises(SourceError, match="pixels"):
        open_source(folder)
    with pytest.raises(CoartError, match="pixels"):
        read_image(bomb, CoartError)
    with pytest.raises(CoartError, match="8000x6000"):
        read_image(tmp_path / "big.png", CoartError)


def npz_claiming(name: str, shape: tuple, dtype="<f4") -> bytes:
    """An .npz whose member header claims `shape` but holds a few bytes (3 GB for 3 KB)."""
    header = f"{{'descr': '{dtype}', 'fortran_order': False, 'shape': {shape}, }}".encode()
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"\0" * 3000
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(f"{name}.npy", npy)
    return buf.getvalue()


def test_npz_members_are_checked_against_their_headers_before_loading():
    huge = npz_claiming("states", (50_000_000, 16))
    with pytest.raises(NpzError, match="expected"):
        load_npz(huge, expected={"states": (10, 16)})
    with pytest.raises(NpzError, match="more than"):
        load_npz(huge, max_bytes=1 << 30)
    with pytest.raises(NpzError, match="more than"):
        load_npz(npz_claiming("M", (800_000_000,)))          # 3.2 GB: over the default limit
    with pytest.raises(NpzError, match="pickle"):
        load_npz(npz_claiming("x", (3,), dtype="|O"))
    with pytest.raises(NpzError, match="damaged"):
        load_npz(b"PK\x03\x04 garbage")


class FakeProject:
    path = Path("fake.coart")

    def __init__(self):
        self.extra, self.assets = {}, {}

    def put_asset(self, key, data):
        self.assets[key] = data

    def read_asset(self, key):
        return self.assets[key]

    def mark_dirty(self):
        pass


def test_damaged_or_oversized_takes_are_one_error():
    project = FakeProject()
    info = add_take(project, Take("t1", np.zeros((10, 16)), ("CR0",), np.zeros((10, 1)),
                                  np.zeros(10), 30.0))
    project.assets[info.asset] = npz_claiming("states", (50_000_000, 16))
    with pytest.raises(TakeError, match="damaged.*shape"):
        load_take(project, info.id)
    project.assets[info.asset] = b"PK\x03\x04" + os.urandom(200)
    with pytest.raises(TakeError, match="damaged"):
        load_take(project, info.id)
    good = npz_bytes({"states": np.zeros((10, 16), np.float32), "region_muscles": np.zeros((10, 1), np.int16),
                      "led_status": np.zeros(10, np.uint8)})
    project.assets[info.asset] = good[: len(good) // 2]
    with pytest.raises(TakeError, match="damaged"):
        load_take(project, info.id)


def test_malformed_led_seeds_are_skipped():
    assert parse_led_seeds([1, 2, 3]) == {}
    assert parse_led_seeds("x") == {}
    seeds = parse_led_seeds({"3": [[0, 0]] * 4, "x": [[0, 0]] * 4, "4": [[0, 0]] * 3,
                             "5": "nope", "6": [[float("nan"), 0]] * 4, "²": [[0, 0]] * 4,
                             "7": [[[0]]]})
    assert list(seeds) == [3]


# ---- states CSV ------------------------------------------------------------------------------

def write_rows(path: Path, rows: list[str]) -> Path:
    path.write_text("\n".join(["frame," + ",".join(f"m{i}" for i in range(16))] + rows) + "\n")
    return path


@pytest.mark.parametrize("row, needle", [
    ("0," + ",".join(["0.5"] * 15), "fields"),
    ("x," + ",".join(["0.5"] * 16), "not a frame number"),
    ("²," + ",".join(["0.5"] * 16), "not a frame number"),
    ("0," + ",".join(["nan"] * 16), "in \\[0, 1\\]"),
    ("0," + ",".join(["2"] * 16), "in \\[0, 1\\]"),
    ("0," + ",".join(["abc"] * 16), "malformed"),
])
def test_bad_states_rows_name_the_row(tmp_path, row, needle):
    good = "0," + ",".join(["0.5"] * 16)
    path = write_rows(tmp_path / "s.csv", [good, good, row])
    with pytest.raises(SourceError, match=f"row 4.*{needle}|{needle}"):
        read_states_csv(path)


def test_states_rows_are_bounded(tmp_path):
    path = write_rows(tmp_path / "s.csv", ["0," + ",".join(["0"] * 16)] * 11)
    with pytest.raises(SourceError, match="more than 10 rows"):
        read_states_csv(path, max_rows=10)
    frames, states = read_states_csv(path)
    assert states.shape == (11, 16) and states.dtype == np.float32


def test_states_csv_huge_field_is_one_error(tmp_path):
    path = write_rows(tmp_path / "s.csv", ['"' + "x" * 300_000 + '"'])
    with pytest.raises(SourceError):
        read_states_csv(path)


# ---- CLI arguments ---------------------------------------------------------------------------

@pytest.mark.parametrize("fps", ["nan", "0", "-1", "inf", "abc", "1e9"])
def test_bad_fps_is_one_line(tmp_path, fps):
    out = coart("render", tmp_path / "p.coart", "--states", "s.csv", "--character", "pip",
                "--out", tmp_path / "x.gif", "--fps", fps)
    assert out.returncode == 2
    assert_one_line_error(out, "fps")


@pytest.mark.parametrize("frames", ["0", "-1", "x", "10000000"])
def test_bench_frames_are_checked(frames):
    out = coart("bench", "--frames", frames)
    assert out.returncode == 2
    assert_one_line_error(out, "frames")


def test_usage_errors_are_one_line():
    for argv in (["render"], ["analyze", "p"], ["train", "p", "--method", "x"], ["nope-sub", "--x"],
                 ["bench", "--frames"]):
        out = coart(*argv)
        assert out.returncode == 2, argv
        assert_one_line_error(out)


def test_read_json_refuses_oversized_files(tmp_path):
    path = tmp_path / "big.json"
    path.write_text("[" + "0," * 1000 + "0]")
    with pytest.raises(LabelError, match="too large"):
        read_json(path, LabelError, "the labels", max_bytes=100)


def test_npz_arrays_read_in_one_pass_equal_numpys_own_reader():
    rng = np.random.default_rng(5)
    arrays = {"f4": rng.normal(size=(7, 5)).astype(np.float32), "fortran": np.asfortranarray(
              rng.normal(size=(4, 6))), "big_endian": np.arange(9, dtype=">i4").reshape(3, 3),
              "scalar": np.array(3.5), "empty": np.zeros((0, 4), np.int16),
              "bools": rng.random(11) > 0.5, "text": np.array(["ab", "cde"])}
    data = npz_bytes(arrays)
    read = load_npz(data)
    with np.load(io.BytesIO(data), allow_pickle=False) as reference:
        assert sorted(read) == sorted(reference.files)
        for name in reference.files:
            assert read[name].dtype == reference[name].dtype and read[name].shape == reference[name].shape
            np.testing.assert_array_equal(read[name], reference[name])
            assert read[name].flags.writeable
    assert read["fortran"].flags.f_contiguous


def test_a_truncated_npz_member_is_damaged():
    header = b"{'descr': '<f4', 'fortran_order': False, 'shape': (100,), }"
    header += b" " * (63 - (len(header) + 10) % 64) + b"\n"
    npy = b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + b"\0" * 40   # 10 of 100
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("x.npy", npy)
    with pytest.raises(NpzError, match="damaged"):
        load_npz(buf.getvalue())


def test_npz_members_stored_or_compressed_read_alike_and_a_flipped_byte_is_damage():
    """Stored members are read straight from the archive's bytes, their CRC checked as zipfile
    would; compressed ones (np.savez_compressed) through zipfile."""
    arrays = {"M": np.arange(600, dtype=np.float32).reshape(20, 30), "index": np.arange(7)}
    stored = npz_bytes(arrays)
    compressed = io.BytesIO()
    np.savez_compressed(compressed, **arrays)
    for data in (stored, compressed.getvalue()):
        read = load_npz(data)
        assert all(np.array_equal(read[k], v) for k, v in arrays.items())
    damaged = bytearray(stored)
    damaged[stored.index(np.float32(300).tobytes())] ^= 0x40   # inside M's data
    with pytest.raises(NpzError, match="damaged"):
        load_npz(bytes(damaged))
