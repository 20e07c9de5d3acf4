"""The offline fast path gives the states of frame-at-a-time analysis: classification in
batches (Analyzer.iter_analysis) changes how fast, never what (issue 12)."""
import math

import numpy as np
import pytest

from model.analysis import Analyzer, Stabiliser
from model.bench import _load_frames, _without_leds
from model.demo import ensure_demo
from model.demo_project import ensure_demo_project
from model.project import Project
from model.registration import fill_gaps_stream


@pytest.fixture(scope="module")
def demo():
    project = Project.open(ensure_demo_project())
    frames = _load_frames(ensure_demo().performance_video, 150, tuple(project.template.frame_size))
    analyzer = project.analyzer()
    points = [analyzer.registrar.update(img, i).points for i, img in enumerate(frames)]
    assert all(p is not None for p in points)
    frames = frames.copy()
    # A short gap (interpolated), a long one (lost, held) and a lost frame inside a batch.
    for i in (20, 21, *range(60, 75), 101):
        frames[i] = _without_leds(frames[i], points[i])
    return project, frames


def frame_at_a_time(analyzer: Analyzer, frames) -> list:
    """The reference: registration, gap filling, then analyze_registered one frame at a time."""
    analyzer.reset()
    registered = (((i, img), analyzer.registrar.update(img, i)) for i, img in enumerate(frames))
    return [analyzer.analyze_registered(img, i, reg)
            for (i, img), reg in fill_gaps_stream(registered, analyzer.max_gap)]


def assert_same_results(batched, single):
    assert [r.index for r in batched] == [r.index for r in single]
    assert [r.led_status for r in batched] == [r.led_status for r in single]
    for b, s in zip(batched, single):
        np.testing.assert_allclose(b.state, s.state, atol=1e-5, rtol=0)
        assert [x.muscle for x in b.regions.values()] == [x.muscle for x in s.regions.values()]
        for x, y in zip(b.regions.values(), s.regions.values()):
            # Squared: near an exact match sqrt(2 - 2 s) magnifies the float32 rounding of s.
            assert (math.isnan(x.distance) and math.isnan(y.distance)) or abs(x.distance ** 2 - y.distance ** 2) < 1e-6
        assert (b.points is None) == (s.points is None)
        if b.points is not None:
            assert np.array_equal(b.points, s.points)


@pytest.mark.parametrize("batch", [1, 7, 16, 64])
def test_batched_offline_analysis_equals_frame_at_a_time(demo, batch):
    project, frames = demo
    analyzer = project.analyzer()
    single = frame_at_a_time(analyzer, frames)
    assert {r.led_status for r in single} >= {"tracked", "interpolated", "lost"}
    assert len({tuple(r.state) for r in single}) > 10   # the performance moves
    analyzer.reset()
    batched = [r for _, r in analyzer.iter_analysis(iter(frames), batch=batch)]
    assert_same_results(batched, single)


@pytest.mark.parametrize("option", ["neutral_median", "stabiliser"])
def test_batched_analysis_keeps_the_temporal_options(demo, option):
    project, frames = demo
    analyzer = project.analyzer()
    if option == "neutral_median":
        from model.analysis import NeutralMedian
        analyzer.median = NeutralMedian(len(analyzer.region_names))
    else:
        analyzer.stabiliser = Stabiliser(hold_frames=3, margin=0.02, smoothing=0.3)
    single = frame_at_a_time(analyzer, frames)
    analyzer.reset()
    batched = analyzer.analyze_source(frames)
    assert_same_results(batched, single)



def _expression_data(n_pix=900, n_frames=300, seed=1):
    """A common face plus a few expressions and noise, pixels x frames (as train_region's C);
    the expressions are sparse images (wrinkles), so ICA's optimum is well defined."""
    rng = np.random.default_rng(seed)
    face = 100 + 20 * rng.random((n_pix, 1))
    modes = rng.laplace(size=(n_pix, 6)) ** 3 @ np.diag([9, 7, 5, 3, 2, 1.5])
    return face + modes @ rng.random((6, n_frames)) + rng.normal(0, 0.5, (n_pix, n_frames))


