"""A held-out-style actor: a real photographed face (tests/data/astronaut_face.png) animated by a
muscle model that is deliberately *not* model/synth.py's, to check the engine on something it
was not tuned on.

What differs from the synthetic actor
-------------------------------------
- The face is a photograph (skin texture, hair, highlights, a smiling neutral), not procedural.
- Each of the 16 catalogue muscles is a few Gaussian-weighted skin pulls (a displacement field
  applied with one cv2.remap of the photo) plus *multiplicative* shading (creases darken the skin
  they lie on); the blink is a lid profile that slides the lid skin over the eye.
- Lighting is multiplicative (a gain and a linear gradient of the gain across the frame), the LEDs
  are Gaussian blobs with a saturated core, the video goes through mp4 compression.
- Optionally a non-linear muscle response (``response`` exponent: effect = strength * intensity **
  response), which the engine's linear-in-time labelling of the positive phase cannot know about,
  and subtler muscles (``strength`` < 1).

Public API
----------
``FaceRig(mirror=False, zoom=1.0, shift=(0, 0), response=1.0, strength=1.0)``: the photo, its landmarks, the nine CR polygons
(default template names and muscles, fitted to this face) and the glasses' LED centres, optionally
mirrored (left and right muscles swap sides with the face) or re-framed (a similarity about the
frame centre) - the second configurations that check a fix is not tuned to one photo.
``rig.render(state, pose=HeadPose(), lighting=Light(), rng=None, noise_sigma=0.0) -> uint8 (240, 320)``.
``rig.regions() -> regions.json dict``; ``rig.leds(pose) -> (4, 2)`` TL, TR, BL, BR.
``calibration(rig, seed, reps=6, sway=1.0, noise_sigma=1.5, labelling="engine") -> Session(frames, truth, labels, poses)``
(labelling "technician": eased rises and falls, segment edges a few frames off, as a person marks them)
``performance(rig, seed, n_frames=500, sway=1.0, light_change=1.0, noise_sigma=2.5) -> Session``
(labels None): every CR runs its own random schedule, one muscle per CR at a time.
``write_bench_files(folder, ...)``: TRAIN.mp4, labels.json, regions.json, PERF.mp4, truth.npy.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from model.catalogue import GESTURES, N_MUSCLES, muscles_of_gesture
from model.synth import HeadPose

PHOTO = Path(__file__).resolve().parent / "data" / "astronaut_face.png"
SIZE = (320, 240)
CENTRE = (160.0, 120.0)
LED_LEVEL = 252.0
LED_SIGMA = 5.5          # Gaussian blob; alpha = min(1, 1.5 g): a saturated core of ~5 px radius
FPS = 30.0

# Landmarks of the photo crop (pixels of the 320x240 frame, viewer's left _L / right _R). The head
# is rolled by ~2 degrees (the viewer's right eye sits 3 px lower), which the layout follows.
LANDMARKS = {
    "brow_L": (121.0, 74.0), "brow_R": (199.0, 78.0),
    "inner_brow_L": (139.0, 77.0), "inner_brow_R": (181.0, 80.0),
    "forehead_L": (120.0, 64.0), "forehead_R": (200.0, 67.0), "forehead_C": (160.0, 65.0),
    "glabella_C": (160.0, 83.0),
    "eye_L": (125.0, 93.0), "eye_R": (193.0, 96.0),
    "bridge_C": (160.0, 110.0), "nostril_L": (152.0, 136.0), "nostril_R": (168.0, 137.0),
    "lip_C": (160.0, 149.0),
    "mouth_L": (125.0, 155.0), "mouth_R": (192.0, 157.0),
    "chin_C": (160.0, 200.0), "lower_lip_C": (160.0, 175.0),
}
EYE_HALF_WIDTH = 15.0

# The nine CRs of resources/default_template.json (names and muscles), polygons fitted to this face.
POLYGONS = {
    "CR0": [[100, 54], [133, 54], [133, 81], [100, 81]],
    "CR1": [[134, 56], [186, 56], [186, 85], [148, 90], [172, 94], [134, 90]],
    "CR2": [[187, 58], [222, 58], [222, 85], [187, 85]],
    "CR3": [[100, 82], [133, 82], [148, 91], [148, 112], [100, 112]],
    "CR4": [[172, 95], [187, 86], [220, 86], [220, 116], [172, 116]],
    "CR5": [[98, 130], [141, 130], [144, 146], [160, 148], [160, 184], [104, 184]],
    "CR6": [[222, 132], [177, 132], [176, 148], [160, 148], [160, 184], [218, 184]],
    "CR7": [[148, 100], [172, 100], [178, 142], [142, 142]],
    "CR8": [[128, 185], [192, 185], [194, 224], [126, 224]],
}
REGION_MUSCLES = {"CR0": [0], "CR1": [1, 3], "CR2": [2], "CR3": [4, 6], "CR4": [5, 7],
                  "CR5": [9, 11, 13], "CR6": [10, 12, 14], "CR7": [8], "CR8": [15]}
MIRROR_REGION = {"CR0": "CR2", "CR2": "CR0", "CR3": "CR4", "CR4": "CR3", "CR5": "CR6", "CR6": "CR5"}
# Glasses corners, TL, TR, BL, BR: beside the eyes, outside every CR polygon.
LED_CENTRES = np.array([[86.0, 82.0], [234.0, 88.0], [86.0, 112.0], [234.0, 118.0]])


@dataclass(frozen=True)
class Light:
    gain: float = 1.0
    gradient_x: float = 0.0   # relative gain change from the frame centre to the right edge
    gradient_y: float = 0.0   # ... to the bottom edge


@dataclass
class Session:
    frames: np.ndarray            # uint8 (N, 240, 320), before compression
    truth: np.ndarray             # float32 (N, 16)
    labels: dict | None = None    # labels.json (DESIGN §4) for a calibration session
    poses: list = field(default_factory=list)


# ----------------------------------------------------------------------------- field primitives

def _gauss(X, Y, centre, sx, sy=None):
    sy = sx if sy is None else sy
    return np.exp(-0.5 * (((X - centre[0]) / sx) ** 2 + ((Y - centre[1]) / sy) ** 2)).astype(np.float32)


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _crease_lines(coord, period, width):
    """Parallel thin creases every `period` px along `coord` (1 on a crease, 0 between)."""
    phase = np.mod(coord, period) - period / 2
    return np.exp(-0.5 * (phase / width) ** 2).astype(np.float32)


def _stroke(X, Y, p0, p1, width):
    """A soft line segment from p0 to p1 (1 on it, Gaussian fall-off of `width`)."""
    p0, d = np.asarray(p0, np.float32), np.asarray(p1, np.float32) - np.asarray(p0, np.float32)
    t = np.clip(((X - p0[0]) * d[0] + (Y - p0[1]) * d[1]) / float(d @ d), 0.0, 1.0)
    dist = np.hypot(X - p0[0] - t * d[0], Y - p0[1] - t * d[1])
    return np.exp(-0.5 * (dist / width) ** 2).astype(np.float32)


# ----------------------------------------------------------------------------- the muscles
# Each returns (dx, dy, shade) at full intensity: skin motion in px and a relative brightness
# change (-0.3 = 30 % darker). `at(name)` gives a landmark for the muscle's side; `side` is -1
# for the viewer's left, +1 for the right; `z` scales lengths when the rig is re-framed.

def _frontalis_lateral(X, Y, at, side, z, rng):
    brow, forehead = at("brow"), at("forehead")
    dy = -4.0 * z * _gauss(X, Y, (brow[0] + side * 4 * z, brow[1]), 12 * z, 6 * z)
    lines = _crease_lines(Y - forehead[1] + 0.01 * (X - forehead[0]) ** 2 / z, 4.5 * z, 0.7 * z)
    shade = -0.28 * lines * _gauss(X, Y, forehead, 13 * z, 5 * z)
    return np.zeros_like(X), dy, shade


def _frontalis_medial(X, Y, at, side, z, rng):
    inner = _gauss(X, Y, at("inner_brow_L"), 6 * z) + _gauss(X, Y, at("inner_brow_R"), 6 * z)
    centre = at("forehead_C")
    lines = _crease_lines(Y - centre[1] - 0.015 * (X - centre[0]) ** 2 / z, 4.0 * z, 0.7 * z)
    shade = -0.3 * lines * _gauss(X, Y, centre, 10 * z, 5 * z)
    return np.zeros_like(X), -3.5 * z * inner, shade


def _corrugator(X, Y, at, side, z, rng):
    left, right = _gauss(X, Y, at("inner_brow_L"), 6 * z), _gauss(X, Y, at("inner_brow_R"), 6 * z)
    g = at("glabella_C")
    furrows = (_stroke(X, Y, (g[0] - 4 * z, g[1] - 6 * z), (g[0] - 3 * z, g[1] + 6 * z), 1.0 * z)
               + _stroke(X, Y, (g[0] + 4 * z, g[1] - 6 * z), (g[0] + 3 * z, g[1] + 6 * z), 1.0 * z))
    return 3.0 * z * (left - right), 2.5 * z * (left + right), -0.35 * furrows


def _squint(X, Y, at, side, z, rng):
    eye = at("eye")
    lower_lid = (eye[0], eye[1] + 6 * z)
    dy = -3.0 * z * _gauss(X, Y, lower_lid, 11 * z, 4 * z) - 2.0 * z * _gauss(
        X, Y, (eye[0], eye[1] + 14 * z), 12 * z, 6 * z)
    corner = (eye[0] + side * (EYE_HALF_WIDTH + 2) * z, eye[1])
    outward = (X - corner[0]) * side
    angle = np.arctan2(Y - corner[1], np.maximum(outward, 1e-3))
    rays = np.max([np.exp(-0.5 * ((angle - a) / 0.12) ** 2) for a in (-0.45, 0.0, 0.45)], axis=0)
    reach = _gauss(X, Y, corner, 7 * z) * (outward > 1.0)
    shade = -0.35 * rays * reach - 0.2 * _stroke(X, Y, (eye[0] - 10 * z, eye[1] + 10 * z),
                                                 (eye[0] + 10 * z, eye[1] + 10 * z), 1.2 * z)
    return np.zeros_like(X), dy, shade.astype(np.float32)


def _blink(X, Y, at, side, z, rng):
    """The upper lid slides down over the eye: a drop that rises smoothly from the brow to the
    lash line (slope < 1, so the skin never folds) and ends just below the lower lid."""
    eye = at("eye")
    drop = 7.0 * z
    top, lash, lower = eye[1] - 14 * z, eye[1] - 2 * z, eye[1] + 6 * z
    profile = _smoothstep((Y - top) / (lash - top)) * (1.0 - _smoothstep((Y - lower) / (3.0 * z)))
    across = np.exp(-0.5 * ((X - eye[0]) / (EYE_HALF_WIDTH * 0.8 * z)) ** 4)
    closed_lash = _stroke(X, Y, (eye[0] - 13 * z, eye[1] + 4 * z), (eye[0] + 13 * z, eye[1] + 4 * z), 1.3 * z)
    return np.zeros_like(X), (drop * profile * across).astype(np.float32), -0.4 * closed_lash


def _snarl(X, Y, at, side, z, rng):
    nl, nr, bridge, lip = at("nostril_L"), at("nostril_R"), at("bridge_C"), at("lip_C")
    left, right = _gauss(X, Y, nl, 5 * z), _gauss(X, Y, nr, 5 * z)
    dx = 1.0 * z * (right - left)
    dy = -3.0 * z * (left + right) - 2.0 * z * _gauss(X, Y, lip, 10 * z, 4 * z)
    wrinkles = _crease_lines(Y - bridge[1] + 0.04 * (X - bridge[0]) ** 2 / z, 3.5 * z, 0.6 * z)
    shade = -0.35 * wrinkles * _gauss(X, Y, bridge, 7 * z, 4 * z) - 0.2 * (
        _stroke(X, Y, (nl[0] - 3 * z, nl[1] - 8 * z), (nl[0] - 5 * z, nl[1] + 2 * z), 1.3 * z)
        + _stroke(X, Y, (nr[0] + 3 * z, nr[1] - 8 * z), (nr[0] + 5 * z, nr[1] + 2 * z), 1.3 * z))
    return dx, dy, shade


def _smile(X, Y, at, side, z, rng):
    corner = at("mouth")
    pull = _gauss(X, Y, corner, 9 * z, 8 * z)
    cheek = _gauss(X, Y, (corner[0] + side * 6 * z, corner[1] - 18 * z), 12 * z, 9 * z)
    fold = _stroke(X, Y, (corner[0] - side * 12 * z, corner[1] - 20 * z),
                   (corner[0] + side * 4 * z, corner[1] + 6 * z), 1.8 * z)
    shade = -0.25 * fold + 0.08 * cheek
    return side * 3.5 * z * pull, -4.0 * z * pull - 2.5 * z * cheek, shade


def _pinch(X, Y, at, side, z, rng):
    corner = at("mouth")
    dimple = _gauss(X, Y, (corner[0] + side * 9 * z, corner[1] + 2 * z), 2.2 * z, 5 * z)
    return side * 6.0 * z * _gauss(X, Y, corner, 9 * z, 7 * z), np.zeros_like(X), -0.4 * dimple


def _frown(X, Y, at, side, z, rng):
    corner = at("mouth")
    pull = _gauss(X, Y, (corner[0], corner[1] + 2 * z), 9 * z)
    marionette = _stroke(X, Y, (corner[0] + side * 1 * z, corner[1] + 5 * z),
                         (corner[0] + side * 4 * z, corner[1] + 20 * z), 1.8 * z)
    return side * 1.0 * z * pull, 5.0 * z * pull, -0.3 * marionette


def _chin(X, Y, at, side, z, rng):
    chin, lip = at("chin_C"), at("lower_lip_C")
    dimples = cv2.GaussianBlur(rng.standard_normal(X.shape).astype(np.float32), (0, 0), 1.3 * z)
    dimples /= dimples.std()
    boss = _gauss(X, Y, chin, 13 * z, 8 * z)
    dy = -3.0 * z * boss - 2.0 * z * _gauss(X, Y, lip, 12 * z, 4 * z)
    return np.zeros_like(X), dy, (0.12 * boss * dimples - 0.08 * boss).astype(np.float32)


# Catalogue id -> (builder, side); the builders' landmarks follow MUSCLES' left/right.
_MUSCLE_MODELS = {
    0: (_frontalis_lateral, -1), 1: (_frontalis_medial, 0), 2: (_frontalis_lateral, +1),
    3: (_corrugator, 0), 4: (_squint, -1), 5: (_squint, +1), 6: (_blink, -1), 7: (_blink, +1),
    8: (_snarl, 0), 9: (_smile, -1), 10: (_smile, +1), 11: (_pinch, -1), 12: (_pinch, +1),
    13: (_frown, -1), 14: (_frown, +1), 15: (_chin, 0),
}
assert sorted(_MUSCLE_MODELS) == list(range(N_MUSCLES))


# ----------------------------------------------------------------------------- the rig

def _mirror_x(points: np.ndarray) -> np.ndarray:
    mirrored = np.array(points, np.float64)
    mirrored[..., 0] = SIZE[0] - 1 - mirrored[..., 0]
    return mirrored


class FaceRig:
    """The photo with its landmarks, CR polygons, LEDs and the 16 muscle fields."""

    def __init__(self, mirror: bool = False, zoom: float = 1.0, shift: tuple[float, float] = (0.0, 0.0),
                 response: float = 1.0, strength: float = 1.0, seed: int = 0,
                 led_sigma: float = LED_SIGMA, led_gain: float = 1.5,
                 bright_skin: tuple[int, float, float, float, float] | None = None,
                 glasses: bool = True):
        """`led_sigma`, `led_gain`: the LED blob (alpha = min(1, gain * gaussian)); a lower gain
        gives a smaller saturated core and softer edges. `bright_skin` = (LED index, dx, dy,
        brightness, sigma): a glowing patch of skin (a lit cheek, a sweaty highlight) next to
        that LED, in the photo, so it moves with the face. `glasses=False`: no LEDs at all
        (markerless registration)."""
        photo = cv2.imread(str(PHOTO), cv2.IMREAD_GRAYSCALE)
        if photo is None or (photo.shape[1], photo.shape[0]) != SIZE:
            raise FileNotFoundError(f"{PHOTO}: missing or not {SIZE[0]}x{SIZE[1]}")
        landmarks = {k: np.array(v) for k, v in LANDMARKS.items()}
        polygons = {k: np.array(v, np.float64) for k, v in POLYGONS.items()}
        leds = LED_CENTRES.copy()
        if mirror:
            photo = photo[:, ::-1].copy()
            swap = {"_L": "_R", "_R": "_L", "_C": "_C"}
            landmarks = {k: _mirror_x(landmarks[k[:-2] + swap[k[-2:]]]) for k in landmarks}
            polygons = {k: _mirror_x(polygons[MIRROR_REGION.get(k, k)]) for k in polygons}
            leds = _mirror_x(leds[[1, 0, 3, 2]])
        framing = cv2.getRotationMatrix2D(CENTRE, 0.0, zoom) + np.array([[0, 0, shift[0]], [0, 0, shift[1]]])
        self.photo = cv2.warpAffine(photo, framing, SIZE, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_REFLECT).astype(np.float32)

        def move(points):
            return np.asarray(points) @ framing[:, :2].T + framing[:, 2]
        self.landmarks = {k: move(v) for k, v in landmarks.items()}
        self.polygons = {k: move(v) for k, v in polygons.items()}
        self.led_centres = move(leds)
        self.zoom, self.response, self.strength = float(zoom), float(response), float(strength)
        self.led_sigma, self.led_gain = float(led_sigma), float(led_gain)
        self.draw_leds = glasses   # False: no LED glasses (markerless registration)
        ys, xs = np.mgrid[0:SIZE[1], 0:SIZE[0]].astype(np.float32)
        if bright_skin is not None:
            led, dx, dy, brightness, spread = bright_skin
            cx, cy = self.led_centres[led] + (dx, dy)
            glow = brightness * _gauss(xs, ys, (cx, cy), spread)
            self.photo = np.minimum(self.photo + glow, 250.0).astype(np.float32)
        self._grid = (xs, ys)
        rng = np.random.default_rng(seed)
        self._fields = [self._build(m, xs, ys, rng) for m in range(N_MUSCLES)]

    def _build(self, muscle: int, X, Y, rng):
        builder, side = _MUSCLE_MODELS[muscle]
        suffix = {-1: "_L", 1: "_R", 0: "_C"}[side]

        def at(name):
            key = name if name[-2:] in ("_L", "_R", "_C") else name + suffix
            return tuple(self.landmarks[key])
        dx, dy, shade = builder(X, Y, at, side, self.zoom, rng)
        return np.float32(dx), np.float32(dy), np.float32(shade)

    def regions(self) -> dict:
        return {"frame_size": list(SIZE),
                "regions": [{"name": name, "muscles": REGION_MUSCLES[name],
                             "polygon": np.round(self.polygons[name], 2).tolist()}
                            for name in POLYGONS]}

    @staticmethod
    def _pose_matrix(pose: HeadPose) -> np.ndarray:
        return cv2.getRotationMatrix2D(CENTRE, -pose.roll_deg, pose.scale) + np.array(
            [[0.0, 0.0, pose.tx], [0.0, 0.0, pose.ty]])

    def leds(self, pose: HeadPose = HeadPose()) -> np.ndarray:
        A = self._pose_matrix(pose)
        return self.led_centres @ A[:, :2].T + A[:, 2]

    def expression(self, state) -> np.ndarray:
        """The photo under the muscles of `state` (16,), float32, before pose and lighting."""
        effect = self.strength * np.clip(np.asarray(state, np.float64), 0.0, 1.0) ** self.response
        xs, ys = self._grid
        dx, dy, shade = np.zeros_like(xs), np.zeros_like(xs), np.zeros_like(xs)
        for m in np.flatnonzero(effect > 0):
            k = np.float32(effect[m])
            fdx, fdy, fshade = self._fields[m]
            dx += k * fdx
            dy += k * fdy
            shade += k * fshade
        # The skin at p came from p - d (displacements are small and smooth: no fold).
        face = cv2.remap(self.photo, xs - dx, ys - dy, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return face * (1.0 + shade)

    def render(self, state, pose: HeadPose = HeadPose(), lighting: Light = Light(),
               rng: np.random.Generator | None = None, noise_sigma: float = 0.0,
               hidden: tuple[int, ...] = ()) -> np.ndarray:
        """`hidden`: indices of LEDs not drawn (occluded, switched off)."""
        face = cv2.warpAffine(self.expression(state), self._pose_matrix(pose), SIZE,
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        xs, ys = self._grid
        gain = lighting.gain * (1.0 + lighting.gradient_x * (xs - CENTRE[0]) / CENTRE[0]
                                + lighting.gradient_y * (ys - CENTRE[1]) / CENTRE[1])
        frame = face * gain
        if self.draw_leds:
            self._lay_leds(frame, pose, hidden)
        frame = cv2.GaussianBlur(frame, (0, 0), 0.5)   # camera optics
        if rng is not None and noise_sigma > 0:
            frame += rng.normal(0.0, noise_sigma, frame.shape).astype(np.float32)
        return np.clip(frame + 0.5, 0, 255).astype(np.uint8)

    def _lay_leds(self, frame: np.ndarray, pose: HeadPose, hidden: tuple[int, ...] = ()) -> None:
        sigma = self.led_sigma * pose.scale * self.zoom
        reach = int(np.ceil(3.5 * sigma))
        xs, ys = self._grid
        for k, (x, y) in enumerate(self.leds(pose)):
            if k in hidden:
                continue
            x0, x1 = max(int(x) - reach, 0), min(int(x) + reach + 1, SIZE[0])
            y0, y1 = max(int(y) - reach, 0), min(int(y) + reach + 1, SIZE[1])
            if x0 >= x1 or y0 >= y1:
                continue
            g = np.exp(-0.5 * ((xs[y0:y1, x0:x1] - x) ** 2 + (ys[y0:y1, x0:x1] - y) ** 2) / sigma ** 2)
            alpha = np.minimum(self.led_gain * g, 1.0)
            frame[y0:y1, x0:x1] += alpha * (LED_LEVEL - frame[y0:y1, x0:x1])


# ----------------------------------------------------------------------------- sessions

def _wander(n: int, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    """A smooth random motion starting at 0 and staying within about +-amplitude."""
    t = np.arange(n, dtype=np.float64)
    periods, phases = rng.uniform(50.0, 220.0, 3), rng.uniform(0, 2 * np.pi, 3)
    wave = sum(np.sin(2 * np.pi * t / p + f) - np.sin(f) for p, f in zip(periods, phases))
    return amplitude * wave / 3.0


def _sway(n: int, rng: np.random.Generator, roll: float, shift: float, zoom: float) -> list[HeadPose]:
    r, x, y, s = (_wander(n, rng, a) for a in (roll, shift, 0.6 * shift, zoom))
    return [HeadPose(float(a), float(b), float(c), float(1.0 + d)) for a, b, c, d in zip(r, x, y, s)]


LABELLINGS = ("engine", "technician")
TECHNICIAN_EDGE_ERROR = 3   # frames a technician's segment edge may sit off the true one


def calibration(rig: FaceRig, seed: int = 0, reps: int = 6, sway: float = 1.0,
                noise_sigma: float = 1.5, labelling: str = "engine",
                hidden_at_start: tuple[int, int] | None = None) -> Session:
    """Nine gestures x `reps` takes; positive = rise, apex = hold at 1, negative = fall; neutral
    gaps between takes; frame 0 neutral at the identity pose.

    labelling "engine": the rise is linear (frame j of k at j/k, the fall likewise) and the
    segments are exactly the true phases - what the engine's own rule assumes.
    labelling "technician": what a person marking a real session gives - each rise and fall is
    eased (a random mix of a power curve and a smoothstep, so not linear in the frame) and each
    of a take's four edges (onset, apex start, apex end, offset) is marked up to
    TECHNICIAN_EDGE_ERROR frames off the true one, the bands staying back to back.
    `hidden_at_start` = (LED index, frames): that LED is occluded on the first frames (the
    neutral frame among them), so the project must be created from seeds."""
    if labelling not in LABELLINGS:
        raise ValueError(f"labelling must be one of {LABELLINGS}, got {labelling!r}")
    rng = np.random.default_rng(seed)
    rows = [np.zeros((12, N_MUSCLES), np.float32)]
    segments, start = [], 12
    for gesture in GESTURES:
        muscles = list(muscles_of_gesture(gesture))
        for _ in range(reps):
            rise, hold, fall = (int(rng.integers(lo, hi)) for lo, hi in ((7, 15), (5, 11), (7, 15)))
            if labelling == "technician":
                levels = np.concatenate([_eased(np.arange(1, rise + 1) / rise, rng), np.ones(hold),
                                         _eased(np.arange(fall, 0, -1) / (fall + 1), rng)])
            else:
                levels = np.concatenate([np.arange(1, rise + 1) / rise, np.ones(hold),
                                         np.arange(fall, 0, -1) / (fall + 1)])
            take = np.zeros((len(levels), N_MUSCLES), np.float32)
            take[:, muscles] = levels[:, None]
            # Marked edges may close the gap by 2 x the edge error; keep the marked takes apart
            # (labels.py reads back-to-back bands as one take).
            gap = int(rng.integers(6, 12)) + (3 if labelling == "technician" else 0)
            rows += [take, np.zeros((gap, N_MUSCLES), np.float32)]
            edges = np.cumsum([start, rise, hold, fall])   # onset, apex, fall, one past the offset
            if labelling == "technician":
                edges = _marked_edges(edges, rng)
            for phase, a, b in zip(("positive", "apex", "negative"), edges[:-1], edges[1:]):
                segments.append({"gesture": gesture, "phase": phase, "start": int(a), "end": int(b) - 1})
            start += rise + hold + fall + gap
    truth = np.concatenate(rows)
    poses = _sway(len(truth), rng, 1.5 * sway, 2.0 * sway, 0.01 * sway)
    hide = [()] * len(truth)
    if hidden_at_start is not None:
        led, count = hidden_at_start
        hide[:count] = [(led,)] * count
    frames = np.stack([rig.render(s, p, Light(), rng, noise_sigma, h)
                       for s, p, h in zip(truth, poses, hide)])
    return Session(frames, truth, {"neutral_frame": 0, "segments": segments}, poses)


def _eased(u: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """u in [0, 1] through a random monotone ease: (1 - w) u^p + w smoothstep(u)."""
    p, w = rng.uniform(0.6, 1.8), rng.uniform(0.0, 1.0)
    return ((1.0 - w) * u ** p + w * _smoothstep(u)).astype(np.float32)


def _marked_edges(edges: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A take's true edges (onset, apex, fall, past the offset) as a person marks them: each
    off by up to TECHNICIAN_EDGE_ERROR frames, every band keeping at least one frame (the
    positive two)."""
    e = TECHNICIAN_EDGE_ERROR
    marked = edges + rng.integers(-e, e + 1, size=4)
    marked[1] = max(marked[1], marked[0] + 2)
    marked[2] = max(marked[2], marked[1] + 1)
    marked[3] = max(marked[3], marked[2] + 1)
    return marked


