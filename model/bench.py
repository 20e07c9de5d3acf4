"""`coart bench`: per-stage timings of the analysis on the demo session, one core, 320x240.

Every stage is timed per frame over the same in-memory frames of the demo performance, medians
reported in milliseconds, and beside it the straightforward scikit-learn path (per CR per frame
FastICA.transform + KNeighborsClassifier.predict) measured in the same run, so the ratio is not
skewed by the machine's load at another moment. Training time is one full `Project.train` of the
demo calibration session (all nine CRs); beside it, all CRs trained on the demo's training
vectors grown to 2,500 and 9,000 calibration frames (repeated with noise: a proxy, not a
recorded calibration), and a whole `coart train` of a 9,000-frame calibration video as a user
runs it (its seconds and peak RSS). The offline line is `coart analyze`'s own path with
decoding; start-up is a whole `coart analyze` of 10 frames in a fresh process.
"""
from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numpy as np

Progress = Callable[[float, str], None] | None


@contextmanager
def _one_core():
    """OpenCV and BLAS limited to one thread for the measurement."""
    import cv2
    from threadpoolctl import threadpool_limits
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with threadpool_limits(1):
            yield
    finally:
        cv2.setNumThreads(before)


def _stats(samples_ns: list[int]) -> dict:
    a = np.asarray(samples_ns, np.float64) / 1e6
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90)),
            "mean_ms": float(a.mean())}


def _load_frames(video, n_frames: int, size) -> np.ndarray:
    from model.frames import open_source
    source = open_source(video, working_size=size)
    try:
        frames = [img for _, img in zip(range(n_frames), source)]
    finally:
        source.close()
    return np.stack(frames)


def _time_stages(analyzer, frames: np.ndarray) -> tuple[dict[str, list[int]], list]:
    """LED tracking, normalisation (the CRs' descriptor pixels) and classification of all CRs,
    timed apart on each frame in the order the Analyzer runs them; the frames' LEDs are kept for
    the scikit-learn path."""
    clock = time.perf_counter_ns
    times = {"led_tracking": [], "normalisation": [], "classification": []}
    tracked = []
    analyzer.reset()
    for img in frames:
        t0 = clock()
        leds = analyzer.tracker.update(img)
        t1 = clock()
        if leds.points is None:
            continue
        pixels = analyzer.features(img, leds.points)
        t2 = clock()
        analyzer.classify_features(pixels)
        t3 = clock()
        times["led_tracking"].append(t1 - t0)
        times["normalisation"].append(t2 - t1)
        times["classification"].append(t3 - t2)
        tracked.append((img, leds.points))
    return times, tracked


def _without_leds(img: np.ndarray, points: np.ndarray, which=range(4)) -> np.ndarray:
    """The frame with the LEDs `which` painted over by the skin around them (switched off)."""
    import cv2
    out = img.copy()
    for k in which:
        x, y = (int(round(v)) for v in points[k])
        ring = img[max(y - 16, 0):y + 17, max(x - 16, 0):x + 17]
        cv2.circle(out, (x, y), 13, int(np.percentile(ring, 25)), -1)
    return out


def _time_registration(analyzer, tracked: list) -> dict:
    """Per frame: a tracked frame (the registrar following its prediction), a failed
    re-acquisition with every LED off and with one of the four off (the frame is lost either
    way; the learned-bounds path, not the occasional full search), and the registrar's whole
    update through a blackout (which includes that full search every FULL_SEARCH_EVERY frames)."""
    from model.registration import LedRegistrar
    clock = time.perf_counter_ns
    times = {"tracked_frame": [], "reacquire_failed_dark": [], "reacquire_failed_one_off": [],
             "lost_frame_update": []}
    registrar = analyzer.registrar
    if not isinstance(registrar, LedRegistrar):
        return {}
    tracker = registrar.tracker
    registrar.reset()
    for i, (img, _) in enumerate(tracked):
        t0 = clock()
        r = registrar.update(img, i)
        if r.status == "tracked":
            times["tracked_frame"].append(clock() - t0)
    if tracker.bounds is None:
        return {k: _stats(v) for k, v in times.items() if v}
    dark = [_without_leds(img, pts) for img, pts in tracked]
    one_off = [_without_leds(img, pts, [1]) for img, pts in tracked]
    for key, frames in (("reacquire_failed_dark", dark), ("reacquire_failed_one_off", one_off)):
        for img in frames:
            tracker.reset()
            t0 = clock()
            found = tracker.reacquire(img)
            if found is None:
                times[key].append(clock() - t0)
    registrar.reset()
    registrar.update(tracked[0][0], 0)
    for i, img in enumerate(dark, start=1):
        t0 = clock()
        r = registrar.update(img, i)
        if r.status == "lost":
            times["lost_frame_update"].append(clock() - t0)
    return {k: _stats(v) for k, v in times.items() if v}


