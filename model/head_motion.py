"""Head motion transfer (issue 16 §5): the registration's four points against the reference
(neutral) ones give the head's roll, scale and translation (a least-squares similarity), and a
rough yaw / pitch from the quad's shape (the nearer side of a turned head looks taller / wider);
each axis has a gain and a dead zone, off by default. The character follows by an affine warp
of its composite (`apply_to_image`), the VMC output sends it as the head bone
(model.vmc.VmcSender.send_frame(head=...)).

Points are (4, 2) in the order TL, TR, BL, BR (model.registration).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from model.errors import CoartError

AXES = ("roll", "scale", "x", "y", "yaw", "pitch")
DEFAULT_HEAD = {"enabled": False,
                "gain": {a: 1.0 for a in AXES},
                "dead_zone": {"roll": 1.0, "scale": 0.01, "x": 0.01, "y": 0.01,
                              "yaw": 2.0, "pitch": 2.0}}
# Units: roll / yaw / pitch in degrees; scale as a relative change; x / y as a share of the
# reference quad's width (so the character moves by the same share of its own width).


class HeadMotionError(CoartError):
    pass


@dataclass(frozen=True)
class HeadPose:
    roll: float = 0.0       # degrees, image clockwise positive
    scale: float = 0.0      # relative: 0.1 = 10 % larger than at the reference
    x: float = 0.0          # share of the reference quad width, right positive
    y: float = 0.0          # ... down positive
    yaw: float = 0.0        # degrees (estimate from the quad's shape)
    pitch: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return {a: getattr(self, a) for a in AXES}


NEUTRAL_POSE = HeadPose()


def check_head_settings(value) -> dict:
    if not isinstance(value, dict):
        raise HeadMotionError("head: must be an object")
    out = {"enabled": value.get("enabled", False),
           "gain": {**DEFAULT_HEAD["gain"], **value.get("gain", {})},
           "dead_zone": {**DEFAULT_HEAD["dead_zone"], **value.get("dead_zone", {})}}
    if type(out["enabled"]) is not bool:
        raise HeadMotionError("head: enabled must be true or false")
    for part, low, high in (("gain", 0.0, 5.0), ("dead_zone", 0.0, 90.0)):
        for axis, v in out[part].items():
            if axis not in AXES or type(v) not in (int, float) or not low <= v <= high:
                raise HeadMotionError(f"head: {part} of {axis!r} must be a number {low}..{high}")
    return out


def measure_pose(points: np.ndarray, reference: np.ndarray) -> HeadPose:
    """The head's pose from the registration points against the reference points."""
    p, r = np.asarray(points, np.float64), np.asarray(reference, np.float64)
    pc, rc = p - p.mean(axis=0), r - r.mean(axis=0)
    # Least-squares similarity r -> p: a = Σ(r·p)/Σ|r|², b = Σ(r×p)/Σ|r|².
    norm = float((rc ** 2).sum())
    a = float((rc * pc).sum()) / norm
    b = float((rc[:, 0] * pc[:, 1] - rc[:, 1] * pc[:, 0]).sum()) / norm
    width = float(np.linalg.norm(r[1] - r[0]))
    shift = (p.mean(axis=0) - r.mean(axis=0)) / width
    # The side nearer the camera looks bigger: left/right edge heights for yaw, top/bottom
    # widths for pitch, each against the reference's ratio (an estimate, no camera model).
    def ratio(q, i, j, k, m):
        return np.linalg.norm(q[j] - q[i]) / max(np.linalg.norm(q[m] - q[k]), 1e-9)
    yaw_ratio = ratio(p, 1, 3, 0, 2) / ratio(r, 1, 3, 0, 2)     # right edge / left edge
    pitch_ratio = ratio(p, 2, 3, 0, 1) / ratio(r, 2, 3, 0, 1)   # bottom / top
    return HeadPose(math.degrees(math.atan2(b, a)), math.hypot(a, b) - 1.0,
                    float(shift[0]), float(shift[1]),
                    _ratio_degrees(yaw_ratio), _ratio_degrees(pitch_ratio))


def _ratio_degrees(ratio: float) -> float:
    # A small rotation θ of a planar quad at distance D makes the edge ratio ~ 1 + θ·w/D; with
    # the quad about as wide as a fifth of the distance, θ ≈ 5 · (ratio − 1) radians.
    return math.degrees(math.atan(5.0 * (ratio - 1.0)))


class HeadMotion:
    """Gain and dead zone per axis; holds the last pose while the registration is lost."""

    def __init__(self, settings: dict | None = None, reference: np.ndarray | None = None):
        self.settings = check_head_settings(settings or {})
        self.reference = None if reference is None else np.asarray(reference, np.float64)
        self.last = NEUTRAL_POSE

    @property
    def enabled(self) -> bool:
        return self.settings["enabled"] and self.reference is not None

    def reset(self) -> None:
        self.last = NEUTRAL_POSE

    def __call__(self, points: np.ndarray | None) -> HeadPose:
        if not self.enabled:
            return NEUTRAL_POSE
        if points is None:
            return self.last
        raw = measure_pose(points, self.reference)
        out = {}
        for axis in AXES:
            v, dz = getattr(raw, axis), self.settings["dead_zone"][axis]
            shrunk = math.copysign(max(abs(v) - dz, 0.0), v)     # no jump at the dead zone's edge
            out[axis] = shrunk * self.settings["gain"][axis]
        self.last = HeadPose(**out)
        return self.last


def apply_to_image(image: np.ndarray, pose: HeadPose) -> np.ndarray:
    """The composite moved by the pose: rotated and scaled about its centre, shifted by the
    pose's share of its width. Transparent (RGBA) outside; the input when the pose is neutral."""
    if pose == NEUTRAL_POSE or (pose.roll == 0 and pose.scale == 0 and pose.x == 0 and pose.y == 0):
        return image
    h, w = image.shape[:2]
    m = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), -pose.roll, 1.0 + pose.scale)
    m[:, 2] += (pose.x * w, pose.y * w)
    border = (0, 0, 0, 0) if image.ndim == 3 and image.shape[2] == 4 else 0
    return cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=border)
