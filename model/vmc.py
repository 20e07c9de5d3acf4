"""The face as ARKit blendshapes over the VMC protocol (OSC over UDP), for VSeeFace, VNyan,
Warudo and Unity / Blender rigs.

Per analysed frame a sender emits one ``/VMC/Ext/Blend/Val`` (name: string, value: float in
[0, 1]) for each of Apple's 52 ARKit blendshapes, then one ``/VMC/Ext/Blend/Apply``, all in one
OSC bundle per frame so that UDP cannot deliver the Apply before the values. Values are always
OSC floats (``0.0``, never the integer 0): receivers that type-check drop integers.

Sides: our muscles' ``_left`` is the *image's* left (the viewer's, DESIGN §2); an unmirrored
camera sees the subject's right side there. ARKit's ``Left`` is the *subject's* left. So by
default ``zygomatic_left`` drives ``mouthSmileRight``. A project whose camera mirrors the image
sets ``{"mirrored": true}`` in its mapping override, which swaps the sides back.

The default mapping (README, "Sending the face to other tools") is a table muscle ->
{blendshape: weight}; a blendshape driven by several muscles takes the largest weighted value.
A project overrides it with JSON (project.extra["vmc_mapping"] or a file):

    {"mirrored": false,
     "muscles": {"zygomatic_left": {"mouthSmileRight": 1.0, "cheekSquintRight": 0.3},
                 "mentalis": {}}}

Muscles named in "muscles" replace their default rows (``{}`` sends nothing for that muscle);
others keep the default.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from model.catalogue import MUSCLES, N_MUSCLES
from model.errors import CoartError

VAL_ADDRESS = "/VMC/Ext/Blend/Val"
APPLY_ADDRESS = "/VMC/Ext/Blend/Apply"
BONE_ADDRESS = "/VMC/Ext/Bone/Pos"
HEAD_BONE = "Head"
HEAD_METRES_PER_WIDTH = 0.1   # the LED quad is about 10 cm wide: pose x/y shares -> metres
EXTRA_KEY = "vmc_mapping"

# Apple's ARKit face blendshapes (ARFaceAnchor.BlendShapeLocation), in Apple's order.
ARKIT_BLENDSHAPES: tuple[str, ...] = (
    "eyeBlinkLeft", "eyeLookDownLeft", "eyeLookInLeft", "eyeLookOutLeft", "eyeLookUpLeft",
    "eyeSquintLeft", "eyeWideLeft",
    "eyeBlinkRight", "eyeLookDownRight", "eyeLookInRight", "eyeLookOutRight", "eyeLookUpRight",
    "eyeSquintRight", "eyeWideRight",
    "jawForward", "jawLeft", "jawRight", "jawOpen",
    "mouthClose", "mouthFunnel", "mouthPucker", "mouthLeft", "mouthRight",
    "mouthSmileLeft", "mouthSmileRight", "mouthFrownLeft", "mouthFrownRight",
    "mouthDimpleLeft", "mouthDimpleRight", "mouthStretchLeft", "mouthStretchRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper",
    "mouthPressLeft", "mouthPressRight", "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft", "mouthUpperUpRight",
    "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight",
    "cheekPuff", "cheekSquintLeft", "cheekSquintRight",
    "noseSneerLeft", "noseSneerRight",
    "tongueOut",
)
assert len(ARKIT_BLENDSHAPES) == 52

# Muscle (image side) -> {blendshape (subject side): weight}. "Left"/"Right" in the blendshape
# names below are the subject's: image-left muscles drive ...Right shapes.
DEFAULT_MAPPING: dict[str, dict[str, float]] = {
    "frontalis_left": {"browOuterUpRight": 1.0},
    "frontalis_medial": {"browInnerUp": 1.0},
    "frontalis_right": {"browOuterUpLeft": 1.0},
    "corrugator": {"browDownLeft": 1.0, "browDownRight": 1.0},
    "orbicularis_oculi_left": {"eyeSquintRight": 1.0, "cheekSquintRight": 0.5},
    "orbicularis_oculi_right": {"eyeSquintLeft": 1.0, "cheekSquintLeft": 0.5},
    "palpebral_left": {"eyeBlinkRight": 1.0},
    "palpebral_right": {"eyeBlinkLeft": 1.0},
    "levator_labii": {"noseSneerLeft": 1.0, "noseSneerRight": 1.0,
                      "mouthUpperUpLeft": 0.4, "mouthUpperUpRight": 0.4},
    "zygomatic_left": {"mouthSmileRight": 1.0},
    "zygomatic_right": {"mouthSmileLeft": 1.0},
    "risorius_left": {"mouthStretchRight": 1.0, "mouthDimpleRight": 0.5},
    "risorius_right": {"mouthStretchLeft": 1.0, "mouthDimpleLeft": 0.5},
    "triangularis_left": {"mouthFrownRight": 1.0},
    "triangularis_right": {"mouthFrownLeft": 1.0},
    "mentalis": {"mouthShrugLower": 1.0},
}


class VmcError(CoartError):
    """A VMC mapping override or an OSC target that cannot be used."""


def _swap_side(name: str) -> str:
    if name.endswith("Left"):
        return name[:-4] + "Right"
    if name.endswith("Right"):
        return name[:-5] + "Left"
    return name


class BlendshapeMapping:
    """16 muscle intensities -> 52 ARKit blendshape values, as one (52, 16) weight matrix."""

    def __init__(self, rows: Mapping[str, Mapping[str, float]], mirrored: bool = False):
        index = {name: i for i, name in enumerate(ARKIT_BLENDSHAPES)}
        self.rows = {m: dict(r) for m, r in rows.items()}
        self.mirrored = mirrored
        self.weights = np.zeros((len(ARKIT_BLENDSHAPES), N_MUSCLES), np.float32)
        for muscle in MUSCLES:
            for shape, weight in self.rows.get(muscle.name, {}).items():
                target = _swap_side(shape) if mirrored else shape
                self.weights[index[target], muscle.id] = weight

    def values(self, state: np.ndarray) -> np.ndarray:
        """float32 (52,) in [0, 1]: per blendshape the largest weight x intensity."""
        state = np.asarray(state, np.float32).reshape(-1)
        if state.shape != (N_MUSCLES,):
            raise VmcError(f"a state vector has {N_MUSCLES} intensities, got {state.shape[0]}")
        driven = self.weights * np.clip(np.nan_to_num(state), 0.0, 1.0)[None, :]
        return np.clip(driven.max(axis=1), 0.0, 1.0)

    def frame(self, state: np.ndarray) -> list[tuple[str, float]]:
        """(name, value) for all 52 blendshapes, values as Python floats."""
        return [(name, float(v)) for name, v in zip(ARKIT_BLENDSHAPES, self.values(state))]


def default_mapping() -> BlendshapeMapping:
    return BlendshapeMapping(DEFAULT_MAPPING)


def mapping_from_dict(data, where: str = "VMC mapping") -> BlendshapeMapping:
    """The default mapping with `data`'s overrides; VmcError naming `where` and the bad entry."""
    if not isinstance(data, Mapping):
        raise VmcError(f"{where}: must be a JSON object with \"muscles\" (and optionally \"mirrored\")")
    unknown = set(data) - {"muscles", "mirrored"}
    if unknown:
        raise VmcError(f"{where}: unknown key {sorted(unknown)[0]!r} (use \"muscles\", \"mirrored\")")
    mirrored = data.get("mirrored", False)
    if not isinstance(mirrored, bool):
        raise VmcError(f"{where}: \"mirrored\" must be true or false")
    overrides = data.get("muscles", {})
    if not isinstance(overrides, Mapping):
        raise VmcError(f"{where}: \"muscles\" must be an object muscle -> {{blendshape: weight}}")
    muscle_names = {m.name for m in MUSCLES}
    known_shapes = set(ARKIT_BLENDSHAPES)
    rows = {m: dict(r) for m, r in DEFAULT_MAPPING.items()}
    for muscle, row in overrides.items():
        if muscle not in muscle_names:
            raise VmcError(f"{where}: unknown muscle {muscle!r} (use the catalogue's names, "
                           f"e.g. zygomatic_left)")
        if not isinstance(row, Mapping):
            raise VmcError(f"{where}: muscle {muscle!r} needs an object {{blendshape: weight}}")
        for shape, weight in row.items():
            if shape not in known_shapes:
                raise VmcError(f"{where}: muscle {muscle!r}: {shape!r} is not one of the 52 ARKit "
                               f"blendshape names")
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not 0.0 <= weight <= 1.0:
                raise VmcError(f"{where}: muscle {muscle!r}: weight of {shape!r} must be a number "
                               f"in [0, 1], got {weight!r}")
        rows[muscle] = {shape: float(w) for shape, w in row.items()}
    return BlendshapeMapping(rows, mirrored)


