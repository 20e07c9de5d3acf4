"""The k-NN rule (model.training.nearest_signatures_state / NearestSignatures) gives, bit for
bit, the states of its implementation before it was made cheaper (issue 12), kept here as the
reference: on random tables with ties, -inf padding, neutral majorities and k beyond the row,
and on the demo's trained models."""
from __future__ import annotations

import math

import numpy as np
import pytest

from model.training import (SIMILARITY_FLOOR, NearestSignatures, nearest_signatures_state,
                            path_intensity)


def reference_state(similarity, muscle, intensity, k=5, pair_similarity=None):
    """nearest_signatures_state as it was (commit bdfb696), its body verbatim."""
    n_rows, n_signatures = similarity.shape
    k = min(k, n_signatures)
    flat_similarity, flat_muscle = similarity.ravel(), muscle.ravel()
    row_offset = np.arange(n_rows) * n_signatures
    nearest_column = similarity.argmax(axis=1)
    nearest = row_offset + nearest_column
    winner = flat_muscle[nearest]
    kth = np.partition(similarity, n_signatures - k, axis=1)[:, n_signatures - k]
    near = np.flatnonzero(similarity >= kth[:, None])
    row_start = np.searchsorted(near, row_offset)
    near_muscle = flat_muscle[near]
    same_muscle = near_muscle == winner[near // n_signatures]
    weight = same_muscle / (1.0 + SIMILARITY_FLOOR - flat_similarity[near])
    mean_intensity = (np.add.reduceat(weight * intensity.ravel()[near], row_start)
                      / np.add.reduceat(weight, row_start))
    if pair_similarity is not None:
        mean_intensity = path_intensity(similarity, muscle, intensity, nearest_column, winner,
                                        mean_intensity, pair_similarity)
    n_neutral = np.add.reduceat(near_muscle == -1, row_start, dtype=np.int32)
    state_muscle = np.where(n_neutral > k // 2, -1, winner)
    return (state_muscle, np.where(state_muscle >= 0, mean_intensity, 0.0),
            flat_similarity[nearest])


def assert_bit_identical(got, want):
    for g, w in zip(got, want, strict=True):
        assert g.dtype == w.dtype and g.shape == w.shape
        assert g.tobytes() == w.tobytes(), (g, w)


def assert_same_states(rule, similarity, want):
    """rule(similarity) and rule.states(similarity) (its lists) are `want` bit for bit."""
    assert_bit_identical(rule(similarity), want)
    muscles, intensities, best = rule.states(similarity)
    assert muscles == want[0].tolist() and [type(m) for m in muscles] == [int] * len(muscles)
    assert np.array(intensities, want[1].dtype).tobytes() == want[1].tobytes()
    assert intensities == want[1].tolist() and all(type(x) is float for x in intensities)
    assert_bit_identical([best], [want[2]])


def random_table(rng, n_rows, n_signatures, *, dtype=np.float32, levels=None, neutral=0.5,
                 padded=True, n_muscles=4):
    """Unit-range similarities (quantised to `levels` values: ties) with each row's tail padded
    (-inf, label -2) to a random length, labels -1 (neutral, with probability `neutral`) or a
    muscle, intensities in [0, 1]."""
    similarity = rng.uniform(-1, 1, (n_rows, n_signatures))
    if levels is not None:
        similarity = np.round(similarity * levels) / levels
    similarity = similarity.astype(dtype)
    muscle = np.where(rng.random((n_rows, n_signatures)) < neutral, -1,
                      rng.integers(0, n_muscles, (n_rows, n_signatures))).astype(np.int16)
    intensity = np.where(muscle >= 0, rng.random((n_rows, n_signatures)), 0).astype(np.float32)
    if padded:
        for row, length in enumerate(rng.integers(1, n_signatures + 1, n_rows)):
            similarity[row, length:], muscle[row, length:], intensity[row, length:] = -np.inf, -2, 0
    return similarity, muscle, intensity


CASES = [  # (rows, signatures, k, levels, neutral fraction, dtype)
    (9, 1053, 5, None, 0.5, np.float32),     # the Analyzer's shape
    (9, 1053, 5, 50, 0.5, np.float32),       # many ties at the k-th
    (144, 300, 5, None, 0.3, np.float32),    # a batch
    (30, 40, 5, 8, 0.7, np.float32),         # neutral majorities, heavy ties
    (20, 60, 5, None, 0.5, np.float64),      # RegionModel.classify_batch's float64
    (7, 3, 5, None, 0.5, np.float32),        # k beyond the row
    (6, 12, 9, 4, 0.5, np.float32),          # k beyond most padded rows, ties
    (5, 50, 12, None, 0.5, np.float64),      # more neighbours than numpy's 8-term pairwise block
    (1, 1, 5, None, 0.5, np.float32),
]


@pytest.mark.parametrize("n_rows, n_signatures, k, levels, neutral, dtype", CASES)
def test_the_rule_is_bit_identical_to_the_reference_on_random_tables(n_rows, n_signatures, k,
                                                                     levels, neutral, dtype):
    rng = np.random.default_rng([n_rows, n_signatures, k])
    for padded in (False, True):
        similarity, muscle, intensity = random_table(rng, n_rows, n_signatures, dtype=dtype,
                                                     levels=levels, neutral=neutral, padded=padded)
        want = reference_state(similarity, muscle, intensity, k)
        assert_bit_identical(nearest_signatures_state(similarity, muscle, intensity, k), want)
        rule = NearestSignatures(muscle, intensity, k)
        for _ in range(2):   # the scratch arrays are reused
            assert_same_states(rule, similarity, want)


def test_a_prepared_rule_gives_the_reference_on_matrix_after_matrix():
    """With and without ties, in any order: what the scratch of one call leaves never shows."""
    rng = np.random.default_rng(3)
    _, muscle, intensity = random_table(rng, 9, 200, neutral=0.4)
    rule = NearestSignatures(muscle, intensity)
    for i in range(40):
        similarity = random_table(rng, 9, 200, levels=(6 if i % 3 == 0 else None))[0]
        similarity[muscle == -2] = -np.inf
        if i % 5 == 0:   # the exact same signature twice: a tie at the nearest
            similarity[:, 1] = similarity[:, 0]
        assert_same_states(rule, similarity, reference_state(similarity, muscle, intensity))


def test_the_rule_is_bit_identical_on_broadcast_labels_and_with_the_path_reading():
    rng = np.random.default_rng(5)
    signatures = rng.normal(size=(80, 6))
    signatures /= np.linalg.norm(signatures, axis=1, keepdims=True)
    descriptors = rng.normal(size=(25, 6))
    descriptors /= np.linalg.norm(descriptors, axis=1, keepdims=True)
    similarity = descriptors @ signatures.T
    labels = rng.integers(-1, 3, 80).astype(np.int16)
    levels = rng.random(80).astype(np.float32)
    muscle, intensity = (np.broadcast_to(labels, similarity.shape),
                         np.broadcast_to(levels, similarity.shape))
    assert_bit_identical(nearest_signatures_state(similarity, muscle, intensity),
                         reference_state(similarity, muscle, intensity))
    pairs = lambda a, b: np.einsum("ij,ij->i", signatures[a], signatures[b])
    assert_bit_identical(nearest_signatures_state(similarity, muscle, intensity, 4, pairs),
                         reference_state(similarity, muscle, intensity, 4, pairs))


def test_a_rule_refuses_a_similarity_of_another_shape():
    rule = NearestSignatures(np.zeros((3, 4), np.int16), np.zeros((3, 4), np.float32))
    for call in (rule, rule.states):
        with pytest.raises(ValueError):
            call(np.zeros((3, 5), np.float32))


@pytest.fixture(scope="module")
def demo():
    from model.bench import _load_frames
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.project import Project
    project = Project.open(ensure_demo_project())
    frames = _load_frames(ensure_demo().performance_video, 120, tuple(project.template.frame_size))
    return project, frames


def test_the_demo_analyzer_classifies_as_the_reference_rule(demo):
    """Live and batched, the Analyzer's CR states are those of the reference rule on its own
    similarities (muscle, intensity and distance bit for bit), ties included."""
    from model.analysis import RegionState
    project, frames = demo
    analyzer = project.analyzer()
    classifier = analyzer.classifier
    pixels, wanted, n_ties = [], [], 0
    for i, img in enumerate(frames):
        points = analyzer.registrar.update(img, i).points
        if points is None:
            continue
        pixels.append(analyzer.features(img, points).copy())
        similarity = classifier.similarities(pixels[-1]).copy()
        muscle, intensity, best = reference_state(similarity, classifier.muscle, classifier.intensity)
        distance = np.sqrt(np.maximum(2.0 - 2.0 * best, 0.0))
        wanted.append([RegionState(m, x, d) for m, x, d
                       in zip(muscle.tolist(), intensity.tolist(), distance.tolist())])
        kth = np.partition(similarity, -5, axis=1)[:, -5]
        n_ties += int((similarity >= kth[:, None]).sum() > 5 * len(similarity))
        assert classifier.classify(pixels[-1], None) == wanted[-1]
    assert len(wanted) > 100 and len({tuple(s.muscle for s in w) for w in wanted}) > 5
    batched = [s for start in range(0, len(pixels), 16)
               for s in classifier.classify_batch(np.stack(pixels[start:start + 16]), None)]
    assert batched == wanted
    assert all(type(s.muscle) is int and type(s.intensity) is float and not math.isnan(s.distance)
               for w in batched for s in w)
    print(f"{n_ties} of {len(wanted)} frames with a tie at the 5th nearest")


def test_the_demo_models_classify_as_the_reference_rule(demo):
    """RegionModel.classify_batch (float64 similarities, broadcast labels) on demo-like rows."""
    project, _ = demo
    rng = np.random.default_rng(11)
    for name, model in project.models.items():
        k = model.signatures.shape[1]
        descriptors = model.signatures[rng.integers(0, len(model.signatures), 40)] \
            + rng.normal(0, 0.05, (40, k)).astype(np.float32)
        descriptors[:5] = model.signatures[:5]   # exact matches
        similarity = (descriptors / np.linalg.norm(descriptors, axis=1, keepdims=True)).astype(np.float64) \
            @ model.signatures.T.astype(np.float64)
        labels = (np.broadcast_to(model.muscle, similarity.shape),
                  np.broadcast_to(model.intensity, similarity.shape))
        assert_bit_identical(nearest_signatures_state(similarity, *labels),
                             reference_state(similarity, *labels)), name


def test_region_state_keeps_its_dataclass_interface():
    """RegionState's own __init__ (issue 12: cheaper) keeps the frozen dataclass's behaviour."""
    import dataclasses

    from model.analysis import RegionState
    state = RegionState(3, 0.5, 0.25)
    assert state == RegionState(muscle=3, intensity=0.5, distance=0.25, combination=-1)
    assert state != RegionState(3, 0.5, 0.25, 17) and hash(state) == hash(RegionState(3, 0.5, 0.25))
    assert dataclasses.astuple(state) == (3, 0.5, 0.25, -1)
    assert dataclasses.replace(state, combination=17) == RegionState(3, 0.5, 0.25, 17)
    assert repr(state) == "RegionState(muscle=3, intensity=0.5, distance=0.25, combination=-1)"
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.muscle = 4
    match state:
        case RegionState(muscle, intensity, distance, combination):
            assert (muscle, intensity, distance, combination) == (3, 0.5, 0.25, -1)
