"""The synthetic actor: a procedural grayscale face with IR-LED glasses and the 16 catalogue muscles.

It stands in for a real actor in tests, the demo and the benchmark, so everything downstream
(LED tracking, pose normalisation, region analysis) can be checked against exact ground truth.

Public API
----------
``HeadPose(roll_deg=0, tx=0, ty=0, scale=1)``
    Similarity about the face centre, applied to the whole rendered image (LEDs included), so a
    4-point bilinear warp onto the neutral LED positions undoes it exactly.
``Lighting(gain=1, gradient_x=0, gradient_y=0)``
    Skin brightness gain and a linear gradient (grey levels added from the left to the right edge,
    and from the top to the bottom edge; zero at the image centre). The LEDs are not affected.
``SyntheticActor(seed=0, size=(320, 240))``
    ``render(state, pose=HeadPose(), lighting=Lighting(), rng=None, noise_sigma=1.0,
    blur_sigma=0.5) -> uint8 (h, w)``: ``state`` is the float ``(16,)`` muscle intensity vector
    (catalogue ids, each clipped to [0, 1]); camera noise is added only when a
    ``numpy.random.Generator`` is passed as ``rng``.
    ``led_positions(pose=HeadPose()) -> float64 (4, 2)`` rendered LED centres, TL, TR, BL, BR.
    ``neutral_leds`` = ``led_positions(HeadPose())``; ``regions()`` = the default template
    (regions.json dict) scaled to ``size``; ``render_sequence(states, poses, lightings, rng, ...)``.
``make_calibration_session(seed=0, reps=6, size=(320, 240), noise_sigma=1.0, sway=1.0)``
    -> ``CalibrationSession(frames uint8 (N,h,w), labels dict (labels.json), regions dict
    (regions.json), truth float32 (N,16), leds float64 (N,4,2))``: the nine gestures of
    ``catalogue.GESTURES`` in order, ``reps`` takes each, positive/apex/negative segments with exact
    frame ranges (positive frame j of k has intensity j/k, apex 1, negative falls towards 0),
    neutral frames between takes, frame 0 neutral at the identity pose.
``make_performance(seed=1, n_frames=600, size=(320, 240), head_motion=True, lighting_change=True,
noise_sigma=2.0)`` -> ``Performance(frames, truth, leds)``: every CR runs its own random schedule of
ramps, holds and neutral gaps with at most one muscle active per CR; the first frames are neutral
at the identity pose; the lighting changes part way through.

How it renders (fast: precomputed layers and fields, one remap and one affine warp per frame)
------------------------------------------------------------------------------------------------
The face is designed in reference units of a 320x240 frame. At construction we render the skin
layer (soft sphere shading, brows, lids, nose, lips, a fixed fine skin texture), the eyeball
layer, the rigid glasses and LED layers, and for every muscle a skin displacement field and an
additive shading field (wrinkles, furrows, folds) at full intensity. A frame is
``skin(p - sum_i s_i D_i(p)) + sum_i s_i S_i(p)``; each field is smooth and small enough that the
mapping never folds, so every effect is smooth in its intensity. Eye apertures (blink = upper lid
down, squint = lower lid up) are recomputed per frame in small crops and composite the eyeball
under the displaced lids. Glasses are composited after the muscles (they are rigid), then the head
pose warps face and LED alpha together; lighting acts on the posed skin only, and the LEDs are
laid over near-saturated.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from . import catalogue
from .catalogue import GESTURES, MUSCLES, N_MUSCLES, muscles_of_gesture

REFERENCE_SIZE = (320, 240)
FACE_CENTRE = (160.0, 120.0)   # pose pivot, reference units
# LED centres at the outer corners of the glasses frame, TL, TR, BL, BR (reference units), kept
# outside every default CR: they do not follow the lighting, the skin does.
LED_CENTRES = np.array([[92.0, 74.0], [228.0, 74.0], [92.0, 106.0], [228.0, 106.0]])
LED_RADIUS = 7.5               # ~0.2 % of the image each: inside the 0.13-0.8 % detection range
LED_LEVEL = 250.0
EYE_CENTRES = ((128.0, 90.0), (192.0, 90.0))   # viewer's left, right
EYE_HALF_WIDTH = 16.0
EYE_UPPER = 6.0                # height of the upper lid arc above the eye centre line
EYE_LOWER = 4.2                # depth of the lower lid arc below it
BLINK_STRETCH = 18.0           # lid skin between brow and lash line that a blink stretches
SQUINT_UPPER_LID = 1.2         # upper lid drop of a full squint (the blink drops it all the way)
MOUTH_CORNERS = ((134.0, 172.0), (186.0, 172.0))
TEMPLATE_PATH = Path(__file__).resolve().parent.parent / "resources" / "default_template.json"


@dataclass(frozen=True)
class HeadPose:
    roll_deg: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    scale: float = 1.0


@dataclass(frozen=True)
class Lighting:
    gain: float = 1.0
    gradient_x: float = 0.0
    gradient_y: float = 0.0


@dataclass
class CalibrationSession:
    frames: np.ndarray     # uint8 (N, h, w)
    labels: dict           # labels.json (DESIGN §4)
    regions: dict          # regions.json (DESIGN §4)
    truth: np.ndarray      # float32 (N, 16)
    leds: np.ndarray       # float64 (N, 4, 2) rendered LED centres


@dataclass
class Performance:
    frames: np.ndarray     # uint8 (N, h, w)
    truth: np.ndarray      # float32 (N, 16)
    leds: np.ndarray       # float64 (N, 4, 2)


# ----------------------------------------------------------------------------- shape primitives
# All take reference-unit coordinate grids U, V (float32) and return float32 fields.

def _gauss(U, V, cx, cy, sx, sy):
    return np.exp(-0.5 * (((U - cx) / sx) ** 2 + ((V - cy) / sy) ** 2)).astype(np.float32)


def _inside(signed_distance, softness):
    """1 inside (negative distance), 0 outside, with a smooth logistic edge."""
    return (1.0 / (1.0 + np.exp(np.clip(signed_distance / softness, -30, 30)))).astype(np.float32)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _ellipse_distance(U, V, cx, cy, a, b):
    return (np.sqrt(((U - cx) / a) ** 2 + ((V - cy) / b) ** 2) - 1.0) * min(a, b)


def _segment_distance(U, V, p0, p1):
    p0 = np.asarray(p0, np.float32)
    d = np.asarray(p1, np.float32) - p0
    t = np.clip(((U - p0[0]) * d[0] + (V - p0[1]) * d[1]) / float(d @ d), 0.0, 1.0)
    return np.hypot(U - p0[0] - t * d[0], V - p0[1] - t * d[1])


def _polyline_distance(U, V, points):
    return np.min([_segment_distance(U, V, a, b) for a, b in zip(points[:-1], points[1:])], axis=0)


def _line(U, V, points, width):
    """A soft stroke along a polyline: 1 on the line, Gaussian fall-off of ``width``."""
    return np.exp(-0.5 * (_polyline_distance(U, V, points) / width) ** 2).astype(np.float32)


def _curve(x0, x1, y_of_x, n=24):
    xs = np.linspace(x0, x1, n)
    return np.stack([xs, y_of_x(xs)], axis=1)


def _creases(coord, period, width):
    """Parallel soft dark creases every ``period`` along ``coord`` (1 on a crease)."""
    phase = np.mod(coord, period) - period / 2
    return np.exp(-0.5 * (phase / width) ** 2).astype(np.float32)


def _lid_lift(u, cx):
    """How far the lids arch at columns ``u`` of the eye centred at ``cx``: 1 mid-eye, 0 at corners."""
    t = np.clip((u - cx) / EYE_HALF_WIDTH, -1.0, 1.0)
    return 1.0 - t * t


def _lid_curves(u, cx, cy):
    lift = _lid_lift(u, cx)
    return cy - EYE_UPPER * lift, cy + EYE_LOWER * lift


def _upper_lid_weight(U, V, cx, cy):
    """1 over the eye opening, rising smoothly from the brow down to the lash line, 0 below the
    lower lid: the share of a lid-lowering displacement each skin point takes (the skin above the
    eye stretches evenly, so the mapping never folds)."""
    upper, lower = _lid_curves(U, cx, cy)
    rise = _smoothstep((V - (upper - BLINK_STRETCH)) / BLINK_STRETCH)
    fall = 1.0 - _smoothstep((V - lower) / 4.0)
    return (rise * fall * (np.abs(U - cx) < EYE_HALF_WIDTH)).astype(np.float32)


def _squint_lower_lid_dy(U, V, cx, cy):
    """Vertical skin displacement of the lower lid and the cheek below it in a full squint."""
    return (-3.2 * np.exp(-0.5 * ((U - cx) / 12.0) ** 2)
            * np.exp(-0.5 * ((V - (cy + EYE_LOWER)) / 4.5) ** 2)).astype(np.float32)


# ----------------------------------------------------------------------------- the actor

class SyntheticActor:
    def __init__(self, seed: int = 0, size: tuple[int, int] = REFERENCE_SIZE):
        self.seed = int(seed)
        self.size = (int(size[0]), int(size[1]))
        w, h = self.size
        self._sx, self._sy = w / REFERENCE_SIZE[0], h / REFERENCE_SIZE[1]
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        self._pixel_x, self._pixel_y = xs, ys
        U, V = xs / self._sx, ys / self._sy
        rng = np.random.default_rng(self.seed)
        self._skin = self._render_skin(U, V, rng)
        self._eyeball = self._render_eyeballs(U, V)
        glasses_alpha, glasses_value = self._render_glasses(U, V)
        self._glasses_keep = (1.0 - glasses_alpha).astype(np.float32)
        self._glasses_add = (glasses_alpha * glasses_value).astype(np.float32)
        self._noise_pool = rng.standard_normal((2 * h, 2 * w), dtype=np.float32)
        self._fields = [self._muscle_field(m, U, V, rng) for m in range(N_MUSCLES)]
        self._eye_crops = [self._eye_crop(i) for i in range(2)]
        self.neutral_leds = self.led_positions(HeadPose())

    # ---- geometry helpers
    def _pose_matrix(self, pose: HeadPose) -> np.ndarray:
        """2x3 forward similarity, canonical pixel -> image pixel."""
        cx, cy = FACE_CENTRE[0] * self._sx, FACE_CENTRE[1] * self._sy
        return cv2.getRotationMatrix2D((cx, cy), -pose.roll_deg, pose.scale) + np.array(
            [[0.0, 0.0, pose.tx * self._sx], [0.0, 0.0, pose.ty * self._sy]])

    def led_positions(self, pose: HeadPose = HeadPose()) -> np.ndarray:
        canonical = LED_CENTRES * (self._sx, self._sy)
        A = self._pose_matrix(pose)
        return canonical @ A[:, :2].T + A[:, 2]

    def regions(self) -> dict:
        """The default template (regions.json dict) in this actor's frame size."""
        template = json.loads(TEMPLATE_PATH.read_text(encoding="utf-8"))
        for region in template["regions"]:
            region["polygon"] = [[round(x * self._sx, 2), round(y * self._sy, 2)]
                                 for x, y in region["polygon"]]
        template["frame_size"] = list(self.size)
        return template

    # ---- static layers
    def _render_skin(self, U, V, rng) -> np.ndarray:
        face_cx, face_cy, face_a, face_b = 160.0, 122.0, 82.0, 112.0
        nx, ny = (U - face_cx) / face_a, (V - face_cy) / face_b
        nz = np.sqrt(np.clip(1.0 - nx * nx - ny * ny, 0.0, 1.0))
        light = np.array([-0.35, -0.45, 0.82]) / np.linalg.norm([-0.35, -0.45, 0.82])
        lambert = np.clip(nx * light[0] + ny * light[1] + nz * light[2], 0.0, 1.0)
        skin = 62.0 + 108.0 * lambert ** 0.8
        face = _inside(_ellipse_distance(U, V, face_cx, face_cy, face_a, face_b), 2.5)
        background = 42.0 + 14.0 * V / 240.0
        img = background + face * (skin - background)
        hairline = 24.0 + 0.006 * (U - 160.0) ** 2
        img += face * _inside(V - hairline, 2.5) * (48.0 - img)

        for cx, cy in EYE_CENTRES:   # eye sockets, cheek highlights
            img -= 16.0 * _gauss(U, V, cx, cy + 1, 15, 9)
            img += 7.0 * _gauss(U, V, cx - 8 if cx < 160 else cx + 8, 134, 12, 10)
        for side in (-1, 1):
            bx = 160.0 + side * 34.0   # brow centre
            brow = _curve(bx - 20, bx + 20,
                          lambda x, bx=bx: 65.0 - 3.5 * (1 - ((x - bx) / 20) ** 2) - side * 0.04 * (x - bx))
            img -= 52.0 * _line(U, V, brow, 2.3)
            cx, cy = EYE_CENTRES[0 if side < 0 else 1]
            lift = _lid_lift(U, cx)
            in_eye = np.abs(U - cx) < EYE_HALF_WIDTH
            upper = cy - EYE_UPPER * lift
            # upper lash line, lid crease, soft lower lid line (all on the lid skin, they move with it)
            img -= 58.0 * in_eye * np.exp(-0.5 * ((V - upper + 0.4) / 0.9) ** 2) * (0.4 + 0.6 * lift)
            img -= 16.0 * in_eye * np.exp(-0.5 * ((V - (upper - 5.0 * lift - 1)) / 1.2) ** 2) * lift
            img -= 18.0 * in_eye * np.exp(-0.5 * ((V - (cy + EYE_LOWER * lift + 0.6)) / 0.9) ** 2) * lift
        # nose: bridge highlight, side shadows, tip, nostrils, alar creases
        img += 10.0 * _line(U, V, [(160, 96), (160, 132)], 3.5)
        for side in (-1, 1):
            img -= 17.0 * _line(U, V, [(160 + side * 7, 100), (160 + side * 9, 137)], 2.8)
            img -= 62.0 * _inside(_ellipse_distance(U, V, 160 + side * 6.5, 143, 3.6, 2.0), 0.8)
            img -= 14.0 * _line(U, V, [(160 + side * 10, 137), (160 + side * 12, 142), (160 + side * 9, 146)], 1.4)
            # nasolabial fold
            img -= 11.0 * _line(U, V, [(160 + side * 13, 141), (160 + side * 26, 158), (160 + side * 33, 180)], 2.6)
        img += 12.0 * _gauss(U, V, 160, 135, 6, 5)
        # lips: upper lip darker, lower lip with a highlight, soft mouth line
        t = np.clip((U - 160.0) / 26.0, -1.0, 1.0)
        span = np.abs(U - 160.0) < 26.0
        arch = 1.0 - t * t
        mouth_y = 172.0 + 1.2 * arch
        upper_lip_top = mouth_y - 7.5 * arch ** 0.6 + 1.5 * np.exp(-(t / 0.12) ** 2)   # cupid's bow
        upper_lip = span * _inside(upper_lip_top - V, 1.2) * _inside(V - mouth_y, 1.0)
        lower_lip = span * _inside(mouth_y - V, 1.0) * _inside(V - (mouth_y + 8.5 * arch ** 0.7), 1.5)
        img -= 34.0 * upper_lip + 28.0 * lower_lip
        img += 12.0 * _gauss(U, V, 160, 178, 11, 2.2)
        img -= 62.0 * span * np.exp(-0.5 * ((V - mouth_y) / 1.0) ** 2) * (0.5 + 0.5 * arch)
        for cx, cy in MOUTH_CORNERS:
            img -= 20.0 * _gauss(U, V, cx, cy, 1.8, 1.5)
        # chin: crease under the lower lip, rounded chin highlight
        img -= 12.0 * _line(U, V, _curve(148, 172, lambda x: 190 + 0.012 * (x - 160) ** 2), 2.0)
        img += 9.0 * _gauss(U, V, 160, 212, 12, 8)
        # a fixed fine skin texture (pores) and low-frequency mottling, attached to the face
        pores = cv2.GaussianBlur(rng.standard_normal(U.shape).astype(np.float32), (0, 0), 0.8)
        mottle = cv2.GaussianBlur(rng.standard_normal(U.shape).astype(np.float32), (0, 0), 5.0)
        img += face * (3.5 * pores / pores.std() + 2.5 * mottle / mottle.std())
        # a soft camera lens: the face has no perfectly crisp edge anywhere
        return cv2.GaussianBlur(img.astype(np.float32), (0, 0), 0.6)

    def _render_eyeballs(self, U, V) -> np.ndarray:
        img = np.zeros_like(U)
        for cx, cy in EYE_CENTRES:
            corner = np.clip(np.abs(U - cx) / EYE_HALF_WIDTH, 0, 1)
            img += (165.0 - 45.0 * corner ** 2) * (np.abs(U - cx) < 24)
            iris = _inside(_ellipse_distance(U, V, cx, cy + 0.5, 5.6, 5.6), 0.6)
            pupil = _inside(_ellipse_distance(U, V, cx, cy + 0.5, 2.4, 2.4), 0.5)
            glint = _gauss(U, V, cx - 1.8, cy - 1.5, 0.8, 0.8)
            img += iris * (72.0 - img) + pupil * (30.0 - 72.0) + 120.0 * glint
        return cv2.GaussianBlur(img, (0, 0), 0.6)

    def _render_glasses(self, U, V):
        alpha = np.zeros_like(U)
        for x0, x1 in ((92.0, 152.0), (168.0, 228.0)):
            # rounded-rectangle rim: distance to the box boundary, corner radius 8
            cx, cy, hx, hy, r = (x0 + x1) / 2, 90.0, (x1 - x0) / 2 - 8, 16.0 - 8, 8.0
            qx, qy = np.abs(U - cx) - hx, np.abs(V - cy) - hy
            outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0) - r
            alpha = np.maximum(alpha, np.exp(-0.5 * (outside / 1.1) ** 2))
        for stroke in ([(152, 84), (160, 81), (168, 84)], [(92, 80), (74, 83)], [(228, 80), (246, 83)]):
            alpha = np.maximum(alpha, _line(U, V, stroke, 1.1))
        alpha = np.clip(alpha * 0.9, 0, 1).astype(np.float32)
        return alpha, np.float32(38.0)

    # ---- muscles
    def _muscle_field(self, muscle: int, U, V, rng) -> "_MuscleField":
        dx, dy, shade = _MUSCLE_BUILDERS[muscle](U, V, rng)
        return _MuscleField.crop(dx * self._sx, dy * self._sy, shade)

    def _eye_crop(self, eye: int) -> "_EyeCrop":
        """Everything a per-frame eye aperture needs, precomputed on a pixel box around the eye."""
        cx, cy = EYE_CENTRES[eye]
        x0, x1 = int((cx - EYE_HALF_WIDTH - 2) * self._sx), int(np.ceil((cx + EYE_HALF_WIDTH + 2) * self._sx))
        y0, y1 = int((cy - EYE_UPPER - 3) * self._sy), int(np.ceil((cy + EYE_LOWER + 3) * self._sy))
        box = (slice(y0, y1), slice(x0, x1))
        u, v = self._pixel_x[box] / self._sx, self._pixel_y[box] / self._sy
        upper, lower = _lid_curves(u, cx, cy)
        lift = _lid_lift(u, cx) * (np.abs(u - cx) < EYE_HALF_WIDTH)
        return _EyeCrop(box, v, upper, lower, lift, _squint_lower_lid_dy(u, lower, cx, cy))

    def _eye_aperture(self, eye: int, blink: float, squint: float) -> np.ndarray:
        """Alpha of the visible eyeball: between the displaced upper and lower lid lines."""
        e = self._eye_crops[eye]
        top = e.upper + (blink * (EYE_UPPER + EYE_LOWER) + squint * SQUINT_UPPER_LID) * e.lift
        bottom = e.lower + squint * e.squint_lower_dy
        opening = np.clip(bottom - top, 0.0, 1.0) * (e.lift > 0)
        return _inside(top - e.v, 0.45) * _inside(e.v - bottom, 0.45) * opening

    # ---- per frame
    def render(self, state, pose: HeadPose = HeadPose(), lighting: Lighting = Lighting(),
               rng: np.random.Generator | None = None, noise_sigma: float = 1.0,
               blur_sigma: float = 0.5) -> np.ndarray:
        state = np.clip(np.asarray(state, dtype=np.float32).reshape(N_MUSCLES), 0.0, 1.0)
        face = self._skin.copy()
        active = [self._fields[m] for m in np.flatnonzero(state)]
        if active:
            self._move_skin(face, active, state[np.flatnonzero(state)])
        for eye, (blink, squint) in enumerate(((6, 4), (7, 5))):
            box = self._eye_crops[eye].box
            alpha = self._eye_aperture(eye, float(state[blink]), float(state[squint]))
            face[box] += alpha * (self._eyeball[box] - face[box])
        face = face * self._glasses_keep + self._glasses_add
        face = self._apply_pose(face, pose)
        face = self._apply_lighting(face, lighting)
        img = self._lay_leds(face, pose)
        if blur_sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
        if rng is not None and noise_sigma > 0:
            img += self._camera_noise(rng) * np.float32(noise_sigma)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)

    def _move_skin(self, face, fields: list["_MuscleField"], intensities) -> None:
        """Displace and shade the skin inside the union of the active muscles' boxes."""
        y0 = min(f.box[0].start for f in fields)
        y1 = max(f.box[0].stop for f in fields)
        x0 = min(f.box[1].start for f in fields)
        x1 = max(f.box[1].stop for f in fields)
        dx = np.zeros((y1 - y0, x1 - x0), np.float32)
        dy = np.zeros_like(dx)
        shade = np.zeros_like(dx)
        for field, intensity in zip(fields, intensities):
            field.add_into(dx, dy, shade, float(intensity), origin=(y0, x0))
        box = (slice(y0, y1), slice(x0, x1))
        face[box] = cv2.remap(self._skin, self._pixel_x[box] - dx, self._pixel_y[box] - dy,
                              cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE) + shade

    def _apply_pose(self, face, pose: HeadPose):
        if pose == HeadPose():
            return face
        return cv2.warpAffine(face, self._pose_matrix(pose), self.size, flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE)

    def _apply_lighting(self, face, lighting: Lighting):
        if lighting == Lighting():
            return face
        w, h = self.size
        ramp = (lighting.gradient_x * (self._pixel_x / (w - 1) - 0.5)
                + lighting.gradient_y * (self._pixel_y / (h - 1) - 0.5))
        return face * np.float32(lighting.gain) + ramp

    def _lay_leds(self, face, pose: HeadPose):
        """Anti-aliased LED disks at the posed centres: the pose is a similarity, so a warped disk
        is the disk of the scaled radius at the warped centre (cheaper than warping an LED layer)."""
        radius = LED_RADIUS * self._sx * pose.scale
        reach = int(np.ceil(radius + 2))
        h, w = face.shape
        for x, y in self.led_positions(pose):
            x0, x1 = max(int(x) - reach, 0), min(int(x) + reach + 1, w)
            y0, y1 = max(int(y) - reach, 0), min(int(y) + reach + 1, h)
            if x0 >= x1 or y0 >= y1:
                continue
            dist = np.hypot(self._pixel_x[y0:y1, x0:x1] - x, self._pixel_y[y0:y1, x0:x1] - y)
            alpha = np.clip(radius - dist + 0.5, 0.0, 1.0)
            face[y0:y1, x0:x1] += alpha * (LED_LEVEL - face[y0:y1, x0:x1])
        return face

    def _camera_noise(self, rng: np.random.Generator) -> np.ndarray:
        """Unit Gaussian noise for one frame: a random window (and sign) of a fixed pool, which is
        several times cheaper than drawing fresh normals every frame and just as white."""
        h, w = self._noise_pool.shape[0] // 2, self._noise_pool.shape[1] // 2
        oy, ox = rng.integers(0, h), rng.integers(0, w)
        window = self._noise_pool[oy:oy + h, ox:ox + w]
        return window if rng.random() < 0.5 else -window

    def render_sequence(self, states, poses, lightings, rng=None, noise_sigma=1.0,
                        blur_sigma=0.5) -> np.ndarray:
        w, h = self.size
        frames = np.empty((len(states), h, w), np.uint8)
        for i, (state, pose, lighting) in enumerate(zip(states, poses, lightings)):
            frames[i] = self.render(state, pose, lighting, rng, noise_sigma, blur_sigma)
        return frames


