"""Generate the bundled cartoon character "pip" (characters/pip/) with OpenCV drawing.

The face is one parametric drawing: every CR state redraws the whole face with one muscle's
parameter set to the level's intensity and keeps the CR's rectangle as the sample, so a sample
agrees with the neutral drawing wherever that muscle does not act. Each feature that a muscle
moves is kept at least a feather width (10 px) inside its CR's rectangle, so the compositor's
feathered border falls on unchanged pixels. The drawing is parametric in a 320 x 350 design
space and rendered at SCALE times that (default 3.2: 1024 x 1120 px, the artist's resolution,
independent of the 320 x 240 analysis frame), supersampled (4x at scale 1, 2x from scale 2 on)
and reduced with area averaging, which gives clean anti-aliased ink lines and flat cel shading.

Outside the head, ears and hair the drawing is transparent, so an export's background
(`--background`, a chroma key, alpha in .mov/.webm/PNG) fills exactly the surround. The alpha
comes from drawing the face twice, over black and over white: a pixel's coverage is
1 - (on_white - on_black) / 255 and its premultiplied colour is the black-ground render; both
are reduced together and un-premultiplied, so anti-aliased edges carry no ground colour.

    .venv/bin/python -m characters.make_cartoon [OUT_DIR] [--scale S]   # default characters/pip, 3.2
"""
from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np

from model.character import Character, level_centre
from model.regions import load_default_template

W, H = 320, 350             # the design space: every coordinate below is in it
SCALE = 3.2                 # output pixels per design unit: 1024 x 1120 px
_px = 4.0                   # supersampled raster pixels per design unit, set by _draw_over
INK = (58, 38, 36)
SKIN = (252, 212, 178)
SKIN_SHADE = (230, 176, 144)
CREASE = (196, 128, 104)
BLUSH = (244, 170, 160)
HAIR = (92, 56, 40)
HAIR_LIGHT = (132, 84, 58)
WHITE = (255, 255, 255)
IRIS = (70, 130, 120)
LIP = (200, 96, 92)

# Placement rectangles [x, y, w, h] on pip's face in design units (not where an actor's features
# are); scaled_rects gives them in output pixels.
RECTS = {
    "CR0": (70, 56, 66, 80), "CR1": (126, 84, 68, 56), "CR2": (184, 56, 66, 80),
    "CR3": (72, 128, 76, 56), "CR4": (172, 128, 76, 56), "CR7": (132, 164, 56, 52),
    "CR5": (96, 206, 68, 62), "CR6": (156, 206, 68, 62), "CR8": (122, 258, 76, 56),
}

# Muscle ids (catalogue) by the parameter they drive.
FRONTALIS_L, FRONTALIS_M, FRONTALIS_R, CORRUGATOR = 0, 1, 2, 3
SQUINT_L, SQUINT_R, BLINK_L, BLINK_R = 4, 5, 6, 7
SNARL, SMILE_L, SMILE_R, PINCH_L, PINCH_R, FROWN_L, FROWN_R, CHIN = range(8, 16)


def supersampling(scale: float) -> int:
    """Raster pixels per output pixel: 4x at the small scale, 2x for large drawings (whose
    strokes are several pixels wide already)."""
    return 4 if scale < 2 else 2


def scaled_rects(scale: float = SCALE) -> dict[str, tuple[int, int, int, int]]:
    return {name: tuple(int(round(v * scale)) for v in rect) for name, rect in RECTS.items()}


def pts(points) -> np.ndarray:
    return np.round(np.asarray(points, dtype=np.float64) * _px).astype(np.int32).reshape(-1, 1, 2)


def line(img, points, color, width):
    cv2.polylines(img, [pts(points)], False, color, max(1, round(width * _px)), cv2.LINE_AA)


def fill(img, points, color):
    cv2.fillPoly(img, [pts(points)], color, cv2.LINE_AA)