def _time_total(analyzer, frames: np.ndarray) -> tuple[list[int], list, list[int]]:
    """Live analysis frame by frame: (wall ns, results, CPU ns of this thread) per frame. The
    thread's CPU time leaves out the waits for a core of a loaded host."""
    clock, cpu = time.perf_counter_ns, time.thread_time_ns
    analyzer.reset()
    samples, results, cpu_samples = [], [], []
    for i, img in enumerate(frames):
        c0, t0 = cpu(), clock()
        r = analyzer.analyze_frame(img, i)
        samples.append(clock() - t0)
        cpu_samples.append(cpu() - c0)
        results.append(r)
    return samples, results, cpu_samples


def _sklearn_path(project, data: dict, tracked: list, n_eval: int, quick: bool = False) -> dict:
    """Per CR: FastICA fitted on the CR's training vectors (frames as samples, as a newcomer to
    scikit-learn would, with as many components as our model) and a 1-NN classifier on the
    normalised training codes; per frame, per CR, FastICA.transform + KNeighborsClassifier.predict
    on the same descriptor vectors our path classifies (their computation is not timed)."""
    import warnings

    from sklearn.decomposition import FastICA
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.preprocessing import normalize

    from model.training import Descriptor

    warnings.simplefilter("ignore", ConvergenceWarning)
    # Quick (the suite's smoke test): one CR, fitted on a few frames; the per-frame cost
    # timed below depends on the shapes only.
    regions = project.template.regions[:1] if quick else project.template.regions
    some = next(iter(data.values()))
    descriptor = Descriptor(project.led_reference, project.template, some.laplacian_ksize,
                            some.blur, some.feather_width)
    pipelines = []
    for region in regions:
        d, model = data[region.name], project.models[region.name]
        k = max(1, min(model.signatures.shape[1], len(d.X)))
        fit_on = d.X[:max(4 * k, 40)] if quick else d.X
        ica = FastICA(n_components=k, random_state=0, max_iter=20 if quick else 200).fit(fit_on)
        codes = normalize(ica.transform(d.X))
        labels = d.muscle.astype(np.int64) * 1000 + np.round(d.intensity * 999).astype(np.int64)
        knn = KNeighborsClassifier(n_neighbors=1).fit(codes, labels)
        pipelines.append((descriptor.box_index(d.pixel_index), descriptor.pixel_weights(region), ica, knn))
    clock = time.perf_counter_ns
    samples = []
    for img, leds in tracked[:n_eval]:
        _, box = descriptor.compute(img, leds)
        flat = box.ravel()
        vectors = [flat[index] * weights for index, weights, _, _ in pipelines]
        t0 = clock()
        for x, (_, _, ica, knn) in zip(vectors, pipelines):
            knn.predict(normalize(ica.transform(x[None, :])))
        samples.append(clock() - t0)
    return {"classification": _stats(samples), "frames": len(samples), "regions": len(regions)}


def _time_composite(project, results) -> dict:
    from model.character import bundled_characters, load_character
    from model.compositor import Compositor
    names = bundled_characters()
    character = load_character(names[0], project)
    compositor = Compositor(character)
    out = None
    clock = time.perf_counter_ns
    samples = []
    for r in results:
        t0 = clock()
        out = compositor.composite(r.state, out)
        samples.append(clock() - t0)
    stats = _stats(samples)
    stats["character"] = character.name
    stats["size"] = list(character.size)
    return stats