@dataclass
class _MuscleField:
    """A muscle's full-intensity skin displacement (pixels) and shading, cropped to where it acts."""
    box: tuple[slice, slice]
    dx: np.ndarray
    dy: np.ndarray
    shade: np.ndarray

    @classmethod
    def crop(cls, dx, dy, shade) -> "_MuscleField":
        active = (np.maximum(np.abs(dx), np.abs(dy)) > 0.01) | (np.abs(shade) > 0.05)
        rows, cols = np.flatnonzero(active.any(axis=1)), np.flatnonzero(active.any(axis=0))
        box = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
        return cls(box, dx[box].astype(np.float32), dy[box].astype(np.float32),
                   shade[box].astype(np.float32))

    def add_into(self, dx, dy, shade, intensity: float, origin: tuple[int, int]) -> None:
        """Add this field at ``intensity`` into arrays whose top-left pixel is ``origin`` (y, x)."""
        k = np.float32(intensity)
        rows, cols = self.box
        box = (slice(rows.start - origin[0], rows.stop - origin[0]),
               slice(cols.start - origin[1], cols.stop - origin[1]))
        dx[box] += k * self.dx
        dy[box] += k * self.dy
        shade[box] += k * self.shade


@dataclass
class _EyeCrop:
    box: tuple[slice, slice]
    v: np.ndarray               # reference-unit row coordinate of each crop pixel
    upper: np.ndarray           # neutral upper / lower lid line (reference units) per crop pixel
    lower: np.ndarray
    lift: np.ndarray            # lid arch, 0 outside the eye
    squint_lower_dy: np.ndarray  # lower lid rise of a full squint


