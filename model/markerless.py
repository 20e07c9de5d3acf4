"""Markerless registration (DESIGN §1 step 1, method `markerless`): no glasses, only the face.

The pose reference stays four points in the neutral frame (TL, TR, BL, BR; `project.led_reference`)
so the rest of the pipeline is unchanged: here they are the corners of the face box found on the
neutral frame, and each frame's registration is the similarity that maps the neutral frame onto
it, applied to those four corners (the bilinear warp from them then reproduces the similarity).

How a frame is registered, always *to the neutral frame* (never chained frame to frame, so it
does not drift):

- Both images are made lighting invariant first: log of the intensity (a multiplicative gain
  becomes an additive offset) minus its local mean (a smooth gain field, i.e. a gain and its
  gradient across the face, is removed). On the photographed face with the hard lighting change
  (tests/bench_markerless.py) this takes the registration error from ~4 px to ~0.1 px.
- Feature points of the neutral frame on the face's rigid parts (hair line, face outline, what
  lies outside every expression zone and every CR polygon of the template) are followed into
  the frame by pyramidal Lucas-Kanade from the neutral frame, starting from the previous frame's
  similarity (`OPTFLOW_USE_INITIAL_FLOW`); a forward-backward check drops unreliable points and
  a RANSAC similarity fit (`estimateAffinePartial2D`, refined on its inliers) the points an
  expression or an occluder moved.
- Confidence = the share of the neutral frame's points that are inliers, times a fall-off with
  their RMS residual. Below `min_confidence` (or too few inliers, or an implausible similarity)
  the frame is `lost`. After a lost frame (or at the start) the search restarts with more
  pyramid levels from the last good similarity and from the identity and, every few frames
  while lost, from a Haar face detection; success is `redetected`.

    reference = FaceReference.from_neutral(neutral_img, template)   # NoFaceError without a face
    reg = MarkerlessRegistrar(reference)
    r = reg.update(img)            # FrameRegistration(points (4, 2) | None, status, confidence)

Measured (one core, 320x240, median per frame): 0.6 ms while tracking (`coart bench`: the
lighting-invariant image 0.16, Lucas-Kanade forward and back 0.34, RANSAC 0.05); a lost frame
costs a few ms more (the wider search) and, every `detect_every` lost frames, a face detection
(~20 ms). Registration error on the photographed face (tests/bench_markerless.py: sway, light
change, noise, mp4): median 0.08 px, worst 0.4 px on the face box's corners, so no direct (ECC)
refinement is run; per-CR accuracy and intensity error match the LED method's. No learned
landmark model is used: none that ships its weights is installed, and this needs none.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from model.errors import CoartError
from model.registration import LOST, FrameRegistration

METHOD = "markerless"
FACE_CASCADE = "haarcascade_frontalface_default.xml"
EXTRA_KEY = "markerless"   # project.extra: {"neutral_frame": N, "face": [x, y, w, h]}

# The rigid search zone and the expression zones, as fractions of the Haar face box (x, y, w, h):
# the box spans about brow-to-chin and cheek-to-cheek. Kept: the hair line above, the face's
# outline at the sides; excluded: forehead creases, brows and eyes, nose, mouth, cheeks and chin.
SEARCH_ZONE = (-0.12, -0.32, 1.12, 1.12)
EXPRESSION_ZONES = ((0.10, 0.05, 0.90, 0.55),    # forehead lines, brows, eyes
                    (0.12, 0.50, 0.88, 1.15))    # nose, cheeks, mouth, chin


FEATURE_SMOOTHING = 1.5   # px (Gaussian sigma) before corners are picked
FEATURE_QUALITY = 0.03    # weakest corner kept, relative to the strongest
CORNER_BLOCK = 7
NOISE_CORNERS = 0.3       # x noise sigma²: about 3 x the strongest corner of smoothed pure noise


class NoFaceError(CoartError):
    """No face where the markerless registration needs one (the neutral frame)."""


@dataclass(frozen=True)
class MarkerlessParams:
    max_features: int = 60          # rigid feature points taken from the neutral frame
    feature_spacing: float = 8.0    # px between them
    window: int = 11                # Lucas-Kanade window (px)
    levels: int = 1                 # pyramid levels while tracking (the guess is close)
    search_levels: int = 3          # ... when re-acquiring (the guess may be far)
    highpass: int = 15              # box size of the local mean removed (lighting invariance)
    max_fb_error: float = 0.7       # px, forward-backward disagreement tolerated per point
    ransac_threshold: float = 1.0   # px
    min_inliers: int = 10
    min_confidence: float = 0.3
    residual_scale: float = 0.5     # px: the RMS residual at which confidence halves
    max_scale_change: float = 1.6   # plausible similarity: scale within [1/x, x] ...
    max_rotation_deg: float = 35.0  # ... and rotation within +-x
    detect_every: int = 5           # while lost, a face detection at most every n frames
    mask_margin: int = 4            # px kept away from CR polygons and the zones' edges


# ----------------------------------------------------------------------------- building blocks

@lru_cache(maxsize=1)
def _face_cascade() -> cv2.CascadeClassifier:
    cascade = cv2.CascadeClassifier(cv2.data.haarcascades + FACE_CASCADE)
    if cascade.empty():
        raise CoartError(f"OpenCV's face cascade {FACE_CASCADE} could not be loaded")
    return cascade


def find_face(img: np.ndarray, min_size: int = 40) -> tuple[int, int, int, int] | None:
    """The largest frontal face (x, y, w, h) of a grayscale frame, or None."""
    faces = _face_cascade().detectMultiScale(_grey(img), scaleFactor=1.1, minNeighbors=4,
                                             minSize=(min_size, min_size))
    if len(faces) == 0:
        return None
    x, y, w, h = max(faces.tolist(), key=lambda f: f[2] * f[3])
    return int(x), int(y), int(w), int(h)


def face_reference_points(face: tuple[int, int, int, int]) -> np.ndarray:
    """The four virtual reference points: the face box's corners, TL, TR, BL, BR."""
    x, y, w, h = (float(v) for v in face)
    return np.array([[x, y], [x + w, y], [x, y + h], [x + w, y + h]], np.float64)


