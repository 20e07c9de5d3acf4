"""Per-CR training (DESIGN §1 "Training") and leave-one-take-out cross-validation.

For a CR, the data matrix C (n_pix x n_train) holds in its columns the masked, cropped,
raster-ordered pixel vectors of the pose- and Laplacian-normalised training frames.

- "ica": FastICA is fitted on C with the *pixels as samples*, so its sources are the basis images
  S (n_pix x k). M = pinv(S) (SVD) is computed once here. A frame x is described by K = Mx/‖Mx‖
  and the training signatures are the rows of normalize(M C) — exactly how frames are classified.
- "pca": the same with the first k left singular vectors of the centred C as basis (M = Sᵀ).
  Note: with pixels as samples, unit-variance whitening makes the ICA sources an orthogonal
  rotation (times a constant) of the centred PCA basis, so K and all distances agree; "ica" and
  "pca" classify alike (measured identical), ICA only changes what the basis images look like.
- "pixels": identity basis; the signatures are the normalised raw vectors. The identity is kept
  implicit (M and basis are stored as empty (0, n_pix) / (n_pix, 0) arrays) rather than as two
  n_pix² matrices per CR.

Descriptor: the normalised frame is smoothed by a Gaussian (DESCRIPTOR_BLUR px) before the
pixels are gathered, making the Laplacian a band-pass (a Laplacian of Gaussian): the Laplacian
alone amplifies camera noise and compression artefacts and is very sensitive to sub-pixel
registration error, while expression changes (folds, wrinkles, lid and lip shifts) are a few
pixels wide. Measured on the synthetic actor: active-CR accuracy 0.81 -> 0.95.
Each pixel is then weighted by the CR's feather (1 inside, falling to 0 over FEATHER_WIDTH px
at the polygon edge): a CR's border picks up its neighbours' muscles (a raised left brow
reaches into the centre CR), which the calibration cannot teach because one gesture moves them
together. Measured: accuracy 0.939 -> 0.964, intensity MAE 0.064 -> 0.042.
`Descriptor` is the one implementation used by training and analysis, and the model records
the Laplacian size, blur and feather it was trained with, so analysis sees the same features.

Labels: every labelled phase is trained on (model.labels.training_frames), and train_region
re-reads each muscle frame's intensity from the face, as its position between the neutral and
the apex states (face_intensities), because a technician's segment edges and the time-linear
staircase between them are not the face's own curve.

k is one (the face common to all frames) plus the number of principal components explaining
VARIANCE_KEPT of the frames' variation about their mean, capped by K_MAX and the training frames.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from model.catalogue import PHASES, PSEUDO_BASE, is_pseudo, muscle_name
from model.errors import CancelledError, TrainingError
from model.fileio import json_safe
from model.labels import Labels, training_frames
from model.leds import LedParams
from model.regions import Region, Template
from model.registration import LedRegistrar
from model.warp import PoseNormaliser

METHODS = ("ica", "pca", "pixels")
VARIANCE_KEPT = 0.95
K_MAX = 10
# Frames the basis is chosen and fitted on at most (evenly spaced; every frame still gets its
# signature): choose_k's Gram matrix and FastICA's whitening grow with the square (and cube)
# of the frames, and a spread sample spans the same few leading components.
BASIS_FRAMES = 1200
# Frames whose coefficients are computed at once (a float64 copy of this many, not of all).
COEFFICIENT_ROWS = 1024
ICA_MAX_ITER = 400
DESCRIPTOR_BLUR = 2.0
FEATHER_WIDTH = 16.0
EPS = 1e-12
NEIGHBOURS = 5          # nearest signatures that vote neutral/active and average the intensity
SIMILARITY_FLOOR = 1e-6  # keeps the inverse-distance weight of an exact match finite

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


@dataclass
class RegionModel:
    region: str
    method: str
    pixel_index: np.ndarray  # int64 (n_pix,) flat indices into the (h, w) normalised frame
    M: np.ndarray            # float32 (k, n_pix); (0, n_pix) for "pixels" (implicit identity)
    basis: np.ndarray        # float32 (n_pix, k); (n_pix, 0) for "pixels"
    signatures: np.ndarray   # float32 (n_train, k) unit rows
    muscle: np.ndarray       # int16 (n_train,), -1 = neutral, PSEUDO_BASE + j: combinations[j]
    intensity: np.ndarray    # float32 (n_train,)
    take: np.ndarray         # int16 (n_train,)
    laplacian_ksize: int = 3  # the descriptor this model was trained on (see Descriptor)
    blur: float = DESCRIPTOR_BLUR
    feather_width: float = FEATHER_WIDTH
    combinations: tuple[int, ...] = ()  # pseudo-muscle ids of the labels PSEUDO_BASE + j

    def state_id(self, label: int) -> int:
        """A class label's state: -1 neutral, a muscle id, or a pseudo-muscle id."""
        return self.combinations[label - PSEUDO_BASE] if label >= PSEUDO_BASE else int(label)

    @property
    def n_pixels(self) -> int:
        return int(self.pixel_index.size)

    @property
    def uses_identity(self) -> bool:
        return self.M.shape[0] == 0

    def describe(self, X: np.ndarray, dtype=np.float32) -> np.ndarray:
        """(n, k) unit descriptors K = Mx/‖Mx‖ of the rows of X (n, n_pix)."""
        X = np.atleast_2d(np.asarray(X, dtype))
        coeffs = X if self.uses_identity else X @ self.M.T.astype(dtype, copy=False)
        return coeffs / np.maximum(np.linalg.norm(coeffs, axis=1, keepdims=True), EPS)

    def classify_batch(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """State of each row of X by nearest_signatures_state: (muscle int16, intensity
        float32, distance float32 to the nearest signature)."""
        # In float64, so that a frame gets the same state alone as in a batch (the weighted
        # intensity would otherwise carry float32 rounding that differs with the batch size).
        similarity = self.describe(X, np.float64) @ self.signatures.T.astype(np.float64)
        muscle, intensity, best = nearest_signatures_state(
            similarity, np.broadcast_to(self.muscle, similarity.shape),
            np.broadcast_to(self.intensity, similarity.shape))
        # Both vectors have unit length, so ‖K − s‖² = 2 − 2 K·s.
        distance = np.sqrt(np.maximum(2.0 - 2.0 * best, 0.0))
        return muscle.astype(np.int16), intensity.astype(np.float32), distance.astype(np.float32)

    def classify(self, x: np.ndarray) -> tuple[int, float, float]:
        muscle, intensity, distance = self.classify_batch(np.asarray(x).reshape(1, -1))
        return int(muscle[0]), float(intensity[0]), float(distance[0])

    # ---- storage -----------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"region": np.array(self.region), "method": np.array(self.method),
                "pixel_index": self.pixel_index, "M": self.M, "basis": self.basis,
                "signatures": self.signatures, "muscle": self.muscle,
                "intensity": self.intensity, "take": self.take,
                "laplacian_ksize": np.array(self.laplacian_ksize, np.int64),
                "blur": np.array(self.blur, np.float64),
                "feather_width": np.array(self.feather_width, np.float64),
                # only with pseudo-muscles: older model files stay byte for byte the same
                **({"combinations": np.array(self.combinations, np.int64)}
                   if self.combinations else {})}

    @classmethod
    def from_arrays(cls, d: dict[str, np.ndarray], region: str | None = None) -> RegionModel:
        """Rebuild from to_arrays() output; TrainingError naming the region on any mismatch."""
        name = region or (str(d["region"]) if "region" in d else "?")
        where = f"region {name}: stored model"
        missing = [k for k in ("method", "pixel_index", "M", "basis", "signatures", "muscle",
                               "intensity", "take", "laplacian_ksize", "blur", "feather_width")
                   if k not in d]
        if missing:
            raise TrainingError(f"{where} lacks {', '.join(missing)}")
        method = str(d["method"])
        if method not in METHODS:
            raise TrainingError(f"{where} has unknown method {method!r}")
        model = cls(
            region=str(d["region"]) if "region" in d else name, method=method,
            pixel_index=_typed(d, "pixel_index", np.int64, 1, where),
            M=_typed(d, "M", np.float32, 2, where), basis=_typed(d, "basis", np.float32, 2, where),
            signatures=_typed(d, "signatures", np.float32, 2, where),
            muscle=_typed(d, "muscle", np.int16, 1, where),
            intensity=_typed(d, "intensity", np.float32, 1, where),
            take=_typed(d, "take", np.int16, 1, where),
            laplacian_ksize=int(_typed(d, "laplacian_ksize", np.int64, 0, where)),
            blur=float(_typed(d, "blur", np.float64, 0, where)),
            feather_width=float(_typed(d, "feather_width", np.float64, 0, where)),
            combinations=tuple(int(c) for c in _typed(d, "combinations", np.int64, 1, where))
            if "combinations" in d else ())
        model._check_shapes(where)
        return model

    def _check_shapes(self, where: str) -> None:
        n_pix, (k_m, pix_m), (pix_b, k_b) = self.n_pixels, self.M.shape, self.basis.shape
        n_train, k_s = self.signatures.shape
        k = n_pix if self.method == "pixels" else k_m
        if pix_m != n_pix or pix_b != n_pix or k_b != k_m:
            raise TrainingError(f"{where}: M {self.M.shape} / basis {self.basis.shape} do not fit "
                                f"{n_pix} pixels")
        if (self.method == "pixels") != (k_m == 0) or k_s != k:
            raise TrainingError(f"{where}: signatures have {k_s} components, the basis {k}")
        if not (len(self.muscle) == len(self.intensity) == len(self.take) == n_train) or n_train == 0:
            raise TrainingError(f"{where}: {n_train} signatures but {len(self.muscle)} muscles, "
                                f"{len(self.intensity)} intensities, {len(self.take)} takes")
        top = PSEUDO_BASE + len(self.combinations) - 1
        if self.muscle.min() < -1 or self.muscle.max() > top:
            raise TrainingError(f"{where}: muscle ids outside -1..{top}")
        if not all(is_pseudo(c) for c in self.combinations):
            raise TrainingError(f"{where}: combinations hold an id that is no pseudo-muscle")
        for name in ("M", "signatures", "intensity"):
            if not np.isfinite(getattr(self, name)).all():
                raise TrainingError(f"{where}: {name} holds non-finite values")
        if self.laplacian_ksize % 2 != 1 or not 0 <= self.blur <= 20 or not 0 <= self.feather_width <= 100:
            raise TrainingError(f"{where}: descriptor (Laplacian {self.laplacian_ksize}, blur "
                                f"{self.blur}, feather {self.feather_width}) is not a valid one")