def load_mapping(project=None, path: str | Path | None = None) -> BlendshapeMapping:
    """The mapping from a JSON file when `path` is given, else the project's override
    (project.extra["vmc_mapping"]), else the default."""
    if path is not None:
        # The bounded readers (model.fileio): no FIFO hang, no endless device, no deep nesting.
        from model.fileio import JsonLimitError, parse_json, read_regular_bytes
        path = Path(path)
        data = read_regular_bytes(path, VmcError, "the VMC mapping")
        try:
            mapping = parse_json(data)
        except JsonLimitError as err:
            raise VmcError(f"{path}: the VMC mapping is refused ({err})") from None
        except ValueError as err:   # not JSON, or not UTF-8 (UnicodeDecodeError)
            raise VmcError(f"{path}: the VMC mapping is not valid JSON ({err})") from None
        return mapping_from_dict(mapping, str(path))
    extra = getattr(project, "extra", None) or {}
    if EXTRA_KEY in extra:
        return mapping_from_dict(extra[EXTRA_KEY], f"project VMC mapping (extra[{EXTRA_KEY!r}])")
    return default_mapping()


def parse_osc_target(text: str) -> tuple[str, int]:
    """"HOST:PORT" -> (host, port); VmcError with one line when malformed."""
    host, sep, port = str(text).rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise VmcError(f"--osc {text!r}: expected HOST:PORT, e.g. 127.0.0.1:39539")
    return host, int(port)