# ----------------------------------------------------------------------------- muscle designs
# Each builder returns (dx, dy, shade) at full intensity in reference units; displacement is the
# motion of the skin. ``side`` is -1 for the viewer's left, +1 for the right.

def _frontalis_side(side):
    def build(U, V, rng):
        # the lateral part of the brow rises; both effects stay clear of the brow centre CR
        outer_brow_x = 160.0 + side * 40.0
        dy = -4.5 * _gauss(U, V, outer_brow_x, 64, 11, 5)
        envelope = _gauss(U, V, 160.0 + side * 42.0, 42, 10, 10)
        lines = V + 0.004 * (U - outer_brow_x) ** 2 - 30.0
        shade = envelope * (-16.0 * _creases(lines, 7.0, 0.9) + 5.0 * _creases(lines - 2.2, 7.0, 1.2))
        return np.zeros_like(U), dy, shade
    return build


def _frontalis_medial(U, V, rng):
    inner_brows = _gauss(U, V, 148, 63, 5, 5) + _gauss(U, V, 172, 63, 5, 5)
    envelope = _gauss(U, V, 160, 46, 7, 9)
    lines = V - 0.012 * (U - 160) ** 2 - 30.0
    shade = envelope * (-16.0 * _creases(lines, 5.5, 0.8) + 5.0 * _creases(lines - 1.8, 5.5, 1.0))
    return np.zeros_like(U), -3.8 * inner_brows, shade