def _time_composite_1024(results) -> dict:
    """The bundled character drawn at 1024 px or more (pip, 1024 x 1120) on the demo
    performance's states, into one reused frame: the compositor redraws only the CRs whose
    sample changed (issue 13: at most 0.5 ms median)."""
    from model.character import BUNDLED_DIR, Character, bundled_characters
    from model.compositor import Compositor
    characters = [Character.load(BUNDLED_DIR / n) for n in bundled_characters()]
    character = next((c for c in characters if c.size[1] >= 1024), None)
    if character is None:
        return {"median_ms": float("nan"), "mean_ms": float("nan"), "character": None}
    compositor = Compositor(character)
    out = compositor.composite(np.zeros(16, np.float32))
    clock = time.perf_counter_ns
    samples = []
    for r in results:
        t0 = clock()
        compositor.composite(r.state, out)
        samples.append(clock() - t0)
    return {**_stats(samples), "character": character.name, "size": list(character.size)}


FACE_PHOTO = Path(__file__).resolve().parents[1] / "resources" / "face_photo.png"


def _time_markerless(n_frames: int) -> dict:
    """The markerless registration per frame on a photographed face without glasses
    (resources/face_photo.png: NASA's public-domain portrait of Eileen Collins, as in
    tests/data) swaying by a few degrees, pixels and per cent, with camera noise: the demo's
    synthetic actor has no hair line or textured outline to register on."""
    import cv2

    from model.markerless import FaceReference, MarkerlessRegistrar
    photo = cv2.imread(str(FACE_PHOTO), cv2.IMREAD_GRAYSCALE)
    rng = np.random.default_rng(0)
    h, w = photo.shape
    t = np.arange(n_frames) / 60.0
    frames = []
    for s in t:
        pose = cv2.getRotationMatrix2D((w / 2, h / 2), 3.0 * np.sin(2 * s), 1.0 + 0.02 * np.sin(s))
        pose[:, 2] += (5.0 * np.sin(1.3 * s), 3.0 * np.sin(0.7 * s))
        frame = cv2.warpAffine(photo, pose, (w, h), borderMode=cv2.BORDER_REFLECT).astype(np.float32)
        frames.append(np.clip(frame + rng.normal(0, 2.0, frame.shape), 0, 255).astype(np.uint8))
    registrar = MarkerlessRegistrar(FaceReference.from_neutral(photo))
    clock = time.perf_counter_ns
    samples, lost = [], 0
    for img in frames:
        t0 = clock()
        lost += registrar.update(img).status == "lost"
        samples.append(clock() - t0)
    return {**_stats(samples), "frames": n_frames, "lost_frames": int(lost)}


def _time_training(project, data: dict, quick: bool) -> float:
    """A whole `Project.train` of every CR (tracking the calibration video included); quick:
    the first CR's model fitted on its collected training data (the smoke test's figure)."""
    t0 = time.perf_counter()
    if quick:
        from model.training import train_region
        region = project.template.regions[0]
        d = data[region.name]
        train_region(region, d.X, d.muscle, d.intensity, d.take, pixel_index=d.pixel_index,
                     frame_size=tuple(project.template.frame_size))
    else:
        project.train()  # retrains in memory; the demo on disk is kept
    return time.perf_counter() - t0


def _time_offline(project, video, n_frames: int) -> dict:
    """`coart analyze`'s own path per frame, decode included: the video opened and decoded,
    each frame registered, gaps filled, classified in batches (Analyzer.iter_analysis). Mean
    is the whole run over the frames; median that of each batch's frames (results come a
    batch at a time, so the time between two results is no frame's cost)."""
    from model.analysis import OFFLINE_BATCH
    import itertools

    from model.frames import open_source
    analyzer = project.analyzer()
    clock = time.perf_counter_ns
    t0, cpu0 = clock(), time.process_time_ns()
    source = open_source(video, working_size=tuple(project.template.frame_size))
    try:
        frames = itertools.islice(iter(source), n_frames)
        gaps, last, n = [], clock(), 0
        for _ in analyzer.iter_analysis(frames):
            now = clock()
            gaps.append(now - last)
            last, n = now, n + 1
    finally:
        source.close()
    total_ms = (clock() - t0) / 1e6
    cpu_ms = (time.process_time_ns() - cpu0) / 1e6   # every thread: reader, FFmpeg's, analysis
    per_batch = [sum(gaps[i:i + OFFLINE_BATCH]) / len(gaps[i:i + OFFLINE_BATCH])
                 for i in range(0, len(gaps), OFFLINE_BATCH)]
    return {"mean_ms": total_ms / max(n, 1), "median_ms": float(np.median(per_batch)) / 1e6,
            "cpu_mean_ms": cpu_ms / max(n, 1), "frames": n}