def ellipse(img, centre, axes, color, width=-1, angle=0.0, arc=(0, 360)):
    c = tuple(int(round(v * _px)) for v in centre)
    a = tuple(int(round(v * _px)) for v in axes)
    cv2.ellipse(img, c, a, angle, arc[0], arc[1], color, -1 if width < 0 else max(1, round(width * _px)),
                cv2.LINE_AA)


def bezier(p0, p1, p2, n=24) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)[:, None]
    p0, p1, p2 = (np.asarray(p, np.float64) for p in (p0, p1, p2))
    return (1 - t) ** 2 * p0 + 2 * (1 - t) * t * p1 + t ** 2 * p2


def ramp(t, t0, t1):
    """0 before t0, 1 after t1, smooth in between."""
    u = np.clip((np.asarray(t, np.float64) - t0) / (t1 - t0), 0.0, 1.0)
    return u * u * (3 - 2 * u)


def tapered_stroke(img, centre_line: np.ndarray, w_start: float, w_end: float, color):
    """A filled brush stroke along a polyline, tapering from w_start to w_end."""
    d = np.gradient(centre_line, axis=0)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-9
    half = np.linspace(w_start, w_end, len(centre_line))[:, None] / 2
    outline = np.concatenate([centre_line + n * half, (centre_line - n * half)[::-1]])
    fill(img, outline, color)
    line(img, outline, INK, 1.0)


# ---- the face, part by part; `side` is -1 for the viewer's left, +1 for the right -------------

def draw_head(img):
    ellipse(img, (40, 196), (16, 24), SKIN)                       # ears
    ellipse(img, (40, 196), (16, 24), INK, 2.5)
    ellipse(img, (280, 196), (16, 24), SKIN)
    ellipse(img, (280, 196), (16, 24), INK, 2.5)
    ellipse(img, (160, 190), (122, 140), SKIN)
    # Cel shadow: the right-hand crescent of the head (light from the upper left).
    shade = np.zeros(img.shape[:2], np.uint8)
    ellipse(shade, (160, 190), (122, 140), 255)
    ellipse(shade, (142, 180), (124, 146), 0)
    img[shade > 127] = SKIN_SHADE
    ellipse(img, (160, 190), (122, 140), INK, 3)
    ellipse(img, (104, 206), (14, 8), BLUSH)
    ellipse(img, (216, 206), (14, 8), BLUSH)


def draw_hair(img):
    """Hair = the head ellipse grown a little, above a fringe line that drops into sideburns,
    plus a scalloped crown; one mask, outlined along its contour."""
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) / np.float32(_px)
    u = (xx - 160) / 128
    inside = u ** 2 + ((yy - 188) / 148) ** 2 <= 1.0
    fringe = 76 + 40 * u ** 6 - 10 * np.exp(-((xx - 138) / 26) ** 2) + 4 * np.sin(xx / 9)
    crown = (np.abs(u) < 0.8) & (yy > 34 + 8 * np.abs(np.sin(xx / 13)) + 30 * u ** 2)
    mask = (((inside | crown) & (yy < fringe)) * 255).astype(np.uint8)
    img[mask > 0] = HAIR
    line(img, bezier((110, 50), (140, 42), (170, 46)), HAIR_LIGHT, 3)
    line(img, bezier((190, 52), (210, 50), (226, 60)), HAIR_LIGHT, 3)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    cv2.drawContours(img, contours, -1, INK, max(1, round(3 * _px)), cv2.LINE_AA)


def draw_brow(img, side, lateral, medial, knit):
    inner_x, outer_x = 160 + side * 14, 160 + side * 68
    t = np.linspace(0.0, 1.0, 32)
    x = inner_x + (outer_x - inner_x) * t
    y = 122 - 6 * t - 9 * np.sin(np.pi * t * 0.9)
    inner_part = 1 - ramp(t, 0.0, 0.28)
    y = y - 15 * lateral * ramp(t, 0.32, 0.62) - 10 * medial * inner_part + 5 * knit * inner_part
    x = x - side * 5 * knit * inner_part
    tapered_stroke(img, np.stack([x, y], 1), 7.0 + 2 * knit, 3.0, HAIR)