def test_leading_eigenpairs_are_lapacks():
    from model.training import _leading_eigen, whitening_gram
    gram = whitening_gram(_expression_data())
    d, u = np.linalg.eigh(gram)
    top_d, top_u = _leading_eigen(gram, 10)
    # To the precision of the largest (ARPACK's tolerance 0: machine precision of the matrix).
    np.testing.assert_allclose(top_d, d[::-1][:10], rtol=0, atol=1e-12 * d.max())
    # The expressions' eigenvectors up to sign; those of the noise only as a subspace.
    full = u[:, ::-1][:, :10]
    np.testing.assert_allclose(np.abs(top_u[:, :6].T @ full[:, :6]), np.eye(6), atol=1e-8)
    np.testing.assert_allclose(np.linalg.svd(top_u.T @ full, compute_uv=False), np.ones(10), atol=1e-6)


def test_choose_k_and_the_basis_are_those_of_the_full_decompositions():
    """The basis fitted with the leading eigenpairs only is scikit-learn's FastICA with its
    whole eigh whitening, and k is read off the full spectrum as before (issue 12)."""
    import warnings

    from sklearn.decomposition import FastICA

    from model.training import ICA_MAX_ITER, choose_k, fit_basis
    C = _expression_data()
    variation = C - C.mean(axis=1, keepdims=True)
    eigenvalues = np.linalg.eigvalsh(variation.T @ variation)[::-1].clip(min=0)
    energy = np.cumsum(eigenvalues)
    for kept in (0.5, 0.8, 0.95, 0.999):
        expected = 1 + int(np.searchsorted(energy / energy[-1], kept) + 1)
        assert choose_k(C, kept, k_max=10) == min(expected, 10)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = FastICA(n_components=5, whiten="unit-variance", whiten_solver="eigh",
                            random_state=0, max_iter=ICA_MAX_ITER, tol=1e-3).fit_transform(C)
    np.testing.assert_allclose(fit_basis(C, "ica", 5, seed=0), reference, atol=1e-7 * np.abs(reference).max())


def test_the_ica_rotation_is_scikit_learns_to_the_bit():
    """Training no longer imports scikit-learn: its parallel FastICA, written out, gives the
    very unmixing matrix, converged or stopped at max_iter (issue 12)."""
    import warnings

    from sklearn.decomposition import FastICA

    from model.training import ica_rotation
    rng = np.random.default_rng(2)
    for k, n, max_iter in ((3, 500, 400), (6, 2000, 400), (8, 900, 3)):
        sources = rng.laplace(size=(k, n)) * rng.uniform(0.5, 2, (k, 1))
        X1 = np.linalg.qr(rng.normal(size=(k, k)))[0] @ sources
        X1 = (X1 - X1.mean(axis=1, keepdims=True)) / X1.std(axis=1, keepdims=True)
        w_init = np.random.RandomState(k).normal(size=(k, k))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            reference = FastICA(whiten=False, w_init=w_init, max_iter=max_iter, tol=1e-3).fit(X1.T)
        assert np.array_equal(ica_rotation(X1, w_init, max_iter, tol=1e-3), reference.components_)


def test_the_ica_basis_on_one_copy_of_the_sample_is_the_basis_of_the_public_steps():
    """train_region centres its float64 sample in place (one copy, not three): k and the basis
    are those of choose_k and fit_basis, to the bit, sampled or not (issue 12)."""
    from model.training import BASIS_FRAMES, _ica_basis, basis_sample, choose_k, fit_basis, whitening_gram
    rng = np.random.default_rng(4)
    for n_frames in (300, BASIS_FRAMES + 500):
        X = (rng.normal(size=(n_frames, 700)) + rng.normal(size=(1, 700)) * 5).astype(np.float32)
        C = basis_sample(X.T).astype(np.float64)
        gram = whitening_gram(C)
        k = choose_k(C, gram=gram)
        expected = fit_basis(C, "ica", k, seed=0, gram=gram)
        basis, k_found = _ica_basis(basis_sample(X.T).astype(np.float64), None, 0, threads=1)
        assert k_found == k and np.array_equal(basis, expected)


def test_the_blockwise_mean_of_rows_is_numpys_to_the_bit():
    from model.training import _mean_of_rows
    rng = np.random.default_rng(6)
    X = (rng.normal(size=(1500, 613)) * rng.uniform(0.01, 100, (1500, 1))).astype(np.float32)
    for rows in (np.arange(1500), np.flatnonzero(rng.random(1500) < 0.3), np.array([42]),
                 np.arange(0, 1500, 7)[::-1]):
        assert np.array_equal(_mean_of_rows(X, rows, block=64), X[rows].astype(np.float64).mean(axis=0))