def _time_startup(project_path: Path, video, frame_size, runs: int = 3) -> dict:
    """Wall time of a whole `coart analyze` of a 10-frame video in a fresh process, one core,
    one BLAS thread: the median of `runs`, and the first run apart, which folds the analyzer's
    projections into an empty per-user cache (model.fold_cache) that the others load."""
    import subprocess
    import sys
    import tempfile

    from model.frames import write_video
    frames = _load_frames(video, 10, frame_size)
    one_core = getattr(os, "sched_getaffinity", None) and min(os.sched_getaffinity(0))
    pin = (lambda: os.sched_setaffinity(0, {one_core})) if one_core is not None else None
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
               "COART_CACHE_DIR": str(Path(tmp) / "cache")}
        clip = Path(tmp) / "ten.mp4"
        write_video(clip, list(frames), fps=30)
        command = [sys.executable, "-m", "app.cli", "analyze", str(project_path), str(clip),
                   "--out", str(Path(tmp) / "states.csv")]
        walls = []
        for _ in range(1 + runs):
            t0 = time.perf_counter()
            subprocess.run(command, env=env, preexec_fn=pin, check=True, capture_output=True,
                           cwd=Path(__file__).resolve().parents[1])
            walls.append(time.perf_counter() - t0)
    return {"median_s": float(np.median(walls[1:])), "runs": runs, "first_s": walls[0]}


def _time_training_at(project, data: dict, n_frames: int) -> dict:
    """All CRs trained on the demo's training vectors grown to `n_frames` calibration frames
    (repeated with camera noise): seconds and peak traced memory of the training itself."""
    import tracemalloc

    from model.training import train_region
    with project.training_source() as calibration:
        n_calibration = len(calibration)
    copies = n_frames / n_calibration
    rng = np.random.default_rng(0)
    grown = {}
    for region in project.template.regions:
        d = data[region.name]
        rows = np.resize(np.arange(len(d.X)), max(1, round(len(d.X) * copies)))
        X = d.X[rows] + rng.normal(0, 1.0, (len(rows), d.X.shape[1])).astype(np.float32)
        grown[region.name] = (X, d.muscle[rows], d.intensity[rows], d.take[rows], d.pixel_index)
    tracemalloc.start()
    t0 = time.perf_counter()
    for region in project.template.regions:
        X, muscle, intensity, take, pixel_index = grown[region.name]
        train_region(region, X, muscle, intensity, take, pixel_index=pixel_index,
                     frame_size=tuple(project.template.frame_size))
    seconds = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"frames": n_frames, "seconds": seconds, "peak_mb": peak / 2 ** 20}


def _time_train_command(paths, n_frames: int = 9000) -> dict:
    """`coart new` + `coart train` of an n_frames calibration (the demo session repeated with
    camera noise, its labels shifted along) in a fresh process, as a user runs it (decode,
    tracking, descriptors, training; the machine's cores): wall seconds of the train command
    and its peak RSS."""
    import json
    import subprocess
    import sys
    import tempfile

    from model.frames import open_source, write_video
    with open_source(paths.train_video) as source:
        session = np.stack(list(source))
    labels = json.loads(Path(paths.labels_json).read_text(encoding="utf-8"))
    starts = range(0, n_frames, len(session))
    segments = [{**g, "start": g["start"] + start, "end": g["end"] + start}
                for start in starts for g in labels["segments"] if g["end"] < min(len(session), n_frames - start)]

    def calibration():   # streamed to the writer: the repeats are never all in memory
        rng = np.random.default_rng(0)
        for start in starts:
            for frame in session[:n_frames - start]:
                yield frame if start == 0 else np.clip(frame + rng.integers(-2, 3, frame.shape),
                                                       0, 255).astype(np.uint8)
    with tempfile.TemporaryDirectory(prefix="coart-bench-train-") as tmp:
        folder = Path(tmp)
        total = write_video(folder / "calibration.mp4", calibration(), fps=30)
        (folder / "labels.json").write_text(json.dumps({**labels, "segments": segments}), encoding="utf-8")
        cli = [sys.executable, "-m", "app.cli"]
        root = Path(__file__).resolve().parents[1]
        subprocess.run([*cli, "new", str(folder / "p.coart"), "--video", str(folder / "calibration.mp4"),
                        "--labels", str(folder / "labels.json"), "--regions", str(paths.regions_json)],
                       check=True, capture_output=True, cwd=root)
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", _PEAK_RSS_AFTER_CLI, "train", str(folder / "p.coart")],
                              check=True, capture_output=True, text=True, cwd=root)
        seconds = time.perf_counter() - t0
    peak = done.stderr.rsplit("VmHWM:", 1)
    return {"frames": int(total), "seconds": seconds,
            "peak_rss_mb": int(peak[1].split()[0]) / 1024 if len(peak) == 2 else None}