def draw_forehead_lines(img, side, lateral):
    if lateral <= 0:
        return
    cx = 160 + side * 50
    for i in range(1 + int(lateral * 2.2)):
        y = 98 - 9 * i - 6 * lateral
        bow = 2 + 3 * lateral
        line(img, bezier((cx - 18, y + bow * 0.3), (cx, y - bow), (cx + 18, y + bow * 0.3)), CREASE,
             1.2 + 1.2 * lateral)


def draw_brow_centre_lines(img, medial, knit):
    if medial > 0:
        for i in range(1 + int(medial * 1.9)):
            y = 106 - 7 * i
            line(img, bezier((149, y + 1), (160, y - 2 - 2 * medial), (171, y + 1)), CREASE, 1.2 + medial)
    if knit > 0:
        length = 6 + 8 * knit
        for dx in (-4, 4):
            line(img, bezier((160 + dx, 116 - length / 2), (160 + dx * 0.4, 116), (160 + dx, 116 + length / 2)),
                 CREASE, 1.2 + 1.3 * knit)


def draw_eye(img, side, squint, blink):
    cx, cy = 160 + side * 48, 156.0
    half_w = 20.0
    x = np.linspace(cx - half_w, cx + half_w, 40)
    u = (x - cx) / half_w
    arch = np.sqrt(np.clip(1 - u ** 2, 0, 1))
    upper_open = cy - 15 * arch - 1
    lower = cy + 10 * arch - 9 * squint * arch
    upper = upper_open + 5 * squint * arch
    closed = lower - 1.5 * arch
    upper = upper + (closed - upper) * blink
    opening = np.concatenate([np.stack([x, upper], 1), np.stack([x, lower], 1)[::-1]])
    if blink < 0.97:
        mask = np.zeros(img.shape[:2], np.uint8)
        fill(mask, opening, 255)
        eye = img.copy()
        fill(eye, opening, WHITE)
        ellipse(eye, (cx + 1, cy - 2), (9.5, 10), IRIS)
        ellipse(eye, (cx + 1, cy - 2), (4.5, 5), INK)
        ellipse(eye, (cx - 2, cy - 6), (2.5, 2.5), WHITE)
        img[mask > 127] = eye[mask > 127]
        line(img, np.stack([x, lower], 1), INK, 1.4)
    line(img, np.stack([x, upper], 1), INK, 3.2)
    for k in (0.15, 0.5):   # a few lashes at the outer corner
        i = int(len(x) * (k if side < 0 else 1 - k))
        px, py = x[i], upper[i]
        line(img, [(px, py), (px + side * 4, py - 4 + 3 * blink)], INK, 1.6)
    line(img, bezier((cx - 16, cy - 20), (cx, cy - 25), (cx + 16, cy - 20)), CREASE, 1.2)
    if squint > 0:
        corner = cx + side * (half_w + 3)
        for i in range(1 + int(squint * 2.2)):
            dy = (i - (squint * 2.2) / 2) * 5
            line(img, [(corner, cy + dy * 0.5), (corner + side * (5 + 4 * squint), cy + dy * 1.3)],
                 CREASE, 1.2 + squint)
        line(img, bezier((cx - 13, cy + 17 - 4 * squint), (cx, cy + 12 - 6 * squint), (cx + 13, cy + 17 - 4 * squint)),
             CREASE, 1.2 + squint)


def draw_nose(img, snarl):
    lift = 5 * snarl
    flare = 3 * snarl
    ellipse(img, (164, 188 - lift), (12 + flare, 9), SKIN_SHADE, arc=(-70, 110))
    line(img, bezier((165, 166), (172, 176 - lift), (171, 186 - lift)), INK, 2.2)
    line(img, bezier((146 - flare, 192 - lift), (160, 204 - lift), (174 + flare, 192 - lift)), INK, 2.6)
    for side in (-1, 1):
        ellipse(img, (160 + side * (7 + flare * 0.6), 194 - lift), (3 + flare * 0.4, 2 + snarl), INK,
                angle=side * 20)
        if snarl > 0:
            wing_x = 160 + side * (15 + flare)
            line(img, bezier((wing_x, 188 - lift), (wing_x + side * 5, 196 - lift), (wing_x + side * 4, 204 - lift * 0.5)),
                 CREASE, 1.2 + snarl)
    for i in range(int(round(snarl * 4))):
        y = 174 + 4 * i - lift * 0.4
        line(img, bezier((153, y + 1), (160, y - 2), (167, y + 1)), CREASE, 1.4)


