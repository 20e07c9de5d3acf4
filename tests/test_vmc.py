"""VMC over OSC: a python-osc receiver on 127.0.0.1 counts what `coart analyze --osc` sends."""
from __future__ import annotations

import csv
import socket
import threading

import numpy as np
import pytest

pytest.importorskip("pythonosc")
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import ThreadingOSCUDPServer

from model.catalogue import N_MUSCLES, muscle_by_name
from model.vmc import (APPLY_ADDRESS, ARKIT_BLENDSHAPES, VAL_ADDRESS, BlendshapeMapping,
                       FramePacer, VmcError, VmcSender, default_mapping, load_mapping,
                       mapping_from_dict, parse_osc_target)
from tests.test_cli import assert_one_line_error, coart, session, trained  # noqa: F401 (fixtures)


class Receiver:
    """A python-osc server on 127.0.0.1 (a free port) recording every Val and Apply."""

    def __init__(self):
        self.values: list[tuple[str, object, str]] = []   # (name, value, OSC type of value)
        self.applies = 0
        self.frames: list[dict[str, float]] = []
        self._current: dict[str, float] = {}
        self.lock = threading.Lock()
        dispatcher = Dispatcher()
        dispatcher.map(VAL_ADDRESS, self._val)
        dispatcher.map(APPLY_ADDRESS, self._apply)
        self.server = ThreadingOSCUDPServer(("127.0.0.1", 0), dispatcher)
        self.server.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.port = self.server.server_address[1]
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05},
                                       daemon=True)

    def _val(self, address, name, value):
        with self.lock:
            self.values.append((name, value, type(value).__name__))
            self._current[name] = value

    def _apply(self, address):
        with self.lock:
            self.applies += 1
            self.frames.append(self._current)
            self._current = {}

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()

    def wait_for(self, applies: int, timeout: float = 20.0) -> None:
        """Until `applies` frames arrived (bounded: UDP on loopback is quick, the box is loaded)."""
        import time
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if self.applies >= applies:
                    return
            time.sleep(0.02)


def test_arkit_names_are_apples_52():
    assert len(set(ARKIT_BLENDSHAPES)) == 52
    for name in ("browInnerUp", "browOuterUpLeft", "eyeBlinkLeft", "eyeSquintLeft", "noseSneerLeft",
                 "mouthSmileLeft", "mouthFrownLeft", "mouthStretchLeft", "mouthDimpleLeft",
                 "mouthShrugLower", "jawOpen", "tongueOut"):
        assert name in ARKIT_BLENDSHAPES


def test_image_left_muscle_drives_the_subjects_right_shape():
    state = np.zeros(N_MUSCLES, np.float32)
    state[muscle_by_name("zygomatic_left").id] = 0.75
    values = dict(default_mapping().frame(state))
    assert values["mouthSmileRight"] == pytest.approx(0.75)
    assert values["mouthSmileLeft"] == 0.0
    mirrored = dict(mapping_from_dict({"mirrored": True}).frame(state))
    assert mirrored["mouthSmileLeft"] == pytest.approx(0.75)


def test_every_muscle_drives_some_blendshape_and_values_stay_in_range():
    mapping = default_mapping()
    assert (mapping.weights.max(axis=0) > 0).all()
    values = mapping.values(np.full(N_MUSCLES, 1.7, np.float32))
    assert ((values >= 0) & (values <= 1)).all()


def test_project_override_replaces_a_muscle_row():
    class FakeProject:
        extra = {"vmc_mapping": {"muscles": {"mentalis": {"mouthShrugUpper": 0.5},
                                             "zygomatic_left": {}}}}
    mapping = load_mapping(FakeProject())
    state = np.ones(N_MUSCLES, np.float32)
    values = dict(mapping.frame(state))
    assert values["mouthShrugUpper"] == pytest.approx(0.5)
    assert values["mouthShrugLower"] == 0.0
    assert values["mouthSmileRight"] == 0.0           # zygomatic_left sends nothing now
    assert values["mouthSmileLeft"] == 1.0            # the others keep the default


@pytest.mark.parametrize("bad, needle", [
    ({"muscles": {"zygomaticus": {}}}, "unknown muscle 'zygomaticus'"),
    ({"muscles": {"mentalis": {"chinUp": 1.0}}}, "'chinUp' is not one of the 52"),
    ({"muscles": {"mentalis": {"mouthShrugLower": 1.5}}}, "in [0, 1]"),
    ({"muscles": {"mentalis": {"mouthShrugLower": "1"}}}, "in [0, 1]"),
    ({"mirror": True}, "unknown key 'mirror'"),
    ([1, 2], "JSON object"),
])
def test_bad_override_is_one_clear_error(bad, needle):
    with pytest.raises(VmcError) as err:
        mapping_from_dict(bad, "map.json")
    assert needle in str(err.value) and "map.json" in str(err.value)