def test_video_iteration_on_a_reader_thread_gives_the_decoded_frames(tmp_path):
    """Sequential frames come from a reader thread: the same frames as random access, in
    order; a consumer that stops early stops the thread; a decode error reaches the consumer."""
    import threading

    from model.errors import SourceError
    from model.frames import PREFETCH_CHUNK, open_source, prefetched, write_video
    rng = np.random.default_rng(0)
    clip = tmp_path / "clip.mp4"
    write_video(clip, [rng.integers(0, 255, (240, 320), np.uint8) for _ in range(3 * PREFETCH_CHUNK + 3)], fps=30)
    with open_source(clip) as source:
        frames = list(source)
        assert len(frames) == len(source)
        for i in (0, 5, len(source) - 1):
            assert np.array_equal(frames[i], source.read(i))
        before = threading.active_count()
        partial = iter(source)
        assert np.array_equal(next(partial), frames[0])
        partial.close()
        assert threading.active_count() == before

    def failing():
        yield np.zeros((2, 2), np.uint8)
        raise SourceError("cannot read frame 1 of video x")
    stream = prefetched(failing)
    with pytest.raises(SourceError, match="frame 1"):
        list(stream)


def test_a_consumer_that_stops_frees_a_reader_blocked_on_a_full_queue(monkeypatch):
    """Stopping early (an islice, a cancelled analysis) does not wait out the reader's put
    timeout: the consumer takes the chunks, so the blocked put returns and the reader stops."""
    import threading
    import time

    import model.frames as frames_module
    monkeypatch.setattr(frames_module, "PREFETCH_PUT_TIMEOUT_S", 120.0)
    full = threading.Event()

    def endless():
        for i in range(10 ** 9):
            if i == frames_module.PREFETCH_CHUNK * (frames_module.PREFETCH_CHUNKS + 1):
                full.set()   # the queue is full and the reader blocked in put
            yield np.zeros((2, 2), np.uint8)
    stream = frames_module.prefetched(endless)
    next(stream)
    assert full.wait(60)
    before = time.monotonic()
    stream.close()
    assert time.monotonic() - before < 60   # without the drain: the put's 120 s


def test_batched_similarities_are_bitwise_those_of_one_frame(demo):
    """The batch applies each CR's projection to every frame before the next CR (cache
    reuse), with the very calls of one frame: the similarities are equal bit for bit."""
    project, frames = demo
    analyzer = project.analyzer()
    rows = []
    for i, img in enumerate(frames[:16]):
        reg = analyzer.registrar.update(img, i)
        if reg.points is not None:
            rows.append(analyzer.features(img, reg.points))
    pixels = np.stack(rows)
    classifier = analyzer.classifier
    batched = np.empty((len(pixels), *classifier.similarity.shape), np.float32)
    classifier._batch_similarities(pixels, batched)
    single = np.stack([classifier.similarities(row).copy() for row in pixels])
    assert np.array_equal(batched, single)


def test_states_csv_plain_lines_are_the_csv_modules(demo, tmp_path):
    """write_states_csv formats its rows itself when no cell needs quoting: the same bytes as
    csv.writer, lost frames (empty distances) included; a name to quote goes through csv."""
    import csv
    import dataclasses

    from model.analysis import states_csv_header, states_csv_row, write_states_csv
    from model.regions import Template
    project, frames = demo
    results = project.analyzer().analyze_source(frames[55:80])
    assert {r.led_status for r in results} >= {"tracked", "lost"}
    for template in (project.template, Template(project.template.frame_size, [
            dataclasses.replace(r, name=f'{r.name}, "quoted"') for r in project.template.regions])):
        renamed = [dataclasses.replace(r, regions=dict(zip(template.names(), r.regions.values())))
                   for r in results]
        path = tmp_path / "states.csv"
        write_states_csv(path, iter(renamed), template)
        expected = tmp_path / "expected.csv"
        with open(expected, "w", encoding="utf-8", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(states_csv_header(template))
            for r in renamed:
                writer.writerow(states_csv_row(r, template.names()))
        assert path.read_bytes() == expected.read_bytes()