def mouth_corner(side, smile, pinch, frown):
    x = 160 + side * (34 + 6 * smile + 14 * pinch - 2 * frown)
    y = 238 - 14 * smile - 4 * pinch + 12 * frown
    return np.array([x, y])


def draw_mouth_half(img, side, smile, pinch, frown):
    centre = np.array([160.0, 238.0])
    corner = mouth_corner(side, smile, pinch, frown)
    # The centre stays fixed with a horizontal tangent so the two halves always meet cleanly.
    ctrl = np.array([160 + side * 18.0, 238 + 1.5 * smile - 1 * frown - 1.5 * pinch])
    tapered_stroke(img, bezier(centre, ctrl, corner), 4.0, 2.6 - 0.8 * pinch, LIP)
    cx, cy = corner
    if smile > 0:
        line(img, bezier((cx + side * 3, cy - 9 - 2 * smile), (cx + side * (8 + 3 * smile), cy), (cx + side * 3, cy + 8)),
             CREASE, 1.2 + 1.3 * smile)
    if frown > 0:
        line(img, bezier((cx + side * 2, cy + 3), (cx + side * 5, cy + 8 + 2 * frown), (cx + side * 3, cy + 12 + 2 * frown)),
             CREASE, 1.2 + 1.3 * frown)
    if pinch > 0:
        # Lips pressed and pulled sideways: a pinched-in dimple and a cheek fold beside the corner.
        line(img, bezier((cx + side * 3, cy - 6 - 2 * pinch), (cx + side * 7, cy), (cx + side * 3, cy + 6 + 2 * pinch)),
             CREASE, 1.4 + 1.6 * pinch)
        ellipse(img, (cx + side * 10, cy + 2), (1.5 + 1.5 * pinch, 2 + 2 * pinch), CREASE)
        line(img, bezier((cx - side * 12, cy + 5), (cx - side * 6, cy + 7 + 2 * pinch), (cx, cy + 4)), CREASE, 1.2 + pinch)


def draw_lower_lip(img):
    line(img, bezier((150, 249), (160, 253), (170, 249)), CREASE, 1.6)


def draw_chin(img, crinkle):
    y = 274 - 4 * crinkle
    line(img, bezier((148 - 4 * crinkle, y + 1), (160, y - 3 - 3 * crinkle), (172 + 4 * crinkle, y + 1)), CREASE,
         1.4 + 1.4 * crinkle)
    if crinkle <= 0:
        return
    ellipse(img, (160, 289 - 3 * crinkle), (16, 9), SKIN_SHADE, arc=(200, 340))
    dimples = [(150, 284), (170, 284), (160, 292), (144, 294), (176, 294), (152, 300), (168, 300), (160, 283)]
    for px, py in dimples[: int(round(2 * crinkle * 4))]:
        ellipse(img, (px, py - 3 * crinkle), (1.6, 1.2), CREASE)


def output_size(scale: float = SCALE) -> tuple[int, int]:
    return int(round(W * scale)), int(round(H * scale))