def _corrugator(U, V, rng):
    left, right = _gauss(U, V, 149, 66, 5, 5), _gauss(U, V, 171, 66, 5, 5)
    band = np.exp(-0.5 * ((V - 70.0) / 7.0) ** 2)
    furrows = np.exp(-0.5 * ((U - 156.5) / 1.0) ** 2) + np.exp(-0.5 * ((U - 163.5) / 1.0) ** 2)
    shade = band * (-24.0 * furrows + 7.0 * np.exp(-0.5 * ((U - 160.0) / 2.2) ** 2))
    return 3.0 * (left - right), 2.8 * (left + right), shade.astype(np.float32)


def _orbicularis_oculi(side):
    def build(U, V, rng):
        cx, cy = EYE_CENTRES[0 if side < 0 else 1]
        dy = (_squint_lower_lid_dy(U, V, cx, cy) - 2.0 * _gauss(U, V, cx + side * 4, cy + 17, 10, 6)
              + SQUINT_UPPER_LID * _lid_lift(U, cx) * _upper_lid_weight(U, V, cx, cy))
        # crow's feet: three soft creases fanning out from the outer eye corner
        ox = cx + side * (EYE_HALF_WIDTH + 1.0)
        outward = (U - ox) * side
        r = np.hypot(outward, V - cy)
        theta = np.arctan2(V - cy, outward)
        ray_offset = np.min([np.abs(theta - a) for a in (-0.5, 0.0, 0.5)], axis=0)
        radial = _smoothstep((r - 2.0) / 3.0) * (1.0 - _smoothstep((r - 8.0) / 4.0))
        crows_feet = np.exp(-0.5 * (r * ray_offset / 0.8) ** 2) * radial * (outward > 0)
        bag = _line(U, V, _curve(cx - 12, cx + 12, lambda x: cy + 9.5 - 0.012 * (x - cx) ** 2), 1.2)
        shade = -22.0 * crows_feet - 10.0 * bag
        return np.zeros_like(U), dy, shade.astype(np.float32)
    return build


