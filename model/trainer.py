"""The one training service (studio, scripting API and CLI): every CR that can be trained is
trained, each one that cannot is reported with the reason, and the others go on.

The LEDs of the calibration video are tracked once for all the CRs being trained (through the
technician's seeds); then, per CR, the model is fitted and, with ``validate``, cross-validated
leaving one take out. ``TrainingInputs`` is a copy of what training reads from the project,
taken when training starts, so edits made meanwhile neither disturb a background run nor go
unnoticed (``fingerprint``).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from model.errors import CancelledError, LedError, TrainingError
from model.labels import Labels
from model.leds import LedParams
from model.regions import Template
from model.registration import registrar_for
from model.training import METHODS, RegionModel, collect_training_data, train_region, \
    validation_report

# Share of a CR's progress for each stage: tracking (shared by all CRs), fitting, validating.
TRACKING_SHARE, FITTING_SHARE = 0.3, 0.2

RegionProgress = Callable[[str, float, str], None]


@dataclass(frozen=True)
class TrainingInputs:
    video: Path
    template: Template
    labels: Labels
    led_params: LedParams
    led_reference: np.ndarray
    laplacian_ksize: int
    led_seeds: dict
    registrar: Any = None   # model.registration: the project's method and seeds (LEDs if None)
    registration: str = "leds"

    @classmethod
    def from_project(cls, project: Any) -> "TrainingInputs":
        if project.labels is None:
            raise TrainingError("the project has no labels yet: label the calibration video first")
        if project.led_reference is None:
            raise LedError("the project has no LED reference (LEDs of the neutral frame): seed "
                           "them on the Capture page")
        return cls(Path(project.video_path()), Template.from_dict(project.template.to_dict()),
                   Labels.from_dict(project.labels.to_dict()),
                   LedParams.from_dict(project.led_params.to_dict()),
                   np.array(project.led_reference, np.float64),
                   int(project.settings["laplacian_ksize"]), project.led_seeds(),
                   registrar_for(project), project.settings.get("registration", "leds"))

    def fingerprint(self) -> str:
        return json.dumps({"video": str(self.video), "template": self.template.to_dict(),
                           "labels": self.labels.to_dict(), "leds": self.led_params.to_dict(),
                           "reference": self.led_reference.tolist(),
                           "ksize": self.laplacian_ksize, "registration": self.registration,
                           "seeds": {str(f): p.tolist() for f, p in self.led_seeds.items()}},
                          sort_keys=True, default=lambda o: np.asarray(o).tolist())


    def record(self, name: str) -> dict[str, str]:
        """What CR `name` was trained on, as digests (kept with its model: Project.stale_regions)."""
        return training_record(self.template, self.labels, name, led_params=self.led_params,
                               led_reference=self.led_reference, led_seeds=self.led_seeds,
                               laplacian_ksize=self.laplacian_ksize,
                               registration=self.registration)


# What a model's record covers, and how a change of each part is named (Train, the sidebar).
STALE_REASONS = {"labels": "labels changed", "region": "region changed",
                 "registration": "LED registration changed",
                 "descriptor": "descriptor settings changed"}


def _digest(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, default=lambda o: np.asarray(o).tolist())
    return hashlib.sha1(text.encode("utf-8")).hexdigest()[:16]


def training_record(template: Template, labels: Labels | None, name: str, *, led_params: Any,
                    led_reference: Any, led_seeds: dict, laplacian_ksize: int,
                    registration: str) -> dict[str, str]:
    """Digests of the parts of the project CR `name`'s training reads: the segments that apply
    to it (per-CR overrides without their names, so a rename keeps the model fresh), its
    polygon and muscles, the registration, the descriptor."""
    return training_records(template, labels, [name], led_params=led_params,
                            led_reference=led_reference, led_seeds=led_seeds,
                            laplacian_ksize=laplacian_ksize, registration=registration)[name]


def training_records(template: Template, labels: Labels | None, names, *, led_params: Any,
                     led_reference: Any, led_seeds: dict, laplacian_ksize: int,
                     registration: str) -> dict[str, dict[str, str]]:
    """training_record of each CR in `names`, the parts they share digested once (the
    sidebar's badges ask for every CR after each edit)."""
    shared = {
        "registration": _digest({
            "leds": None if led_params is None else led_params.to_dict(),
            "reference": None if led_reference is None else np.asarray(led_reference).tolist(),
            "seeds": {str(f): np.asarray(p).tolist() for f, p in (led_seeds or {}).items()},
            "method": registration}),
        "descriptor": _digest({"ksize": int(laplacian_ksize)}),
    }
    label_digests: dict[tuple[int, ...], str] = {}
    records = {}
    for name in names:
        region = template.region(name)
        applying = () if labels is None else tuple(
            i for i, s in enumerate(labels.segments) if s.regions is None or name in s.regions)
        if applying not in label_digests:
            segments = [] if labels is None else [
                {"gesture": s.gesture, "phase": s.phase, "start": s.start, "end": s.end}
                for s in (labels.segments[i] for i in applying)]
            label_digests[applying] = _digest(
                {"neutral": None if labels is None else labels.neutral_frame,
                 "segments": segments})
        records[name] = {
            "labels": label_digests[applying],
            "region": _digest({"polygon": region.polygon, "muscles": list(region.muscles),
                               "frame_size": list(template.frame_size),
                               # only with pseudo-muscles: older records stay fresh
                               **({"combinations": list(region.combinations)}
                                  if region.combinations else {})}),
            **shared,
        }
    return records


def changed_since(record: dict, current: dict) -> list[str]:
    """How `current` differs from a model's `record`, in words (empty: the model is fresh)."""
    return [why for part, why in STALE_REASONS.items()
            if part in record and record[part] != current.get(part)]


@dataclass
class TrainingOutcome:
    method: str
    inputs: TrainingInputs
    models: dict[str, RegionModel] = field(default_factory=dict)
    reports: dict[str, dict] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)   # CR -> why it was not trained

    def failure_lines(self) -> list[str]:
        return [f"{name}: not trained: {why}" for name, why in self.failures.items()]