def draw_face(params: dict[int, float], scale: float = SCALE) -> np.ndarray:
    """RGBA uint8 of pip, output_size(scale), with muscle intensities `params` (catalogue
    id -> 0..1), transparent outside the character."""
    on_black = _draw_over(0, params, scale).astype(np.float32)
    on_white = _draw_over(255, params, scale).astype(np.float32)
    coverage = np.clip(1.0 - (on_white - on_black).mean(axis=2, keepdims=True) / 255.0, 0.0, 1.0)
    del on_white
    size = output_size(scale)
    small_colour = cv2.resize(on_black, size, interpolation=cv2.INTER_AREA)   # premultiplied
    small_alpha = cv2.resize(coverage, size, interpolation=cv2.INTER_AREA)[:, :, None]
    colour = np.divide(small_colour, small_alpha, out=np.zeros_like(small_colour), where=small_alpha > 1e-4)
    alpha = np.rint(small_alpha * 255.0)
    rgba = np.concatenate([np.clip(np.rint(colour), 0, 255), alpha], axis=2).astype(np.uint8)
    rgba[rgba[:, :, 3] == 0, :3] = 0
    return rgba


def _draw_over(ground: int, params: dict[int, float], scale: float) -> np.ndarray:
    """The supersampled RGB drawing over a flat gray level `ground`."""
    def p(muscle: int) -> float:
        return float(params.get(muscle, 0.0))

    global _px   # the drawing helpers' design-unit -> raster-pixel factor
    ss = supersampling(scale)
    _px = scale * ss
    w, h = output_size(scale)
    img = np.full((h * ss, w * ss, 3), ground, np.uint8)
    draw_head(img)
    draw_hair(img)
    draw_forehead_lines(img, -1, p(FRONTALIS_L))
    draw_forehead_lines(img, +1, p(FRONTALIS_R))
    draw_brow_centre_lines(img, p(FRONTALIS_M), p(CORRUGATOR))
    draw_brow(img, -1, p(FRONTALIS_L), p(FRONTALIS_M), p(CORRUGATOR))
    draw_brow(img, +1, p(FRONTALIS_R), p(FRONTALIS_M), p(CORRUGATOR))
    draw_eye(img, -1, p(SQUINT_L), p(BLINK_L))
    draw_eye(img, +1, p(SQUINT_R), p(BLINK_R))
    draw_nose(img, p(SNARL))
    draw_lower_lip(img)
    draw_mouth_half(img, -1, p(SMILE_L), p(PINCH_L), p(FROWN_L))
    draw_mouth_half(img, +1, p(SMILE_R), p(PINCH_R), p(FROWN_R))
    draw_chin(img, p(CHIN))
    return img


def level_intensity(level: int, levels: int) -> float:
    """Draw level k at the top of its interval ((k-1)/L, k/L], so level 4 is the full gesture."""
    return min(1.0, level_centre(level, levels) + 0.5 / levels)


def make_character(name: str = "pip", scale: float = SCALE, progress=None) -> Character:
    ch = Character.new(name, load_default_template(), draw_face({}, scale), rects=scaled_rects(scale))
    states = ch.states()
    for done, (region, muscle, level) in enumerate(states):
        if progress is not None:
            progress(done / len(states), f"{region} {muscle} {level}")
        x, y, w, h = ch.rects[region]
        face = draw_face({muscle: level_intensity(level, ch.levels)}, scale)
        ch.set_sample(region, muscle, level, _over_neutral(face[y:y + h, x:x + w], ch.neutral[y:y + h, x:x + w]))
    return ch


def _over_neutral(sample: np.ndarray, neutral: np.ndarray) -> np.ndarray:
    """The sample with its semi-transparent edge pixels that equal the neutral drawing made
    fully transparent: blending such a pixel "over" itself would thicken the silhouette's edge."""
    same_edge = (sample == neutral).all(axis=2) & (sample[:, :, 3] < 255)
    out = sample.copy()
    out[same_edge] = 0
    return out


def main(argv: list[str]) -> int:
    import argparse
    parser = argparse.ArgumentParser(prog="make_cartoon", description="Draw the bundled character pip.")
    parser.add_argument("out", nargs="?", type=Path, default=Path(__file__).resolve().parent / "pip")
    parser.add_argument("--scale", type=float, default=SCALE,
                        help=f"output pixels per design unit ({W}x{H}); default {SCALE}")
    args = parser.parse_args(argv)
    character = make_character(scale=args.scale)
    character.save(args.out)
    w, h = character.size
    print(f"wrote {args.out} ({w}x{h})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