# The CLI, then its own peak resident memory (VmHWM: since exec, unlike ru_maxrss, which keeps
# the forking parent's).
_PEAK_RSS_AFTER_CLI = """import sys
from app.cli import main
code = main()
try:   # Linux; elsewhere no figure
    with open('/proc/self/status') as status:
        print(*[line for line in status if line.startswith('VmHWM:')], file=sys.stderr)
except OSError:
    pass
sys.exit(code)
"""


def run_bench(n_frames: int = 400, sklearn_frames: int = 100, progress: Progress = None, *,
              quick: bool = False) -> dict:
    """Every timing on the demo, one core. `quick` (the suite's smoke test): the scikit-learn
    reference on one CR fitted on a few frames, training of one CR only, no start-up or scaled
    training runs; the report has the same keys."""
    from model.demo import ensure_demo
    from model.demo_project import ensure_demo_project
    from model.errors import CoartError
    from model.project import Project

    if not isinstance(n_frames, int) or isinstance(n_frames, bool) or n_frames < 1:
        raise CoartError(f"bench needs at least one frame, got {n_frames!r}")
    if not isinstance(sklearn_frames, int) or sklearn_frames < 1:
        raise CoartError(f"bench needs at least one scikit-learn frame, got {sklearn_frames!r}")
    say = progress or (lambda f, t="": None)
    say(0.0, "preparing the demo project")
    project_path = ensure_demo_project()
    paths = ensure_demo()
    project = Project.open(project_path)
    size = tuple(project.template.frame_size)
    frames = _load_frames(paths.performance_video, n_frames, size)
    with _one_core():
        analyzer = project.analyzer()
        say(0.1, "timing the stages")
        stage_times, tracked = _time_stages(analyzer, frames)
        total_times, results, total_cpu = _time_total(analyzer, frames)
        registration = _time_registration(analyzer, tracked)
        say(0.3, "timing compositing")
        composite = _time_composite(project, results)
        composite_1024 = _time_composite_1024(results)
        say(0.4, "timing the scikit-learn path")
        # The calibration tracked and described once for every figure that needs it.
        data = project.training_data([project.template.regions[0].name] if quick else None)
        sk = _sklearn_path(project, data, tracked, sklearn_frames, quick)
        say(0.5, "timing the markerless registration")
        markerless = _time_markerless(n_frames)
        say(0.55, "timing the offline analysis (decode included)")
        offline = _time_offline(project, paths.performance_video, n_frames)
        say(0.6, "timing training")
        scaled = [] if quick else [_time_training_at(project, data, n) for n in (2500, 9000)]
        train_s = _time_training(project, data, quick)
    startup = None if quick else _time_startup(project_path, paths.performance_video, size)
    train_command = None if quick else _time_train_command(paths)
    stages = {k: _stats(v) for k, v in stage_times.items()}
    total = {**_stats(total_times), "cpu_median_ms": float(np.median(total_cpu)) / 1e6}
    sk_total = (stages["led_tracking"]["median_ms"] + stages["normalisation"]["median_ms"]
                + sk["classification"]["median_ms"])
    say(1.0, "done")
    with project.training_source() as calibration:
        n_calib = len(calibration)
    return {
        "frames": int(len(frames)), "frame_size": list(size),
        "regions": len(project.template.regions), "threads": 1,
        "stages": stages, "total": total,
        "registration": {**registration, "markerless": markerless},
        "composite": composite,
        "composite_1024": composite_1024,
        "analysis_plus_composite_median_ms": total["median_ms"] + composite["median_ms"],
        "sklearn": {"classification": sk["classification"], "frames": sk["frames"],
                    "regions": sk["regions"],
                    "total_median_ms_estimate": sk_total},
        "speedup_vs_sklearn": {
            "classification": sk["classification"]["median_ms"] / stages["classification"]["median_ms"],
            "total": sk_total / total["median_ms"]},
        "training": {"seconds": train_s, "calibration_frames": n_calib,
                     "regions": 1 if quick else len(project.template.regions), "scaled": scaled},
        "offline": offline, "startup": startup, "train_command": train_command,
        "lost_frames": int(sum(r.led_status == "lost" for r in results)),
        "machine": {"python": platform.python_version(), "cpu": platform.processor() or platform.machine(),
                    "cores": os.cpu_count()},
    }