def _palpebral(side):
    def build(U, V, rng):
        cx, cy = EYE_CENTRES[0 if side < 0 else 1]
        drop = (EYE_UPPER + EYE_LOWER) * _lid_lift(U, cx)
        return np.zeros_like(U), drop * _upper_lid_weight(U, V, cx, cy), np.zeros_like(U)
    return build


def _levator_labii(U, V, rng):
    nostrils = _gauss(U, V, 153.5, 142, 5, 5), _gauss(U, V, 166.5, 142, 5, 5)
    dx = -0.7 * nostrils[0] + 0.7 * nostrils[1]
    dy = -3.0 * (nostrils[0] + nostrils[1]) - 1.5 * _gauss(U, V, 160, 130, 8, 8)
    bridge = _gauss(U, V, 160, 113, 7, 5) * _creases(V + 0.03 * (U - 160) ** 2, 3.6, 0.7)
    alar = _line(U, V, [(149, 133), (147, 140), (149, 147)], 1.2) + \
        _line(U, V, [(171, 133), (173, 140), (171, 147)], 1.2)
    return dx, dy, (-20.0 * bridge - 14.0 * alar).astype(np.float32)


def _zygomatic(side):
    def build(U, V, rng):
        cx, cy = MOUTH_CORNERS[0 if side < 0 else 1]
        corner = _gauss(U, V, cx, cy, 9, 8)
        cheek = _gauss(U, V, 160 + side * 38, 142, 13, 11)
        fold = _line(U, V, [(160 + side * 22, 150), (160 + side * 28, 157), (160 + side * 35, 177)], 2.2)
        shade = (-16.0 * fold + 10.0 * _gauss(U, V, 160 + side * 38, 146, 10, 8)
                 - 12.0 * _gauss(U, V, cx + side * 4, cy - 4, 2.5, 2))
        return side * (4.0 * corner + cheek), -5.0 * corner - 3.0 * cheek, shade
    return build