def nearest_signatures_state(similarity: np.ndarray, muscle: np.ndarray, intensity: np.ndarray,
                             k: int = NEIGHBOURS,
                             pair_similarity: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CR states from the cosine similarities (n, n_sig) of n descriptors to unit training
    signatures labelled, per row, by `muscle` / `intensity` (n, n_sig); a muscle label below -1
    marks padding, whose similarity must be -inf. Returns (muscle, intensity, similarity of the
    nearest signature), one per row.

    The nearest signature picks the muscle (DESIGN §1). Among the k nearest, the CR is neutral
    when most of them are neutral. Why: the first frames of a positive segment look almost
    neutral, so a noisy neutral frame - or a neighbour's muscle spilling over the CR border,
    which calibration cannot show apart - often lands on one of them, while a majority of k
    rarely does. Measured on the real-face bench (CLI, ICA): neutral false positives 0.035 ->
    0.014, accuracy unchanged.

    Intensity: the inverse-squared-distance weighted mean over the k nearest of the winning
    muscle; with `pair_similarity(a, b)` (the cosine similarity of the signatures in columns a
    and b of each row), the position along the muscle's own path instead (path_intensity).
    The Analyzer and classify_batch use the weighted mean: since the training intensities are
    read from the face (face_intensities) they are no staircase any more, and the path reading
    measured 0.001-0.003 worse MAE on every real-face configuration.

    For one table of labels applied to many similarity matrices, NearestSignatures prepares it
    once (the same states)."""
    return NearestSignatures(muscle, intensity, k)(similarity, pair_similarity)


class NearestSignatures:
    """nearest_signatures_state for one table of signature labels `muscle` / `intensity` (rows,
    n_sig), made once and applied to one similarity matrix after another (the Analyzer's CRs,
    frame after frame): the flat labels, the row offsets and the scratch arrays of the k-th
    search are kept, because numpy's per-call cost dominates arrays this small (measured in
    live analysis: the allocations were ~10 % of the rule). Not for concurrent use (scratch)."""

    def __init__(self, muscle: np.ndarray, intensity: np.ndarray, k: int = NEIGHBOURS):
        if muscle.ndim != 2 or muscle.shape != intensity.shape:
            raise ValueError(f"muscle {muscle.shape} and intensity {intensity.shape} are no one table")
        self.muscle, self.intensity = muscle, intensity
        n_rows, n_signatures = muscle.shape
        self.k = min(k, n_signatures)
        self.flat_muscle, self.flat_intensity = muscle.ravel(), intensity.ravel()
        self.row_offset = np.arange(n_rows) * n_signatures
        self.k_row_start = np.arange(n_rows) * self.k  # the rows' starts with k neighbours each
        self._selected: np.ndarray | None = None      # np.partition's copy, partitioned in place
        self._near = np.empty(muscle.shape, bool)

    def __call__(self, similarity: np.ndarray,
                 pair_similarity: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(muscle, intensity, similarity of the nearest signature) of each row of `similarity`
        (the table's shape), as nearest_signatures_state."""
        winner, near_muscle, row_start, mean_intensity, best = self._vote(similarity, pair_similarity)
        n_neutral = np.add.reduceat(near_muscle == -1, row_start, dtype=np.int32)
        state_muscle = np.where(n_neutral > self.k // 2, -1, winner)
        return state_muscle, np.where(state_muscle >= 0, mean_intensity, 0.0), best

    def states(self, similarity: np.ndarray) -> tuple[list[int], list[float], np.ndarray]:
        """The muscles and intensities of __call__ as lists (what the Analyzer makes its
        RegionStates of), and the similarities of the nearest signatures. For a few rows the
        neutral vote is cheaper in Python than numpy's reduceat and where (measured in live
        analysis, 9 CRs: the rule 68 -> 55 us)."""
        winner, near_muscle, row_start, mean_intensity, best = self._vote(similarity)
        if row_start is self.k_row_start:
            n_neutral = [row.count(-1) for row in near_muscle.reshape(-1, self.k).tolist()]
        else:
            n_neutral = np.add.reduceat(near_muscle == -1, row_start, dtype=np.int32).tolist()
        half = self.k // 2
        muscles = [-1 if n > half else m for m, n in zip(winner.tolist(), n_neutral)]
        return muscles, [x if m >= 0 else 0.0 for m, x in zip(muscles, mean_intensity.tolist())], best

    def _vote(self, similarity: np.ndarray, pair_similarity=None):
        """Per row: the nearest signature's muscle, the muscles of the k nearest (flat, each
        row's from its row_start on), the winner's mean intensity and the nearest similarity."""
        if similarity.shape != self.muscle.shape:
            raise ValueError(f"similarity {similarity.shape} does not fit the labels {self.muscle.shape}")
        n_rows, n_signatures = similarity.shape
        k, flat_muscle = self.k, self.flat_muscle
        flat_similarity = similarity.ravel()
        nearest_column = similarity.argmax(axis=1)
        nearest = self.row_offset + nearest_column
        winner = flat_muscle[nearest]
        # The k nearest are those at least as similar as the k-th (partitioning the values is
        # several times faster than np.argpartition on short rows); the rest works on those few,
        # in flat indices, because numpy's per-call cost dominates arrays this small.
        if self._selected is None or self._selected.dtype != similarity.dtype:
            self._selected = np.empty(similarity.shape, similarity.dtype)
        selected = self._selected
        selected[...] = similarity
        selected.partition(n_signatures - k, axis=1)
        np.greater_equal(similarity, selected[:, n_signatures - k, None], out=self._near)
        near = self._near.ravel().nonzero()[0]
        near_muscle = flat_muscle[near]
        if len(near) == n_rows * k:
            # No row has a tie at its k-th (the usual case: every row has at least k, unless a
            # similarity is NaN and the states mean nothing), so the rows start every k and the
            # winner broadcasts instead of being gathered.
            row_start = self.k_row_start
            same_muscle = (near_muscle.reshape(n_rows, k) == winner[:, None]).ravel()
        else:
            row_start = np.searchsorted(near, self.row_offset)
            same_muscle = near_muscle == winner[near // n_signatures]
        # Weight 1/‖K − s‖² = 1/(2 − 2 K·s), up to a constant (measured the same as 1/‖K − s‖).
        weight = same_muscle / (1.0 + SIMILARITY_FLOOR - flat_similarity[near])
        mean_intensity = (np.add.reduceat(weight * self.flat_intensity[near], row_start)
                          / np.add.reduceat(weight, row_start))
        if pair_similarity is not None:
            mean_intensity = path_intensity(similarity, self.muscle, self.intensity, nearest_column,
                                            winner, mean_intensity, pair_similarity)
        return winner, near_muscle, row_start, mean_intensity, flat_similarity[nearest]


def path_intensity(similarity: np.ndarray, muscle: np.ndarray, intensity: np.ndarray,
                   nearest: np.ndarray, winner: np.ndarray, fallback: np.ndarray,
                   pair_similarity: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
    """Intensity read as a position along the winning muscle's path through signature space:
    K projected onto the chord from the nearest signature a to the nearest other signature b of
    the same muscle, t = (K − a)·(b − a)/‖b − a‖² clipped to [0, 1], intensity i_a + t (i_b − i_a).
    With unit vectors everything comes from similarities: (K − a)·(b − a) = K·b − K·a + 1 − a·b
    and ‖b − a‖² = 2 − 2 a·b. Why: where the label staircase is coarser than the face (few
    takes, fast rises) the nearest labels alone quantise the intensity. Rows without a second
    signature of the muscle keep `fallback`. A few numpy calls on the whole (n, n_sig) block."""
    rows = np.arange(len(similarity))
    own = np.where(muscle == winner[:, None], similarity, -np.inf)
    own[rows, nearest] = -np.inf
    second = own.argmax(axis=1)
    to_second = own[rows, second]
    a_b = pair_similarity(nearest, second)
    chord = np.maximum(2.0 - 2.0 * a_b, EPS)
    t = np.clip((to_second - similarity[rows, nearest] + 1.0 - a_b) / chord, 0.0, 1.0)
    i_a, i_b = intensity[rows, nearest], intensity[rows, second]
    return np.where(np.isfinite(to_second), i_a + t * (i_b - i_a), fallback)


def _typed(d: dict, key: str, dtype, ndim: int, where: str) -> np.ndarray:
    a = np.asarray(d[key])
    if a.dtype != dtype or a.ndim != ndim:
        raise TrainingError(f"{where}: {key} is {a.dtype} {a.ndim}-D, expected {np.dtype(dtype)} {ndim}-D")
    return a


# ---- fitting ---------------------------------------------------------------------------------
def choose_k(C: np.ndarray, variance_kept: float = VARIANCE_KEPT, k_max: int = K_MAX, *,
             gram: np.ndarray | None = None) -> int:
    """Basis size for C (n_pix x n_train): one component for the face common to every frame
    plus the principal components explaining `variance_kept` of how the frames differ from
    their mean (the common face dwarfs the expressions, so a plain variance criterion on C
    would keep only it).

    Past BASIS_FRAMES frames the criterion is read on that many (basis_sample). `gram`:
    whitening_gram of that sample, when the caller has it (train_region shares it with
    fit_basis)."""
    C = basis_sample(C)
    if gram is None:
        gram = whitening_gram(C)
    return _k_of(gram, C.mean(axis=0), C.shape[0], variance_kept, k_max)


def _k_of(gram: np.ndarray, frame_means: np.ndarray, n_pix: int, variance_kept: float = VARIANCE_KEPT,
          k_max: int = K_MAX) -> int:
    """choose_k from the sample's whitening Gram matrix and its frames' means over their pixels."""
    m = len(gram)
    # The Gram matrix of the variation about the mean frame, from that of the frames centred
    # over their pixels (their pixel sums are zero): H (G + p mu mu^T) H, H centring frames.
    mu = frame_means
    h = mu - mu.mean()
    variation = gram - gram.mean(axis=0, keepdims=True)
    variation -= variation.mean(axis=1, keepdims=True)
    variation += n_pix * np.outer(h, h)
    # Only the leading eigenvalues matter: k is capped at k_max, so at most k_max - 1 of them
    # are summed against the whole (the trace).
    leading = _leading_eigen(variation, max(k_max - 1, 1), vectors=False).clip(min=0)
    total = max(float(np.trace(variation)), EPS)
    k = 1 + int(np.searchsorted(np.cumsum(leading) / total, variance_kept) + 1)
    return max(1, min(k, k_max, m - 1 if m > 1 else 1))


def blas_threads() -> int:
    """The BLAS thread limit in force: the environment's (OMP_NUM_THREADS...), or a caller's
    threadpool_limits (the studio leaves a core for its GUI)."""
    from threadpoolctl import threadpool_info
    counts = [lib["num_threads"] for lib in threadpool_info() if lib.get("user_api") == "blas"]
    return max(counts, default=1)


def whitening_gram(C: np.ndarray, threads: int = 1) -> np.ndarray:
    """(n_train x n_train) Gram matrix of C's frames each centred over its pixels: what
    FastICA whitens with (and, corrected, what choose_k reads). `threads`: BLAS threads for
    the product, the one large one of a training (~6 GFLOP on a 4,000-pixel CR): unlike the
    small matrices around it, it gains from a second thread (0.158 → 0.081 s), and each entry
    is still summed by one thread in one order, so the matrix is the same."""
    return _gram_of_centred(C.T - C.T.mean(axis=1, keepdims=True), threads)


def _gram_of_centred(XT: np.ndarray, threads: int = 1) -> np.ndarray:
    from threadpoolctl import threadpool_limits   # here: analysis imports this module, never trains
    with threadpool_limits(limits=max(int(threads), 1), user_api="blas"):
        return XT @ XT.T


# Below this many frames the full eigendecomposition is cheap and ARPACK has no room.
ARPACK_MIN_FRAMES = 64


def _leading_eigen(gram: np.ndarray, k: int, vectors: bool = True):
    """The k largest eigenvalues (descending) of a symmetric matrix, and with `vectors` their
    eigenvectors as columns. Measured on 1,200 frames: ARPACK 12 ms, LAPACK's full eigh 0.68 s
    (and eigvalsh 0.17 s); the leading pairs agree to 1e-14."""
    n = len(gram)
    k = min(k, n)
    if n < ARPACK_MIN_FRAMES or k >= n - 1:
        if not vectors:
            return np.linalg.eigvalsh(gram)[::-1][:k]
        d, u = np.linalg.eigh(gram)
        return d[::-1][:k], u[:, ::-1][:, :k]
    from scipy.sparse.linalg import eigsh
    # A fixed start vector: the same data gives the same basis on every run.
    d, u = eigsh(gram, k=k, which="LA", v0=np.ones(n), tol=0, return_eigenvectors=True)
    order = np.argsort(d)[::-1]
    return (d[order], u[:, order]) if vectors else d[order]


def _ica_basis(C: np.ndarray, k: int | None, seed: int, threads: int) -> tuple[np.ndarray, int]:
    """(fit_basis(C, "ica", k), k) with k = choose_k(C) when None, on the one float64 copy of
    the sample C (at most BASIS_FRAMES frames), which this consumes: its frames are centred in
    place (C is the transpose of rows gathered from X, so C.T is C-contiguous: the very XT that
    whitening_gram and _fast_ica compute, bit for bit) instead of a copy each (~40 MB at 4,000
    pixels)."""
    frame_means = C.mean(axis=0)      # choose_k's, of the frames before centring
    XT = np.ascontiguousarray(C.T)    # C itself when, as gathered, its transpose is contiguous
    XT -= XT.mean(axis=1, keepdims=True)
    gram = _gram_of_centred(XT, threads)
    k = k or _k_of(gram, frame_means, XT.shape[1])
    return _ica_of_centred(XT, k, seed, gram), k


def basis_sample(C: np.ndarray, most: int = BASIS_FRAMES) -> np.ndarray:
    """C (n_pix x n_train) itself, or `most` of its frames evenly spaced when it has more."""
    if C.shape[1] <= most:
        return C
    return C[:, np.linspace(0, C.shape[1] - 1, most).round().astype(np.int64)]


def fit_basis(C: np.ndarray, method: str, k: int, seed: int = 0, *,
              gram: np.ndarray | None = None) -> np.ndarray:
    """Basis images S (n_pix x k) of the data matrix C (n_pix x n_train), fitted on at most
    BASIS_FRAMES of its frames (basis_sample). `gram`: whitening_gram of that sample."""
    C = basis_sample(C)
    if method == "pca":
        u, _, _ = np.linalg.svd(C - C.mean(axis=0, keepdims=True), full_matrices=False)
        return u[:, :k]
    return _fast_ica(C, k, seed, whitening_gram(C) if gram is None else gram)


def _fast_ica(C: np.ndarray, k: int, seed: int, gram: np.ndarray) -> np.ndarray:
    """FastICA(n_components=k, whiten="unit-variance", whiten_solver="eigh") of C (pixels as
    samples, frames as features), with its whitening done here on only the k leading
    eigenpairs (scikit-learn decomposes the whole Gram matrix: the cube of the frames) and the
    same rotation (its parallel FastICA on the whitened data, the same seeded start)."""
    return _ica_of_centred(C.T - C.T.mean(axis=1, keepdims=True), k, seed, gram)


def _ica_of_centred(XT: np.ndarray, k: int, seed: int, gram: np.ndarray) -> np.ndarray:
    """_fast_ica from the sample's frames centred over their pixels, XT (n_train x n_pix)."""
    n_frames, n_pix = XT.shape
    k = min(k, n_pix, n_frames)
    d, u = _leading_eigen(gram, k)
    d = np.sqrt(np.maximum(d, np.finfo(d.dtype).eps * 10))
    u *= np.sign(u[0])                        # scikit-learn's sign convention
    K = (u / d).T                             # (k, n_frames) whitening
    X1 = (K @ XT) * np.sqrt(n_pix)
    w_init = np.random.RandomState(seed).normal(size=(k, k))
    # A not-quite-converged unmixing still spans the same whitened subspace; the signatures
    # are computed through the very M used for classification, so they agree.
    W = ica_rotation(X1, w_init, ICA_MAX_ITER, tol=1e-3)
    S = (W @ (K @ XT)).T
    return S / np.std(S, axis=0, keepdims=True)


def ica_rotation(X1: np.ndarray, w_init: np.ndarray, max_iter: int, tol: float) -> np.ndarray:
    """The unmixing W of whitened data X1 (k x n) by parallel FastICA with the logcosh
    contrast (alpha 1): scikit-learn's `FastICA(whiten=False, w_init=...)`, written out with
    its operations in its order (sklearn.decomposition._fastica: _ica_par, _logcosh,
    _sym_decorrelation; BSD licence), so W is the same to the bit (test). Why: importing
    scikit-learn costs ~1 s and ~50 MB of a training, for these few lines."""
    W = _sym_decorrelation(w_init)
    p_ = float(X1.shape[1])
    for _ in range(max_iter):
        gwtx = np.tanh(np.dot(W, X1))
        g_wtx = np.empty(gwtx.shape[0], dtype=gwtx.dtype)
        for i, gwtx_i in enumerate(gwtx):
            g_wtx[i] = (1 - gwtx_i ** 2).mean()
        W1 = _sym_decorrelation(np.dot(gwtx, X1.T) / p_ - g_wtx[:, np.newaxis] * W)
        lim = max(abs(abs(np.einsum("ij,ij->i", W1, W)) - 1))
        W = W1
        if lim < tol:
            break
    return W


def _sym_decorrelation(W: np.ndarray) -> np.ndarray:
    """(W Wᵀ)^(-1/2) W, as scikit-learn computes it."""
    from scipy import linalg

    s, u = linalg.eigh(np.dot(W, W.T))
    s = np.clip(s, a_min=np.finfo(W.dtype).tiny, a_max=None)
    return np.linalg.multi_dot([u * (1.0 / np.sqrt(s)), u.T, W])


APEX_LABEL = 0.999      # a training label at least this high is the muscle's apex state
# A labelled muscle frame whose face sits this close to neutral is a neutral sample. Measured
# (real-face bench, ICA, before FACE_REACH): 0.05 / 0.07 / 0.1: neutral false positives base
# 0.027/0.018/0.006, mirror 0.023/0.022/0.007; frames of true intensity <= 0.25 recognised
# 0.77/0.73/0.57; the synthetic held-out accuracy over every active frame 0.941/0.915/0.877.
FACE_NEUTRAL = 0.07
# The face moves a label by at most this much: a muscle whose path through descriptor space
# bends (the synthetic blink first moves across the chord, its chord position stays 0 up to
# intensity 0.4) would otherwise lose its faint half to neutral. A technician's label is rarely
# further off than this (3 frames of a 12-frame rise).
FACE_REACH = 0.25
FACE_GAMMAS = np.linspace(0.5, 2.5, 81)  # exponents tried to straighten the chord (face_intensities)


def face_intensities(X: np.ndarray, muscle: np.ndarray, intensity: np.ndarray, take: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Training labels re-read from the face: (muscle int16, intensity float32). The rows of a
    take must be in time order (as training_frames gives them).

    The label staircase interpolates linearly in *time* between the states that bracket a
    segment (0 -> 1.0 -> 0), but a real rise eases in and out and a technician's segment edges
    sit a few frames off the true onset, apex and offset. The bracketing states themselves are
    sure: neutral, and the apex held at 1.0. So each muscle frame is placed between them in
    descriptor space: its chord position c = (x - n)·(a - n) / ‖a - n‖² clipped to [0, 1], with n
    the mean neutral vector and a the mean apex (label 1.0) vector of the frame's own take (of
    all the muscle's takes when the take has none). The chord saturates (a wrinkle moved by a few
    pixels stops looking more different), while the path's arc length grows with the motion; so
    the intensity is c^γ, one γ per muscle fitted to the arc-length fractions of its rises and
    falls (neutral -> frames in time order -> apex), kept within FACE_REACH of the label. A
    labelled frame whose face is still at neutral (below FACE_NEUTRAL: marked before the onset
    or after the offset) becomes a neutral sample. Measured (before FACE_REACH), training-label
    error against the truth (photographed face, technician-style
    labels: eased curves, edges up to 3 frames off): time-linear labels 0.100, chord 0.029,
    c^γ 0.030; with labels exactly linear in time (the generators' own rule): 0.000, 0.031, 0.028
    (synthetic actor 0.000, 0.037, 0.028)."""
    muscle = np.asarray(muscle, np.int16).copy()
    intensity = np.asarray(intensity, np.float32).copy()
    neutral = muscle < 0
    if not neutral.any():
        return muscle, intensity
    n = _mean_of_rows(X, np.flatnonzero(neutral))
    for m in np.unique(muscle[~neutral]):
        own = muscle == m
        apex_of_muscle = own & (intensity >= APEX_LABEL)
        if not apex_of_muscle.any():
            continue
        chord = np.zeros(len(X))
        arc = np.full(len(X), np.nan)
        for t in np.unique(take[own]):
            rows = np.flatnonzero(own & (take == t))
            apex = intensity[rows] >= APEX_LABEL
            a = _mean_of_rows(X, rows[apex] if apex.any() else np.flatnonzero(apex_of_muscle))
            direction = a - n
            scale = float(direction @ direction)
            if scale <= EPS:
                chord[rows] = intensity[rows]
                continue
            chord[rows] = np.clip((X[rows].astype(np.float64) - n) @ direction / scale, 0.0, 1.0)
            if apex.any():
                first, last = np.flatnonzero(apex)[[0, -1]]
                arc[rows[:first]] = _arc_fractions(X, rows[:first], n, a)
                arc[rows[last + 1:][::-1]] = _arc_fractions(X, rows[last + 1:][::-1], n, a)
        fit = own & np.isfinite(arc) & (chord >= FACE_NEUTRAL)
        gamma = 1.0
        if fit.sum() >= 3:
            misfit = ((chord[fit][None, :] ** FACE_GAMMAS[:, None] - arc[fit][None, :]) ** 2).sum(axis=1)
            gamma = float(FACE_GAMMAS[int(misfit.argmin())])
        face = chord[own] ** gamma
        intensity[own] = np.clip(face, intensity[own] - FACE_REACH, intensity[own] + FACE_REACH)
        still = own & (intensity < FACE_NEUTRAL)
        muscle[still], intensity[still] = -1, 0.0
    return muscle, intensity


def _mean_of_rows(X: np.ndarray, rows: np.ndarray, block: int = 256) -> np.ndarray:
    """X[rows].astype(float64).mean(axis=0) to the bit (numpy sums down axis 0 row after row,
    and so does this), a block of rows at a time: the copy of every neutral row of a large CR
    was the training's largest temporary (~70 MB at 9,000 frames)."""
    total = np.zeros(X.shape[1])
    for start in range(0, len(rows), block):
        for row in X[rows[start:start + block]].astype(np.float64):
            total += row
    return total / len(rows)


def _arc_fractions(X: np.ndarray, rows: np.ndarray, neutral: np.ndarray, apex: np.ndarray) -> np.ndarray:
    """Arc length from neutral to each of `rows` along neutral -> rows -> apex, as a fraction
    of the whole path."""
    if len(rows) == 0:
        return np.zeros(0)
    path = np.vstack([neutral, X[rows].astype(np.float64), apex])
    length = np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))
    return length[:-1] / max(length[-1], EPS)


def train_region(region: Region | str, X: np.ndarray, muscle: np.ndarray, intensity: np.ndarray,
                 take: np.ndarray, method: str = "ica", seed: int = 0,
                 pixel_index: np.ndarray | None = None, k: int | None = None,
                 frame_size: tuple[int, int] = (320, 240), laplacian_ksize: int = 3,
                 blur: float = DESCRIPTOR_BLUR, feather_width: float = FEATHER_WIDTH,
                 from_face: bool = True, combinations: tuple[int, ...] | None = None) -> RegionModel:
    """Train one CR from X (n_train, n_pix): rows are the training frames' pixel vectors.

    With `from_face` the labels are first re-read from the face (face_intensities): the
    model's intensities are the frames' positions between neutral and apex.
    Without `pixel_index`, a Region's own pixel_index(frame_size) is used. `k` overrides the
    variance criterion (ignored for "pixels"). `laplacian_ksize`, `blur` and `feather_width`
    record the descriptor X was computed with. `combinations` (default: a Region's own) are
    the pseudo-muscles of the labels PSEUDO_BASE + j.
    """
    if combinations is None:
        combinations = region.combinations if isinstance(region, Region) else ()
    name = region.name if isinstance(region, Region) else str(region)
    if method not in METHODS:
        raise TrainingError(f"region {name}: unknown training method {method!r} "
                            f"(use {', '.join(METHODS)})")
    X = np.asarray(X, np.float32)
    muscle = np.asarray(muscle, np.int16)
    if X.ndim != 2 or len(X) != len(muscle) or len(X) != len(intensity) or len(X) != len(take):
        raise TrainingError(f"region {name}: {X.shape} training matrix does not match "
                            f"{len(muscle)} labels")
    if not (muscle >= 0).any():
        raise TrainingError(f"region {name}: no positive frames to train on (label a positive "
                            f"segment of one of its gestures)")
    if from_face:
        muscle, intensity = face_intensities(X, muscle, intensity, take)
    if pixel_index is None:
        if not isinstance(region, Region):
            raise TrainingError(f"region {name}: pixel_index is required")
        pixel_index = region.pixel_index(frame_size)
    pixel_index = np.asarray(pixel_index, np.int64)
    if X.shape[1] != pixel_index.size:
        raise TrainingError(f"region {name}: training vectors have {X.shape[1]} pixels, "
                            f"the region {pixel_index.size}")
    n_pix = X.shape[1]
    if method == "pixels":
        M = np.zeros((0, n_pix), np.float32)
        basis = np.zeros((n_pix, 0), np.float32)
        coeffs = X.astype(np.float64)
    else:
        # The matrices are small (a few thousand pixels x a few hundred frames): BLAS threads
        # cost more than they give (measured: the SVD of choose_k took 0.6 s threaded, 5 ms not),
        # except in the Gram product, which keeps the limit in force.
        from threadpoolctl import threadpool_limits
        gram_threads = blas_threads()
        with threadpool_limits(limits=1):
            # Only the sample the basis is fitted on is held in float64 (rows of X gathered:
            # columns of a float64 copy of all of it cost 0.1 s and 150 MB on a 9,000-frame CR).
            C = basis_sample(X.T).astype(np.float64)
            if method == "ica":
                S, k = _ica_basis(C, k, seed, gram_threads)
            else:
                gram = whitening_gram(C, gram_threads) if not k else None
                k = k or choose_k(C, gram=gram)
                S = fit_basis(C, method, k, seed, gram=gram)
            del C
            M_full = np.linalg.pinv(S)
        M, basis = M_full.astype(np.float32), S.astype(np.float32)
        coeffs = np.concatenate([(M_full @ X[start:start + COEFFICIENT_ROWS].T.astype(np.float64)).T
                                 for start in range(0, len(X), COEFFICIENT_ROWS)])
    signatures = coeffs / np.maximum(np.linalg.norm(coeffs, axis=1, keepdims=True), EPS)
    return RegionModel(name, method, pixel_index, M, basis, signatures.astype(np.float32),
                       muscle, np.asarray(intensity, np.float32), np.asarray(take, np.int16),
                       int(laplacian_ksize), float(blur), float(feather_width),
                       tuple(int(c) for c in combinations))


# ---- the per-frame descriptor shared with analysis -------------------------------------------
class Descriptor:
    """Pose + Laplacian normalisation of the box holding every CR (plus the blur's margin),
    then a Gaussian blur; `box_index` addresses the box in each CR's raster order and
    `pixel_weights` gives the feather weights the gathered pixels are multiplied by."""

    def __init__(self, reference_leds, template: Template, laplacian_ksize: int = 3,
                 blur: float = DESCRIPTOR_BLUR, feather_width: float = FEATHER_WIDTH):
        self.laplacian_ksize, self.blur = int(laplacian_ksize), float(blur)
        self.feather_width = float(feather_width)
        self.template = template
        w, h = template.frame_size
        # A 3-sigma kernel (OpenCV's default for float images is 4 sigma: a third more work).
        self.blur_ksize = 2 * int(np.ceil(3 * self.blur)) + 1
        margin = self.blur_ksize // 2 + 1
        x0, y0, x1, y1 = template.union_bbox()
        self.box = (max(x0 - margin, 0), max(y0 - margin, 0), min(x1 + margin, w), min(y1 + margin, h))
        self.normaliser = PoseNormaliser(reference_leds, template.frame_size, self.laplacian_ksize,
                                         roi=self.box)
        self._frame_width = w

    def box_index(self, pixel_index: np.ndarray) -> np.ndarray:
        """Flat frame indices -> flat indices into the (blurred) box."""
        x0, y0, x1, _ = self.box
        rows, cols = np.divmod(np.asarray(pixel_index, np.int64), self._frame_width)
        return (rows - y0) * (x1 - x0) + (cols - x0)

    def pixel_weights(self, region: Region) -> np.ndarray:
        """float32 feather weight of each of the region's pixels (pixel_index order)."""
        size = self.template.frame_size
        if self.feather_width <= 0:
            return np.ones(region.pixel_index(size).size, np.float32)
        return region.feather(size, self.feather_width).ravel()[region.pixel_index(size)]

    def compute(self, img: np.ndarray, leds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(normalised frame (h, w) float32 for display, blurred box (bh, bw) float32)."""
        normalised = self.normaliser.normalise(img, leds)
        x0, y0, x1, y1 = self.box
        return normalised, self._blurred(normalised[y0:y1, x0:x1])

    def blurred_box(self, img: np.ndarray, leds: np.ndarray) -> np.ndarray:
        """compute()'s blurred box alone, without the whole frame around it (training needs
        no display: 245 → 225 us a frame)."""
        normaliser = self.normaliser
        return self._blurred(normaliser.laplacian(normaliser.warp_box(img, leds))[normaliser.roi_in_box])

    def _blurred(self, box: np.ndarray) -> np.ndarray:
        if self.blur > 0:
            return cv2.GaussianBlur(box, (self.blur_ksize, self.blur_ksize), self.blur,
                                    borderType=cv2.BORDER_REPLICATE)
        return box


# ---- training data from a video --------------------------------------------------------------
@dataclass
class TrainingData:
    region: str
    frames: np.ndarray     # int64 (n,) video frame of each row
    X: np.ndarray          # float32 (n, n_pix)
    muscle: np.ndarray     # int16
    intensity: np.ndarray  # float32
    take: np.ndarray       # int16
    pixel_index: np.ndarray
    lost: int = 0          # training frames dropped because their LEDs were not found
    laplacian_ksize: int = 3
    blur: float = DESCRIPTOR_BLUR
    feather_width: float = FEATHER_WIDTH
    combinations: tuple[int, ...] = ()  # the region's pseudo-muscles (labels PSEUDO_BASE + j)


def collect_training_data(source, template: Template, labels: Labels, normaliser,
                          regions: Iterable[str] | None = None, *, led_params=None,
                          phases: tuple[str, ...] = PHASES, blur: float = DESCRIPTOR_BLUR,
                          feather_width: float = FEATHER_WIDTH, led_seeds=None, registrar=None,
                          progress: Progress = None, cancel: Cancel = None) -> dict[str, TrainingData]:
    """Register the calibration video once (sequentially, so the tracker can predict), compute
    the descriptor of only the frames some CR needs, gather each CR's vectors.

    `registrar` (model.registration, e.g. `registrar_for(project)`) defaults to LED tracking
    with `led_params` and the technician's `led_seeds` (frame -> four clicks).

    `normaliser` supplies the reference LEDs and the Laplacian size; the descriptor box is
    always the union of the CR boxes (+ blur margin), exactly as in analysis.
    """
    descriptor = Descriptor(normaliser.reference_leds, template, normaliser.laplacian_ksize, blur,
                            feather_width)
    selected = _select_regions(template, regions)
    n_frames = len(source)
    plan = {}
    for r in selected:
        frames, muscle, intensity, take = training_frames(labels, r, template, n_frames=n_frames,
                                                          phases=phases)
        index = r.pixel_index(template.frame_size)
        plan[r.name] = (frames, muscle, intensity, take, index, descriptor.box_index(index),
                        descriptor.pixel_weights(r))
    rows_of_frame: dict[int, list[tuple[str, int]]] = {}
    for name, (frames, *_rest) in plan.items():
        for row, f in enumerate(frames.tolist()):
            rows_of_frame.setdefault(f, []).append((name, row))
    X = {name: np.zeros((len(p[0]), p[4].size), np.float32) for name, p in plan.items()}
    found = {name: np.zeros(len(p[0]), bool) for name, p in plan.items()}
    # `registrar` (model.registration) decides how frames are registered; else the LEDs.
    registrar = registrar or LedRegistrar(led_params or LedParams(), led_seeds)
    last = max(rows_of_frame, default=-1)
    for i, img in enumerate(_frames_of(source, last + 1)):
        if cancel is not None and cancel():
            raise CancelledError("training cancelled")
        result = registrar.update(img, i)
        needed = rows_of_frame.get(i)
        if needed and result.points is not None:
            box = descriptor.blurred_box(img, result.points).ravel()
            for name, row in needed:
                # Gathered and weighted in the CR's row itself (no temporaries: the same values).
                vector = X[name][row]
                np.take(box, plan[name][5], out=vector)
                np.multiply(vector, plan[name][6], out=vector)
                found[name][row] = True
        if progress is not None and i % 50 == 0:
            progress(0.5 * i / max(last, 1), f"tracking frame {i}/{last + 1}")
    data = {}
    for name, (frames, muscle, intensity, take, index, *_) in plan.items():
        ok = found[name]
        # Each CR's rows are kept as collected when none was lost (no copy), else compacted
        # and the collection's array dropped at once: the vectors are held once, not twice.
        vectors = X.pop(name)
        vectors = vectors if ok.all() else vectors[ok]
        data[name] = TrainingData(name, frames[ok], vectors, muscle[ok], intensity[ok],
                                  take[ok], index, lost=int((~ok).sum()),
                                  laplacian_ksize=descriptor.laplacian_ksize, blur=descriptor.blur,
                                  feather_width=descriptor.feather_width,
                                  combinations=template.region(name).combinations)
    return data


def _frames_of(source, count: int) -> Iterable[np.ndarray]:
    """The first `count` frames, sequentially, of an (N, H, W) array or a FrameSource."""
    if isinstance(source, np.ndarray):
        return iter(source[:count])
    return (img for i, img in zip(range(count), source))


def _select_regions(template: Template, regions: Iterable[str] | None) -> list[Region]:
    if regions is None:
        return list(template.regions)
    names = list(regions)
    for n in names:
        template.region(n)  # RegionError for an unknown name
    return [r for r in template.regions if r.name in names]


def train_all(source, template: Template, labels: Labels, normaliser, method: str = "ica",
              regions: Iterable[str] | None = None, *, led_params=None,
              phases: tuple[str, ...] = PHASES,
              blur: float = DESCRIPTOR_BLUR, seed: int = 0, led_seeds=None, registrar=None,
              progress: Progress = None, cancel: Cancel = None) -> dict[str, RegionModel]:
    """Train every (or the selected) CR; LED tracking is done once and shared by all CRs.
    `led_seeds` maps frame -> four clicked LED positions (the Capture page's manual seeds)."""
    data = collect_training_data(source, template, labels, normaliser, regions,
                                 led_params=led_params, phases=phases, blur=blur,
                                 led_seeds=led_seeds, registrar=registrar, progress=progress,
                                 cancel=cancel)
    models = {}
    for j, (name, d) in enumerate(data.items()):
        if cancel is not None and cancel():
            raise CancelledError("training cancelled")
        if progress is not None:
            progress(0.5 + 0.5 * j / len(data), f"training {name}")
        if not (d.muscle >= 0).any():
            lost = f" ({d.lost} training frames lost their LEDs)" if d.lost else ""
            raise TrainingError(f"region {name}: no positive frames to train on{lost}; label a "
                                f"positive segment of one of its gestures")
        models[name] = train_region(name, d.X, d.muscle, d.intensity, d.take, method, seed,
                                    pixel_index=d.pixel_index, laplacian_ksize=d.laplacian_ksize,
                                    blur=d.blur, feather_width=d.feather_width,
                                    combinations=d.combinations)
    if progress is not None:
        progress(1.0, "trained")
    return models


# ---- cross-validation ------------------------------------------------------------------------
def cross_validate(data: TrainingData, method: str = "ica", seed: int = 0, *,
                   cancel: Cancel = None) -> dict:
    """Leave one take out: train on the other takes, classify the held-out take's frames.

    Returns {"accuracy": state accuracy over all held-out frames, "intensity_mae": mean
    |predicted − true| intensity over held-out muscle frames (a wrong muscle counts as 0),
    "states": ["neutral", muscle names...], "confusion": rows = true state, columns = predicted,
    "n_folds": number of takes}.
    """
    muscles = sorted({int(m) for m in data.muscle if m >= 0})
    states = [-1] + muscles
    position = {s: i for i, s in enumerate(states)}
    confusion = np.zeros((len(states), len(states)), np.int64)
    errors: list[np.ndarray] = []
    folds = np.unique(data.take)
    for t in folds:
        if cancel is not None and cancel():
            raise CancelledError("cross-validation cancelled")
        test = data.take == t
        train = ~test
        if not test.any() or not (data.muscle[train] >= 0).any():
            continue
        model = train_region(data.region, data.X[train], data.muscle[train], data.intensity[train],
                             data.take[train], method, seed, pixel_index=data.pixel_index,
                             laplacian_ksize=data.laplacian_ksize, blur=data.blur,
                             feather_width=data.feather_width, combinations=data.combinations)
        predicted, intensity, _ = model.classify_batch(data.X[test])
        truth = data.muscle[test]
        np.add.at(confusion, ([position[int(m)] for m in truth],
                              [position.get(int(m), 0) for m in predicted]), 1)
        active = truth >= 0
        got = np.where(predicted == truth, intensity, 0.0)
        errors.append(np.abs(got[active] - data.intensity[test][active]))
    total = confusion.sum()
    all_errors = np.concatenate(errors) if errors else np.zeros(0)
    return {"accuracy": float(np.trace(confusion) / total) if total else float("nan"),
            "intensity_mae": float(all_errors.mean()) if all_errors.size else float("nan"),
            "states": ["neutral" if s < 0 else muscle_name(
                s if s < PSEUDO_BASE else data.combinations[s - PSEUDO_BASE]) for s in states],
            "confusion": confusion.tolist(), "n_folds": int(len(folds))}


def validation_report(data: TrainingData, method: str = "ica", *, cancel: Cancel = None) -> dict:
    """cross_validate() of one CR with what was trained on, as strict JSON (the Train page and
    `coart train --validate` keep it in the project)."""
    report = cross_validate(data, method, cancel=cancel)
    report.update(method=method, n_train=int(len(data.X)), lost=int(data.lost))
    return json_safe(report)
