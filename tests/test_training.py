"""RegionModel training and classification on synthetic pixel vectors (no video needed)."""
import numpy as np
import pytest

from model.errors import TrainingError
from model.fileio import load_npz, npz_bytes
from model.training import RegionModel, TrainingData, cross_validate, train_region

N_PIX = 500
MUSCLES = (9, 11, 13)


def make_frames(rng, takes=4, ramp=12, neutral=40, gain=(1.0, 1.0), noise=0.05):
    """A neutral texture plus, per muscle, a distinct pattern scaled by a linear ramp."""
    base_rng = np.random.default_rng(1234)  # the "face" is the same in every call
    neutral_vec = base_rng.normal(size=N_PIX)
    patterns = {m: base_rng.normal(size=N_PIX) * 1.5 for m in MUSCLES}
    X, muscle, intensity, take = [], [], [], []
    for t in range(takes):
        for m in MUSCLES:
            for j in range(1, ramp + 1):
                X.append(neutral_vec + j / ramp * patterns[m])
                muscle.append(m), intensity.append(j / ramp), take.append(t * len(MUSCLES) + MUSCLES.index(m))
    for i in range(neutral):
        X.append(neutral_vec.copy())
        muscle.append(-1), intensity.append(0.0), take.append(i % (takes * len(MUSCLES)))
    X = np.array(X)
    X *= rng.uniform(*gain, size=(len(X), 1))           # lighting gain: K = c/|c| must cancel it
    X += rng.normal(scale=noise, size=X.shape)
    return (X.astype(np.float32), np.array(muscle, np.int16), np.array(intensity, np.float32),
            np.array(take, np.int16))


@pytest.mark.parametrize("method", ["ica", "pca", "pixels"])
def test_trained_model_classifies_unseen_frames(method):
    rng = np.random.default_rng(0)
    X, muscle, intensity, take = make_frames(rng)
    model = train_region("CR5", X, muscle, intensity, take, method, pixel_index=np.arange(N_PIX))
    assert model.signatures.shape[0] == len(X)
    assert np.allclose(np.linalg.norm(model.signatures, axis=1), 1, atol=1e-5)
    Xt, mt, it, _ = make_frames(np.random.default_rng(1), takes=1, gain=(0.5, 2.0))
    predicted, pred_intensity, distance = model.classify_batch(Xt)
    clear = (it > 0.25) | (mt < 0)                     # the first ramp frames are nearly neutral
    assert np.mean(predicted[clear] == mt[clear]) >= 0.97
    active = (mt >= 0) & (predicted == mt)
    assert np.mean(np.abs(pred_intensity[active] - it[active])) <= 0.1
    m, i, d = model.classify(Xt[5])
    assert (m, i) == (predicted[5], pred_intensity[5]) and d == pytest.approx(distance[5], abs=1e-4)


def test_ica_projection_is_the_pseudo_inverse_of_the_basis():
    X, muscle, intensity, take = make_frames(np.random.default_rng(0))
    model = train_region("CR5", X, muscle, intensity, take, "ica", pixel_index=np.arange(N_PIX))
    k = model.M.shape[0]
    assert 2 <= k <= 40 and model.basis.shape == (N_PIX, k)
    assert np.allclose(model.M @ model.basis, np.eye(k), atol=1e-3)
    # Signatures are classified the way frames are: a training frame is its own nearest signature.
    _, _, distance = model.classify_batch(X[:30])
    assert distance.max() < 1e-3


def test_arrays_round_trip_through_npz_and_validate():
    X, muscle, intensity, take = make_frames(np.random.default_rng(0))
    for method in ("ica", "pixels"):
        model = train_region("CR5", X, muscle, intensity, take, method, pixel_index=np.arange(N_PIX))
        again = RegionModel.from_arrays(load_npz(npz_bytes(model.to_arrays())))
        assert again.region == "CR5" and again.method == method
        assert np.array_equal(again.classify_batch(X)[0], model.classify_batch(X)[0])
    arrays = model.to_arrays()
    with pytest.raises(TrainingError, match="region CR5: stored model: muscle is int64"):
        RegionModel.from_arrays({**arrays, "muscle": arrays["muscle"].astype(np.int64)})
    with pytest.raises(TrainingError, match="region CR5: stored model: .* signatures but"):
        RegionModel.from_arrays({**arrays, "take": arrays["take"][:-1]})
    with pytest.raises(TrainingError, match="region CR5: stored model lacks M"):
        RegionModel.from_arrays({k: v for k, v in arrays.items() if k != "M"})


def test_a_region_without_positive_frames_is_refused():
    X = np.ones((5, N_PIX), np.float32)
    with pytest.raises(TrainingError, match="region CR8: no positive frames"):
        train_region("CR8", X, np.full(5, -1), np.zeros(5), np.zeros(5), pixel_index=np.arange(N_PIX))
    with pytest.raises(TrainingError, match="region CR8: unknown training method 'lda'"):
        train_region("CR8", X, np.full(5, 9), np.ones(5), np.zeros(5), "lda", pixel_index=np.arange(N_PIX))