def _risorius(side):
    def build(U, V, rng):
        cx, cy = MOUTH_CORNERS[0 if side < 0 else 1]
        dimple = -30.0 * _gauss(U, V, cx + side * 10, cy + 3, 2.2, 6) \
            + 6.0 * _gauss(U, V, cx + side * 13, cy + 3, 2.5, 6)
        return side * 8.0 * _gauss(U, V, cx, cy, 9, 7), np.zeros_like(U), dimple
    return build


def _triangularis(side):
    def build(U, V, rng):
        cx, cy = MOUTH_CORNERS[0 if side < 0 else 1]
        corner = _gauss(U, V, cx, cy + 2, 9, 9)
        marionette = _line(U, V, [(cx + side, cy + 5), (cx + side * 4, cy + 13), (cx + side * 5, cy + 20)], 2.2)
        shade = -15.0 * marionette - 6.0 * _gauss(U, V, cx + side * 3, cy + 13, 5, 5)
        return side * 1.0 * corner, 5.5 * corner, shade
    return build


def _mentalis(U, V, rng):
    # the "peach stone" chin: a fine even dimpling over the chin boss, whose top bulges up
    dimpling = cv2.GaussianBlur(rng.standard_normal(U.shape).astype(np.float32), (0, 0), 1.2)
    dimpling /= dimpling.std()
    boss = _gauss(U, V, 160, 214, 14, 7)
    shade = 9.0 * np.clip(boss * 1.6, 0, 1) * dimpling + 6.0 * _gauss(U, V, 160, 207, 10, 4)
    dy = -3.0 * _gauss(U, V, 160, 214, 16, 8)
    return np.zeros_like(U), dy, shade