class VmcSender:
    """Sends state vectors as VMC blendshape frames to host:port over UDP (python-osc)."""

    def __init__(self, host: str, port: int, mapping: BlendshapeMapping | None = None):
        try:
            from pythonosc.udp_client import SimpleUDPClient
        except ImportError as err:
            raise VmcError(f"OSC output needs python-osc (pip install python-osc): {err}") from None
        self.host, self.port = host, int(port)
        self.mapping = mapping or default_mapping()
        try:
            self.client = SimpleUDPClient(host, self.port)
        except OSError as err:
            raise VmcError(f"cannot send OSC to {host}:{port} ({err.strerror or err})") from None
        self.frames_sent = 0

    def bundle(self, state: np.ndarray, head=None):
        """One OSC bundle: 52 Val messages then Apply; with `head` (model.head_motion.HeadPose)
        first a /VMC/Ext/Bone/Pos "Head" (position in metres, rotation quaternion; Unity axes:
        y up, so the image's down is negative)."""
        from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
        from pythonosc.osc_message_builder import OscMessageBuilder

        builder = OscBundleBuilder(IMMEDIATELY)
        if head is not None:
            bone = OscMessageBuilder(address=BONE_ADDRESS)
            bone.add_arg(HEAD_BONE, OscMessageBuilder.ARG_TYPE_STRING)
            for v in (*head_position(head), *head_quaternion(head)):
                bone.add_arg(float(v), OscMessageBuilder.ARG_TYPE_FLOAT)
            builder.add_content(bone.build())
        for name, value in self.mapping.frame(state):
            message = OscMessageBuilder(address=VAL_ADDRESS)
            message.add_arg(name, OscMessageBuilder.ARG_TYPE_STRING)
            message.add_arg(value, OscMessageBuilder.ARG_TYPE_FLOAT)   # 0.0, never int 0
            builder.add_content(message.build())
        builder.add_content(OscMessageBuilder(address=APPLY_ADDRESS).build())
        return builder.build()

    def send_frame(self, state: np.ndarray, head=None) -> None:
        try:
            self.client.send(self.bundle(state, head))
        except OSError as err:
            raise VmcError(f"sending OSC to {self.host}:{self.port} failed ({err.strerror or err})") from None
        self.frames_sent += 1

    def close(self) -> None:
        sock = getattr(self.client, "_sock", None)
        if sock is not None:
            sock.close()


def head_position(head) -> tuple[float, float, float]:
    return (head.x * HEAD_METRES_PER_WIDTH, -head.y * HEAD_METRES_PER_WIDTH,
            head.scale * HEAD_METRES_PER_WIDTH)      # larger = nearer the camera


def head_quaternion(head) -> tuple[float, float, float, float]:
    """(x, y, z, w) of pitch about x, yaw about y, roll about z (degrees), applied z-x-y."""
    import math
    half = [math.radians(a) / 2 for a in (head.pitch, head.yaw, -head.roll)]
    cx, cy, cz = (math.cos(h) for h in half)
    sx, sy, sz = (math.sin(h) for h in half)
    # q = qy * qx * qz (Unity's order: z, then x, then y)
    w = cy * cx * cz + sy * sx * sz
    x = cy * sx * cz + sy * cx * sz
    y = sy * cx * cz - cy * sx * sz
    z = cy * cx * sz - sy * sx * cz
    return x, y, z, w


class FramePacer:
    """Realtime pacing: wait(i) returns when frame i is due (start + i / fps). A late frame is
    sent at once, and the schedule is not pushed back (no drift)."""

    def __init__(self, fps: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        if not fps or fps <= 0:
            raise VmcError(f"realtime pacing needs a positive frame rate, got {fps!r}")
        self.period = 1.0 / float(fps)
        self.clock, self.sleep = clock, sleep
        self.start: float | None = None

    def wait(self, index: int) -> None:
        now = self.clock()
        if self.start is None:
            self.start = now - index * self.period
        delay = self.start + index * self.period - now
        if delay > 0:
            self.sleep(delay)