def test_leave_one_take_out_report():
    X, muscle, intensity, take = make_frames(np.random.default_rng(0))
    data = TrainingData("CR5", np.arange(len(X)), X, muscle, intensity, take, np.arange(N_PIX))
    report = cross_validate(data, "pca")
    assert report["states"] == ["neutral", "zygomatic_left", "risorius_left", "triangularis_left"]
    confusion = np.array(report["confusion"])
    assert confusion.sum() == len(X) and report["n_folds"] == 12
    assert report["accuracy"] >= 0.9 and report["intensity_mae"] <= 0.1


def test_a_hand_seeded_frame_restarts_tracking_from_the_clicks():
    # training registers through model.registration's LedRegistrar, which honours the seeds
    from model.registration import LedRegistrar
    from model.synth import SyntheticActor
    actor = SyntheticActor(seed=0)
    img = actor.render(np.zeros(16, np.float32))
    clicks = actor.led_positions() + np.array([2.5, -2.0])   # a few pixels off, as clicks are
    result = LedRegistrar(seeds={0: clicks}).update(img, 0)
    assert result.status == "seeded"
    assert np.abs(result.points - actor.led_positions()).max() < 0.6
    nowhere = np.array([[5.0, 5.0], [15.0, 5.0], [5.0, 15.0], [15.0, 15.0]])
    assert LedRegistrar(seeds={0: nowhere}).update(img, 0).status == "lost"


def test_face_intensities_follow_the_face_not_the_labelled_timing():
    """An eased rise and fall labelled by a technician: edges two frames off the true ones,
    intensities linear in time. Re-read from the face they follow the true curve, and the
    frames marked before the true onset (the face still neutral) become neutral samples."""
    from model.training import face_intensities
    rng = np.random.default_rng(3)
    neutral_vec, pattern = rng.normal(size=N_PIX), rng.normal(size=N_PIX)
    u = np.arange(1, 11) / 10
    truth = np.concatenate([np.zeros(2), u * u * (3 - 2 * u), np.ones(5), (1 - u) ** 1.5])
    labelled = np.concatenate([np.arange(1, 11) / 10, np.ones(5), (10 - np.arange(1, 13) + 1) / 13])
    X = np.vstack([neutral_vec + s * pattern for s in truth] + [neutral_vec] * 20)
    X += rng.normal(scale=0.02, size=X.shape)
    muscle = np.r_[np.full(27, 9), np.full(20, -1)].astype(np.int16)
    intensity = np.r_[labelled[:27], np.zeros(20)].astype(np.float32)
    take = np.zeros(47, np.int16)
    face_muscle, face_intensity = face_intensities(X, muscle, intensity, take)
    own = face_muscle == 9
    assert np.abs(intensity[:27] - truth[:27]).mean() > 0.1          # the labels are off...
    assert np.abs(face_intensity[own] - truth[:27][own[:27]]).mean() < 0.03   # ... the face is not
    assert face_muscle[:2].tolist() == [-1, -1] and face_intensity[:2].tolist() == [0, 0]
    assert (face_muscle[27:] == -1).all()


def test_path_intensity_reads_the_position_between_the_two_nearest_samples():
    """Signatures of one muscle along a quarter circle at intensities 0.2 and 0.6; a descriptor
    a quarter of the way from the first to the second (then normalised) reads about 0.3, not
    the nearest label 0.2."""
    from model.training import nearest_signatures_state
    angles = np.array([0.0, 0.4, 1.2, 1.5])
    signatures = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    muscle = np.array([[-1, 9, 9, 11]], np.int16)
    intensity = np.array([[0.0, 0.2, 0.6, 1.0]], np.float32)
    point = signatures[1] + 0.25 * (signatures[2] - signatures[1])
    descriptor = point / np.linalg.norm(point)
    similarity = (signatures @ descriptor)[None, :]
    pairs = lambda a, b: np.einsum("ij,ij->i", signatures[a], signatures[b])
    state_muscle, state_intensity, _ = nearest_signatures_state(similarity, muscle, intensity, k=3,
                                                                pair_similarity=pairs)
    assert state_muscle.tolist() == [9] and state_intensity[0] == pytest.approx(0.3, abs=0.01)
    _, weighted, _ = nearest_signatures_state(similarity, muscle, intensity, k=3)
    assert 0.2 < weighted[0] < 0.6


def test_a_long_calibration_fits_its_basis_on_a_spread_sample_of_frames():
    from model.training import BASIS_FRAMES, basis_sample, choose_k
    rng = np.random.default_rng(1)
    C = rng.normal(size=(50, BASIS_FRAMES + 300))
    sample = basis_sample(C)
    assert sample.shape == (50, BASIS_FRAMES)
    assert np.array_equal(sample[:, 0], C[:, 0]) and np.array_equal(sample[:, -1], C[:, -1])
    assert basis_sample(C[:, :100]).shape == (50, 100)   # a short one is used whole
    assert choose_k(C) == choose_k(sample)