def train_regions(inputs: TrainingInputs, method: str, regions: list[str] | None = None, *,
                  validate: bool = True, on_region: RegionProgress | None = None,
                  progress: Callable[[float, str], None] | None = None,
                  cancel: Callable[[], bool] | None = None) -> TrainingOutcome:
    """Fit (and cross-validate) every CR in `regions` (all when None); a CR that cannot be
    trained is listed in `failures` and the others go on. `on_region(name, fraction, text)`
    reports each CR's own progress."""
    from model.frames import open_source
    from model.warp import PoseNormaliser

    if method not in METHODS:
        raise TrainingError(f"unknown training method {method!r} (use {', '.join(METHODS)})")
    names = list(regions or inputs.template.names())
    unknown = sorted(set(names) - set(inputs.template.names()))
    if unknown:
        raise TrainingError(f"unknown region(s) {', '.join(unknown)}; the template has "
                            f"{', '.join(inputs.template.names())}")
    report = on_region or (lambda name, fraction, text: None)
    source = open_source(inputs.video, working_size=tuple(inputs.template.frame_size))
    try:
        inputs.labels.check(len(source), inputs.template)
        normaliser = PoseNormaliser(inputs.led_reference, tuple(inputs.template.frame_size),
                                    inputs.laplacian_ksize, roi=inputs.template.union_bbox())

        def tracking(fraction: float, text: str) -> None:  # collection reports 0 .. 0.5
            share = min(1.0, 2 * fraction)
            if progress is not None:
                progress(share * TRACKING_SHARE, text)
            for name in names:
                report(name, share * TRACKING_SHARE, "tracking LEDs")

        if inputs.registrar is not None:
            inputs.registrar.reset()   # a second run starts from frame 0 again
        data = collect_training_data(source, inputs.template, inputs.labels, normaliser, names,
                                     led_params=inputs.led_params, led_seeds=inputs.led_seeds,
                                     registrar=inputs.registrar, progress=tracking, cancel=cancel)
    finally:
        source.close()
    outcome = TrainingOutcome(method, inputs)
    for j, name in enumerate(names):
        # Each CR's vectors are dropped once it is done: the peak memory is the collection's,
        # not the collection's plus every CR's cross-validation copies.
        d = data.pop(name)
        _check(cancel)
        if not (d.muscle >= 0).any():
            lost = f" ({d.lost} of its frames lost their LEDs)" if d.lost else ""
            outcome.failures[name] = f"no positive frames to train on{lost}"
            report(name, 1.0, "not trained")
            continue
        report(name, TRACKING_SHARE, "fitting")
        try:
            outcome.models[name] = train_region(
                name, d.X, d.muscle, d.intensity, d.take, method, pixel_index=d.pixel_index,
                laplacian_ksize=d.laplacian_ksize, blur=d.blur, feather_width=d.feather_width,
                combinations=d.combinations)
        except TrainingError as err:
            outcome.failures[name] = str(err)
            report(name, 1.0, "not trained")
            continue
        _check(cancel)
        if validate:
            report(name, TRACKING_SHARE + FITTING_SHARE, "cross-validating")
            outcome.reports[name] = validation_report(d, method, cancel=cancel)
        report(name, 1.0, "done")
        if progress is not None:
            progress(TRACKING_SHARE + (1 - TRACKING_SHARE) * (j + 1) / len(names), f"{name} done")
    return outcome


def _check(cancel: Callable[[], bool] | None) -> None:
    if cancel is not None and cancel():
        raise CancelledError("training cancelled")