_LOG_LUT = (np.log(np.arange(256, dtype=np.float64) + 4.0) * 64.0).astype(np.float32).reshape(1, 256)
_HIGHPASS_GAIN = 2.0  # log units x 64 x 2: ~1.3 grey levels per 1 % of brightness


def lighting_invariant(img: np.ndarray, ksize: int = 15) -> np.ndarray:
    """uint8: 128 + (log I - its local mean over a ksize box), what the points are tracked on."""
    f = cv2.LUT(_grey(img), _LOG_LUT)
    return cv2.addWeighted(f, _HIGHPASS_GAIN, cv2.blur(f, (ksize, ksize)), -_HIGHPASS_GAIN, 128.0,
                           dtype=cv2.CV_8U)


def rigid_mask(frame_size: tuple[int, int], face: tuple[int, int, int, int], template=None,
               margin: int = 4) -> np.ndarray:
    """uint8 (h, w), 255 where points may be taken: the search zone around the face minus the
    expression zones and minus every CR polygon of `template` (each grown by `margin`)."""
    w, h = frame_size
    fx, fy, fw, fh = face

    def box(zone):
        x0, y0, x1, y1 = zone
        return (int(round(fx + x0 * fw)), int(round(fy + y0 * fh)),
                int(round(fx + x1 * fw)), int(round(fy + y1 * fh)))

    mask = np.zeros((h, w), np.uint8)
    x0, y0, x1, y1 = box(SEARCH_ZONE)
    cv2.rectangle(mask, (x0, y0), (x1, y1), 255, -1)
    moving = np.zeros((h, w), np.uint8)
    for zone in EXPRESSION_ZONES:
        x0, y0, x1, y1 = box(zone)
        cv2.rectangle(moving, (x0, y0), (x1, y1), 255, -1)
    if template is not None:
        for region in template.regions:
            moving[region.mask((w, h))] = 255
    if margin > 0:
        kernel = np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)
        moving = cv2.dilate(moving, kernel)
        mask = cv2.erode(mask, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    mask[moving > 0] = 0
    return mask


def _grey(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    if img.dtype != np.uint8:
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img


def _similarity(scale: float = 1.0, angle: float = 0.0, tx: float = 0.0, ty: float = 0.0) -> np.ndarray:
    c, s = scale * math.cos(angle), scale * math.sin(angle)
    return np.array([[c, -s, tx], [s, c, ty]], np.float64)


def _apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ transform[:, :2].T + transform[:, 2]


# ----------------------------------------------------------------------------- the neutral frame

class FaceReference:
    """What registration needs of the neutral frame: its lighting-invariant image, its rigid
    feature points, the face box and the four reference points."""

    def __init__(self, neutral: np.ndarray, face: tuple[int, int, int, int],
                 reference_points: np.ndarray | None = None, template=None,
                 params: MarkerlessParams | None = None):
        self.params = params or MarkerlessParams()
        neutral = _grey(neutral)
        self.frame_size = (neutral.shape[1], neutral.shape[0])
        self.face = tuple(int(v) for v in face)
        self.points = (face_reference_points(self.face) if reference_points is None
                       else np.asarray(reference_points, np.float64).reshape(4, 2).copy())
        self.image = lighting_invariant(neutral, self.params.highpass)
        mask = rigid_mask(self.frame_size, self.face, template, self.params.mask_margin)
        found = _rigid_corners(neutral, mask, self.params)
        self.features = (np.zeros((0, 2), np.float32) if found is None
                         else found.reshape(-1, 2).astype(np.float32))

    @classmethod
    def from_neutral(cls, neutral: np.ndarray, template=None, params: MarkerlessParams | None = None,
                     where: str = "the neutral frame") -> "FaceReference":
        """Find the face on the neutral frame (NoFaceError naming `where` otherwise)."""
        face = find_face(neutral)
        if face is None:
            raise NoFaceError(f"no face found in {where}")
        reference = cls(neutral, face, None, template, params)
        reference.check(where)
        return reference

    def check(self, where: str = "the neutral frame") -> None:
        if len(self.features) < 2 * self.params.min_inliers:
            raise NoFaceError(f"too few rigid feature points ({len(self.features)}) on the face in "
                              f"{where}: the hair line and the face outline must be visible")


def _rigid_corners(neutral: np.ndarray, mask: np.ndarray, params: MarkerlessParams):
    """Corners of the smoothed neutral frame under `mask`, stronger than any that camera noise
    makes on a flat background (those do not follow the head): the noise level is estimated from
    the frame's median |Laplacian| (white noise of sigma s gives 3.0 s), and pure noise smoothed
    like this has corner strengths below ~0.1 s²."""
    smooth = cv2.GaussianBlur(neutral.astype(np.float32), (0, 0), FEATURE_SMOOTHING)
    strength = cv2.cornerMinEigenVal(smooth, CORNER_BLOCK)
    inside = strength[mask > 0]
    if inside.size == 0 or inside.max() <= 0:
        return None
    noise = float(np.median(np.abs(cv2.Laplacian(neutral.astype(np.float32), cv2.CV_32F)))) / 3.0
    quality = min(max(FEATURE_QUALITY, NOISE_CORNERS * noise ** 2 / float(inside.max())), 0.5)
    return cv2.goodFeaturesToTrack(smooth, params.max_features, quality, params.feature_spacing,
                                   mask=mask, blockSize=CORNER_BLOCK)


# ----------------------------------------------------------------------------- the registrar

@dataclass(frozen=True)
class _Fit:
    transform: np.ndarray   # (2, 3) neutral -> frame
    confidence: float
    inliers: int
    residual: float         # RMS of the inliers (px)


class MarkerlessRegistrar:
    """The Registrar of model.registration for a face without markers."""

    method = METHOD

    def __init__(self, reference: FaceReference, params: MarkerlessParams | None = None):
        self.reference = reference
        self.params = params or reference.params
        self.reset()

    def reset(self) -> None:
        self._transform: np.ndarray | None = None     # of the last frame, None when it was lost
        self._last_good = _similarity()               # where a search starts
        self._last_points: np.ndarray | None = None
        self._lost_run = 0
        self.last_fit: _Fit | None = None

    @property
    def last_points(self) -> np.ndarray | None:
        return None if self._last_points is None else self._last_points.copy()

    def update(self, img: np.ndarray, frame: int | None = None) -> FrameRegistration:
        image = lighting_invariant(img, self.params.highpass)
        fit, status = None, "tracked"
        if self._transform is not None:
            fit = self._fit(image, self._transform, self.params.levels)
        if fit is None:
            fit, status = self._search(img, image), "redetected"
        if fit is None:
            self._transform = None
            self._lost_run += 1
            self.last_fit = None
            return LOST
        self._transform = self._last_good = fit.transform
        self._lost_run = 0
        self.last_fit = fit
        self._last_points = _apply(fit.transform, self.reference.points)
        return FrameRegistration(self._last_points.copy(), status, fit.confidence)

    def _search(self, img: np.ndarray, image: np.ndarray) -> _Fit | None:
        """Re-acquire: from the last good pose, the neutral pose, then (every few lost frames) a
        face detection; the best confident fit wins."""
        guesses = [self._last_good]
        if not np.allclose(self._last_good, _similarity()):
            guesses.append(_similarity())
        fits = [f for f in (self._fit(image, g, self.params.search_levels) for g in guesses) if f]
        if not fits and self._lost_run % self.params.detect_every == 0:
            guess = self._guess_from_face(img)
            fit = None if guess is None else self._fit(image, guess, self.params.search_levels)
            fits = [fit] if fit else []
        return max(fits, key=lambda f: f.confidence, default=None)

    def _guess_from_face(self, img: np.ndarray) -> np.ndarray | None:
        face = find_face(img, min_size=max(24, self.reference.face[2] // 2))
        if face is None:
            return None
        (x0, y0, w0, h0), (x, y, w, h) = self.reference.face, face
        scale = w / w0
        # The neutral face's centre maps onto the detected one's.
        cx0, cy0, cx, cy = x0 + w0 / 2, y0 + h0 / 2, x + w / 2, y + h / 2
        return _similarity(scale, 0.0, cx - scale * cx0, cy - scale * cy0)

    def _fit(self, image: np.ndarray, guess: np.ndarray, levels: int) -> _Fit | None:
        p = self.params
        ref = self.reference
        features = ref.features
        if len(features) < p.min_inliers:
            return None
        window = (p.window, p.window)
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 0.03)
        start = _apply(guess, features).astype(np.float32)
        moved, ok, _ = cv2.calcOpticalFlowPyrLK(ref.image, image, features, start, winSize=window,
                                                maxLevel=levels, criteria=criteria,
                                                flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        back, ok_back, _ = cv2.calcOpticalFlowPyrLK(image, ref.image, moved, features.copy(),
                                                    winSize=window, maxLevel=levels,
                                                    criteria=criteria,
                                                    flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        good = ((ok.ravel() == 1) & (ok_back.ravel() == 1)
                & (np.hypot(*(back - features).T) < p.max_fb_error))
        if good.sum() < p.min_inliers:
            return None
        src, dst = features[good], moved[good]
        transform, inlier = cv2.estimateAffinePartial2D(src, dst, method=cv2.RANSAC,
                                                        ransacReprojThreshold=p.ransac_threshold,
                                                        refineIters=10)
        if transform is None:
            return None
        inlier = inlier.ravel() == 1
        n = int(inlier.sum())
        if n < p.min_inliers or not self._plausible(transform):
            return None
        residual = float(np.sqrt(np.mean(np.sum((_apply(transform, src[inlier]) - dst[inlier]) ** 2,
                                                axis=1))))
        confidence = n / len(features) / (1.0 + (residual / p.residual_scale) ** 2)
        if confidence < p.min_confidence:
            return None
        return _Fit(transform, float(confidence), n, residual)

    def _plausible(self, transform: np.ndarray) -> bool:
        a, b = transform[0, 0], transform[1, 0]
        scale = math.hypot(a, b)
        limit = self.params.max_scale_change
        return (1 / limit <= scale <= limit
                and abs(math.degrees(math.atan2(b, a))) <= self.params.max_rotation_deg)


# ----------------------------------------------------------------------------- projects

def neutral_reference(neutral: np.ndarray, template=None, *, frame: int = 0,
                      where: str = "the neutral frame") -> tuple[np.ndarray, dict]:
    """For a new project: the four reference points of the face on its neutral frame and what
    the project keeps to rebuild the reference (`project.extra[EXTRA_KEY]`). NoFaceError when no
    face (or too little of its rigid parts) is visible."""
    reference = FaceReference.from_neutral(neutral, template, where=where)
    return reference.points.copy(), {"neutral_frame": int(frame), "face": list(reference.face)}


def markerless_registrar(project, params: MarkerlessParams | None = None) -> MarkerlessRegistrar:
    """The registrar of a markerless project: its neutral frame (read from the session video),
    face box and reference points, with its CR polygons kept out of the rigid parts."""
    info = project.extra.get(EXTRA_KEY) or {}
    frame = info.get("neutral_frame")
    if frame is None:
        frame = project.labels.neutral_frame if project.labels is not None else 0
    if project.led_reference is None:
        raise NoFaceError("the project has no face reference (create it with --registration "
                          "markerless)")
    img = _read_frame(project, int(frame))
    where = f"neutral frame {frame} of {project.video_path()}"
    face = info.get("face")
    if face is None:
        face = find_face(img)
        if face is None:
            raise NoFaceError(f"no face found in {where}")
    reference = FaceReference(img, face, project.led_reference, project.template, params)
    reference.check(where)
    return MarkerlessRegistrar(reference, params)


def _read_frame(project, frame: int) -> np.ndarray:
    path = project.video_path()
    try:
        stamp = path.stat().st_mtime_ns
    except OSError:
        stamp = None
    return _cached_frame(str(path), stamp, frame, tuple(project.template.frame_size),
                         project.training_source).copy()


_FRAME_CACHE: dict[tuple, np.ndarray] = {}


def _cached_frame(path: str, stamp, frame: int, size, open_source) -> np.ndarray:
    """The neutral frame is read once per video (every registrar of a project needs it)."""
    key = (path, stamp, frame, size)
    img = _FRAME_CACHE.get(key)
    if img is None:
        source = open_source()
        try:
            if not 0 <= frame < len(source):
                raise NoFaceError(f"neutral frame {frame} is past the end of {path}")
            img = source.read(frame)
        finally:
            source.close()
        _FRAME_CACHE.clear()   # one video at a time is plenty
        _FRAME_CACHE[key] = img
    return img