REGISTRATION_LABELS = {"tracked_frame": "tracked frame", "reacquire_failed_dark": "re-acquire, all off",
                       "reacquire_failed_one_off": "re-acquire, one off",
                       "lost_frame_update": "lost frame (update)"}


def _cpu(figures: dict, key: str, what: str) -> str:
    """ ", CPU {what} x.xxx" when the report has that CPU-time figure (the run-queue waits of a
    loaded host are in the wall times, not in it)."""
    return f"; CPU {what} {figures[key]:.3f}" if key in figures else ""


def format_report(r: dict) -> str:
    s = r["stages"]
    lines = [f"coart bench — demo performance, {r['frames']} frames, {r['frame_size'][0]}x"
             f"{r['frame_size'][1]}, {r['regions']} CRs, {r['threads']} thread (medians, ms/frame)",
             f"  LED tracking          {s['led_tracking']['median_ms']:8.3f}",
             *(f"    {REGISTRATION_LABELS.get(name, name):20}{v['median_ms']:8.3f}"
               for name, v in r.get("registration", {}).items() if name != "markerless"),
             f"  markerless registr.   {r['registration']['markerless']['median_ms']:8.3f}"
             f"  (photographed face, {r['registration']['markerless']['lost_frames']} lost)",
             f"  normalisation         {s['normalisation']['median_ms']:8.3f}",
             f"  classification (all)  {s['classification']['median_ms']:8.3f}",
             f"  total analysis, live  {r['total']['median_ms']:8.3f}  (mean {r['total']['mean_ms']:.3f}"
             f"{_cpu(r['total'], 'cpu_median_ms', 'median')})",
             f"  offline analyze, decode included: mean {r['offline']['mean_ms']:.3f}, "
             f"median {r['offline']['median_ms']:.3f} ({r['offline']['frames']} frames, batched"
             f"{_cpu(r['offline'], 'cpu_mean_ms', 'mean, all threads')})",
             f"  composite ({r['composite']['character']})  {r['composite']['median_ms']:8.3f}",
             *([f"  composite 1024 px ({c['character']} {c['size'][0]}x{c['size'][1]})  "
                f"{c['median_ms']:8.3f}  (mean {c['mean_ms']:.3f})"]
               if (c := r.get("composite_1024", {})).get("character") else []),
             f"  analysis + composite  {r['analysis_plus_composite_median_ms']:8.3f}",
             f"  scikit-learn path: classification {r['sklearn']['classification']['median_ms']:.3f}, "
             f"total ≈ {r['sklearn']['total_median_ms_estimate']:.3f}"
             + (f"  (quick: {r['sklearn']['regions']} CR only)"
                if r["sklearn"].get("regions", r["regions"]) < r["regions"] else ""),
             f"  speed-up vs scikit-learn: classification ×{r['speedup_vs_sklearn']['classification']:.1f}, "
             f"total ×{r['speedup_vs_sklearn']['total']:.1f}",
             f"  training {'all CRs' if r['training']['regions'] > 1 else 'one CR'}: "
             f"{r['training']['seconds']:.2f} s for {r['training']['calibration_frames']} "
             f"calibration frames",
             *(f"  training all CRs at {t['frames']} frames: {t['seconds']:.2f} s, peak "
               f"{t['peak_mb']:.0f} MB traced" for t in r["training"]["scaled"])]
    if r.get("train_command"):
        t = r["train_command"]
        lines.append(f"  coart train of a {t['frames']}-frame calibration (decode, tracking, training; "
                     f"all cores): {t['seconds']:.2f} s, peak RSS "
                     + ("n/a" if t["peak_rss_mb"] is None else f"{t['peak_rss_mb']:.0f} MB"))
    if r.get("startup"):
        lines.append(f"  start-up, coart analyze of 10 frames: {r['startup']['median_s']:.2f} s wall"
                     f" (the first, folding into an empty cache: {r['startup']['first_s']:.2f} s)")
    return "\n".join(lines)