_MUSCLE_BUILDERS = (
    _frontalis_side(-1), _frontalis_medial, _frontalis_side(+1), _corrugator,
    _orbicularis_oculi(-1), _orbicularis_oculi(+1), _palpebral(-1), _palpebral(+1),
    _levator_labii, _zygomatic(-1), _zygomatic(+1), _risorius(-1), _risorius(+1),
    _triangularis(-1), _triangularis(+1), _mentalis,
)
assert len(_MUSCLE_BUILDERS) == N_MUSCLES


# ----------------------------------------------------------------------------- sessions

def _smooth_sway(n_frames: int, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    """A smooth random wander starting at 0: a sum of three slow sines minus their value at t=0."""
    t = np.arange(n_frames, dtype=np.float64)
    periods = rng.uniform(60.0, 260.0, 3)
    phases = rng.uniform(0.0, 2 * np.pi, 3)
    weights = rng.uniform(0.5, 1.0, 3)
    wave = sum(k * (np.sin(2 * np.pi * t / p + f) - np.sin(f)) for k, p, f in zip(weights, periods, phases))
    return amplitude * wave / weights.sum()


def _sway_poses(n_frames: int, rng: np.random.Generator, roll_deg: float, shift: float,
                lift: float, zoom: float) -> list[HeadPose]:
    rolls, txs, tys, scales = (_smooth_sway(n_frames, rng, a) for a in (roll_deg, shift, lift, zoom))
    return [HeadPose(float(r), float(x), float(y), float(1.0 + s))
            for r, x, y, s in zip(rolls, txs, tys, scales)]


def combination_muscles(gesture: str) -> list[int]:
    """The muscles a gesture fires: a catalogue gesture's, or all of a combination's parts'
    ("smile+cheek_pinch": both zygomatics and both risorii, each CR's pair at once)."""
    return sorted({m for part in gesture.split(catalogue.COMBINE) for m in muscles_of_gesture(part)})


def with_combinations(regions: dict, gestures: tuple[str, ...]) -> dict:
    """A copy of a regions.json dict where every CR holding a muscle of each part of a
    combination gesture holds that combination ("combinations", e.g. CR5 gets
    "zygomatic_left+risorius_left" for "smile+cheek_pinch")."""
    out = json.loads(json.dumps(regions))
    for region in out["regions"]:
        held = set(region["muscles"])
        for gesture in gestures:
            picked = [[m for m in muscles_of_gesture(part) if m in held]
                      for part in gesture.split(catalogue.COMBINE)]
            if all(len(p) == 1 for p in picked):
                combination = catalogue.muscle_name(catalogue.pseudo_id(p[0] for p in picked))
                region.setdefault("combinations", []).append(combination)
    return out


def _calibration_timeline(rng: np.random.Generator, reps: int, combinations: tuple[str, ...] = ()):
    """(truth (N,16), segments) of the nine gestures (then the combination gestures) x
    ``reps`` takes with neutral gaps."""
    rows: list[np.ndarray] = [np.zeros((int(rng.integers(10, 16)), N_MUSCLES), np.float32)]
    segments: list[dict] = []
    start = len(rows[0])
    for gesture in GESTURES + tuple(combinations):
        muscles = combination_muscles(gesture)
        for _ in range(reps):
            rise, hold, fall = (int(rng.integers(lo, hi)) for lo, hi in ((6, 16), (5, 12), (6, 16)))
            levels = np.concatenate([np.arange(1, rise + 1) / rise,            # positive: j / k
                                     np.ones(hold),                              # apex
                                     np.arange(fall, 0, -1) / (fall + 1)])       # negative
            take = np.zeros((len(levels), N_MUSCLES), np.float32)
            take[:, muscles] = levels[:, None]
            rows.append(take)
            for phase, length in (("positive", rise), ("apex", hold), ("negative", fall)):
                segments.append({"gesture": gesture, "phase": phase, "start": start,
                                 "end": start + length - 1})
                start += length
            gap = int(rng.integers(6, 13))
            rows.append(np.zeros((gap, N_MUSCLES), np.float32))
            start += gap
    return np.concatenate(rows), segments


def make_calibration_session(seed: int = 0, reps: int = 6, size: tuple[int, int] = REFERENCE_SIZE,
                             noise_sigma: float = 1.0, sway: float = 1.0,
                             actor: SyntheticActor | None = None,
                             combinations: tuple[str, ...] = ()) -> CalibrationSession:
    """The guided calibration video: every gesture ``reps`` times, exactly labelled.

    Opt-in `combinations` (gestures such as "smile+cheek_pinch", issue 16 §6): after the nine,
    each is performed ``reps`` times with all its muscles at once, labelled under its name, and
    the regions hold the combination (with_combinations). Without it nothing changes."""
    rng = np.random.default_rng(seed)
    actor = actor or SyntheticActor(seed, size)
    truth, segments = _calibration_timeline(rng, reps, tuple(combinations))
    poses = _sway_poses(len(truth), rng, 1.5 * sway, 2.5 * sway, 1.5 * sway, 0.01 * sway)
    frames = actor.render_sequence(truth, poses, [Lighting()] * len(truth), rng, noise_sigma)
    return CalibrationSession(
        frames=frames, labels={"neutral_frame": 0, "segments": segments},
        regions=with_combinations(actor.regions(), tuple(combinations)),
        truth=truth, leds=np.stack([actor.led_positions(p) for p in poses]))


def _region_schedule(rng: np.random.Generator, n_frames: int, muscles: list[int],
                     lead_in: int, combinations: list[list[int]] | None = None) -> np.ndarray:
    """Intensities (n_frames, 16) of one CR: random events of one muscle at a time, each a smooth
    ramp up, a hold and a ramp down at a random peak, separated by neutral gaps."""
    truth = np.zeros((n_frames, N_MUSCLES), np.float32)
    t = lead_in + int(rng.integers(0, 40))
    options = [[m] for m in muscles] + list(combinations or [])
    while t < n_frames:
        # (the plain draw without combinations keeps the default performances as they were)
        muscle = int(rng.choice(muscles)) if not combinations else options[int(rng.integers(len(options)))]
        rise, hold, fall = (int(rng.integers(lo, hi)) for lo, hi in ((5, 20), (3, 25), (5, 20)))
        peak = float(rng.uniform(0.35, 1.0))
        envelope = np.concatenate([np.arange(1, rise + 1) / rise, np.ones(hold),
                                   np.arange(fall, 0, -1) / (fall + 1)]) * peak
        end = min(t + len(envelope), n_frames)
        truth[t:end, np.atleast_1d(muscle)] = envelope[:end - t, None]
        t = end + int(rng.integers(8, 50))
    return truth


def _combinations_in(muscles: list[int], gestures: tuple[str, ...]) -> list[list[int]]:
    """The muscle sets of the combination gestures a CR holding `muscles` performs."""
    out = []
    for gesture in gestures:
        picked = [[m for m in muscles_of_gesture(part) if m in muscles]
                  for part in gesture.split(catalogue.COMBINE)]
        if all(len(p) == 1 for p in picked):
            out.append([p[0] for p in picked])
    return out


def _lighting_course(n_frames: int, change: bool) -> list[Lighting]:
    """Constant light, then (with ``change``) a 40-frame fade from the middle on to dimmer light
    with a side gradient, as when a lamp moves."""
    if not change:
        return [Lighting()] * n_frames
    begin = n_frames // 2
    mix = _smoothstep((np.arange(n_frames) - begin) / 40.0)
    return [Lighting(gain=float(1.0 - 0.15 * k), gradient_x=float(24.0 * k), gradient_y=float(-8.0 * k))
            for k in mix]


def make_performance(seed: int = 1, n_frames: int = 600, size: tuple[int, int] = REFERENCE_SIZE,
                     head_motion: bool = True, lighting_change: bool = True, noise_sigma: float = 2.0,
                     actor: SyntheticActor | None = None,
                     combinations: tuple[str, ...] = ()) -> Performance:
    """A free performance: several CRs active at once, one muscle per CR at a time.

    Opt-in `combinations` (gestures such as "smile+cheek_pinch"): a CR holding a muscle of each
    part also performs the combination (both muscles at once) as one more choice of event.

    The actor's face (skin texture) comes from ``actor`` or ``SyntheticActor(0, size)`` - the same
    face as the default calibration session - while ``seed`` drives the performance itself."""
    rng = np.random.default_rng(seed)
    actor = actor or SyntheticActor(0, size)
    lead_in = 10
    muscles_by_region: dict[str, list[int]] = {}
    for m in MUSCLES:
        muscles_by_region.setdefault(m.default_region, []).append(m.id)
    truth = sum(_region_schedule(rng, n_frames, ids, lead_in,
                                 _combinations_in(ids, tuple(combinations)))
                for ids in muscles_by_region.values())
    if head_motion:
        poses = _sway_poses(n_frames, rng, 4.0, 7.0, 4.0, 0.03)
        poses[:lead_in] = [HeadPose()] * lead_in
    else:
        poses = [HeadPose()] * n_frames
    frames = actor.render_sequence(truth, poses, _lighting_course(n_frames, lighting_change), rng,
                                   noise_sigma)
    return Performance(frames=frames, truth=truth.astype(np.float32),
                       leds=np.stack([actor.led_positions(p) for p in poses]))