def test_mapping_file_that_is_not_json(tmp_path):
    path = tmp_path / "map.json"
    path.write_text("{not json")
    with pytest.raises(VmcError, match="map.json: the VMC mapping is not valid JSON"):
        load_mapping(path=path)


@pytest.mark.parametrize("text", ["localhost", "host:", ":9000", "h:0", "h:70000", "h:port"])
def test_bad_osc_target(text):
    with pytest.raises(VmcError, match="HOST:PORT"):
        parse_osc_target(text)


def test_osc_target_parses():
    assert parse_osc_target("127.0.0.1:39539") == ("127.0.0.1", 39539)


def test_sender_sends_floats_and_one_apply_per_frame():
    states = np.zeros((5, N_MUSCLES), np.float32)
    states[2, 9] = 0.5
    with Receiver() as rx:
        sender = VmcSender("127.0.0.1", rx.port)
        for s in states:
            sender.send_frame(s)
        sender.close()
        rx.wait_for(5)
    assert rx.applies == 5
    assert len(rx.values) == 5 * 52
    assert {t for _, _, t in rx.values} == {"float"}           # 0.0, never the integer 0
    assert rx.frames[2]["mouthSmileRight"] == pytest.approx(0.5)
    assert rx.frames[0]["mouthSmileRight"] == 0.0


def test_pacer_waits_for_each_frame_time_without_drift():
    now = [100.0]
    slept = []

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    pacer = FramePacer(25.0, clock=lambda: now[0], sleep=sleep)
    pacer.wait(0)
    pacer.wait(1)
    now[0] += 0.1           # a slow frame: the next is late, sent at once
    pacer.wait(2)
    pacer.wait(5)
    assert slept[0] == pytest.approx(0.04)
    assert len(slept) == 2 and now[0] == pytest.approx(100.2)


def test_analyze_osc_sends_one_apply_per_csv_row(session, trained, tmp_path):
    folder, _ = session
    states = tmp_path / "states.csv"
    with Receiver() as rx:
        out = coart("analyze", trained, folder / "perf.mp4", "--out", states,
                    "--osc", f"127.0.0.1:{rx.port}")
        assert out.returncode == 0, out.stderr
        rows = list(csv.reader(states.open()))[1:]
        rx.wait_for(len(rows))
    assert rx.applies == len(rows) == 60
    names = {n for n, _, _ in rx.values}
    assert names <= set(ARKIT_BLENDSHAPES)
    assert all(isinstance(v, float) and 0.0 <= v <= 1.0 for _, v, _ in rx.values)
    # The values follow the CSV: a frame with a smile in the CSV smiles on the wire.
    smile = [i for i, r in enumerate(rows) if float(r[1 + 9]) > 0 or float(r[1 + 10]) > 0]
    assert smile, "the performance has no smile frame"
    i = smile[0]
    assert max(rx.frames[i]["mouthSmileRight"], rx.frames[i]["mouthSmileLeft"]) > 0


def test_analyze_osc_bad_target_is_one_line(session, trained, tmp_path):
    folder, _ = session
    out = coart("analyze", trained, folder / "perf.mp4", "--out", tmp_path / "s.csv", "--osc", "nohost")
    assert_one_line_error(out, "HOST:PORT")


def test_realtime_needs_osc(session, trained, tmp_path):
    folder, _ = session
    out = coart("analyze", trained, folder / "perf.mp4", "--out", tmp_path / "s.csv", "--realtime")
    assert_one_line_error(out, "--realtime")


def test_analyze_osc_map_file_overrides_and_bad_file_is_one_line(session, trained, tmp_path):
    import json
    folder, _ = session
    bad = tmp_path / "bad_map.json"
    bad.write_text(json.dumps({"muscles": {"zygomatic_left": {"smile": 1.0}}}))
    out = coart("analyze", trained, folder / "perf.mp4", "--out", tmp_path / "s.csv",
                "--osc", "127.0.0.1:9", "--osc-map", bad)
    assert_one_line_error(out, "bad_map.json", "'smile' is not one of the 52")
    good = tmp_path / "map.json"
    good.write_text(json.dumps({"muscles": {"zygomatic_left": {}, "zygomatic_right": {}}}))
    with Receiver() as rx:
        out = coart("analyze", trained, folder / "perf.mp4", "--out", tmp_path / "s.csv",
                    "--osc", f"127.0.0.1:{rx.port}", "--osc-map", good)
        assert out.returncode == 0, out.stderr
        rx.wait_for(60)
    assert rx.applies == 60
    assert all(v == 0.0 for n, v, _ in rx.values if n.startswith("mouthSmile"))