def _region_events(rng: np.random.Generator, n: int, muscles: list[int], lead_in: int) -> np.ndarray:
    truth = np.zeros((n, N_MUSCLES), np.float32)
    t = lead_in + int(rng.integers(0, 30))
    while t < n:
        rise, hold, fall = (int(rng.integers(lo, hi)) for lo, hi in ((5, 18), (3, 22), (5, 18)))
        envelope = np.concatenate([np.arange(1, rise + 1) / rise, np.ones(hold),
                                   np.arange(fall, 0, -1) / (fall + 1)]) * rng.uniform(0.35, 1.0)
        end = min(t + len(envelope), n)
        truth[t:end, int(rng.choice(muscles))] = envelope[:end - t]
        t = end + int(rng.integers(10, 45))
    return truth


def performance(rig: FaceRig, seed: int = 1, n_frames: int = 500, sway: float = 1.0,
                light_change: float = 1.0, noise_sigma: float = 2.5,
                dark: tuple[int, int] | None = None) -> Session:
    """Random gestures in every CR at once (one muscle per CR), head sway of a few degrees and
    pixels, and from the middle on a fade to a dimmer, side-lit gain. `dark` = (start, stop):
    every LED is off on those frames (a blackout)."""
    rng = np.random.default_rng(seed)
    lead_in = 10
    truth = sum(_region_events(rng, n_frames, ms, lead_in) for ms in REGION_MUSCLES.values())
    poses = _sway(n_frames, rng, 4.0 * sway, 6.0 * sway, 0.03 * sway)
    poses[:lead_in] = [HeadPose()] * lead_in
    fade = _smoothstep((np.arange(n_frames) - n_frames // 2) / 40.0) * light_change
    lights = [Light(1.0 - 0.2 * k, 0.15 * k, -0.06 * k) for k in fade]
    off = np.zeros(n_frames, bool)
    if dark is not None:
        off[dark[0]:dark[1]] = True
    frames = np.stack([rig.render(s, p, li, rng, noise_sigma, (0, 1, 2, 3) if o else ())
                       for s, p, li, o in zip(truth, poses, lights, off)])
    return Session(frames, truth.astype(np.float32), None, poses)


def write_outside_video(path: Path, frames: np.ndarray, fps: float) -> None:
    """A video as another program gives it to us: OpenCV's own mp4v writer, not the studio's
    (so the bench measures the engine on footage it did not encode itself)."""
    h, w = frames.shape[1:3]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
    try:
        for frame in frames:
            writer.write(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR) if frame.ndim == 2 else frame)
    finally:
        writer.release()


def write_bench_files(folder: Path, rig: FaceRig, calibration_session: Session,
                      performance_session: Session) -> dict[str, Path]:
    """The files a CLI benchmark gets: TRAIN.mp4, labels.json, regions.json, PERF.mp4 (+ truth)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {name: folder / name for name in ("TRAIN.mp4", "labels.json", "regions.json", "PERF.mp4", "truth.npy")}
    write_outside_video(paths["TRAIN.mp4"], calibration_session.frames, FPS)
    write_outside_video(paths["PERF.mp4"], performance_session.frames, FPS)
    paths["labels.json"].write_text(json.dumps(calibration_session.labels), encoding="utf-8")
    paths["regions.json"].write_text(json.dumps(rig.regions()), encoding="utf-8")
    np.save(paths["truth.npy"], performance_session.truth)
    return paths

