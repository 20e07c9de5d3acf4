"""The engine facade of a project: training, validating and analysing with its settings.

``ProjectEngine`` is a part of ``model.project.Project`` (a mixin): it builds the engine's
objects from the document (the training video, the pose normaliser, the registrar, the
Analyzer) and hands trained models back through the rule method ``Project.replace_models``.
The training itself is the one training service, model/trainer.py; the descriptor and the
classifiers are model/training.py; registration is model/registration.py.
"""
from __future__ import annotations

from typing import Callable

from model.errors import LedError, TrainingError
from model.project_format import REPORTS_KEY, TRAINED_ON_KEY
from model.registration import registrar_for
from model.training import METHODS

Progress = Callable[[float, str], None] | None
Cancel = Callable[[], bool] | None


class ProjectEngine:
    """What the engine does with a project (a part of model.project.Project)."""

    def training_source(self):
        from model.frames import open_source
        return open_source(self.video_path(), working_size=tuple(self.template.frame_size))

    def untrained_regions(self) -> list[str]:
        return [n for n in self.template.names() if n not in self.models]

    def _check_trainable(self, regions) -> None:
        if self.labels is None:
            raise TrainingError("the project has no labels yet: label the calibration video first")
        if self.led_reference is None:
            raise LedError("the project has no LED reference (LEDs of the neutral frame)")
        unknown = sorted(set(regions or []) - set(self.template.names()))
        if unknown:
            raise TrainingError(f"unknown region(s) {', '.join(unknown)}; the template has "
                                f"{', '.join(self.template.names())}")

    def _training_normaliser(self):
        from model.warp import PoseNormaliser
        return PoseNormaliser(self.led_reference, tuple(self.template.frame_size),
                              int(self.settings["laplacian_ksize"]), roi=self.template.union_bbox())

    def training_data(self, regions=None, *, progress: Progress = None, cancel: Cancel = None):
        """Per CR, the descriptor vectors and labels of its training frames
        (model.training.TrainingData), e.g. for cross_validate()."""
        from model.training import collect_training_data
        self._check_trainable(regions)
        source = self.training_source()
        try:
            self.labels.check(len(source), self.template)
            return collect_training_data(source, self.template, self.labels,
                                         self._training_normaliser(), regions,
                                         led_params=self.led_params, led_seeds=self.led_seeds(),
                                         registrar=registrar_for(self),
                                         progress=progress, cancel=cancel)
        finally:
            source.close()

    def train(self, method: str | None = None, regions=None, *, validate: bool = False,
              progress: Progress = None, cancel: Cancel = None):
        """Train every CR (or those named in ``regions``) and keep the models (and, with
        ``validate``, their cross-validation reports). A CR that cannot be trained does not
        stop the others: the returned model.trainer.TrainingOutcome lists it in ``failures``."""
        from model.trainer import TrainingInputs, train_regions
        method = method or self.settings["method"]
        if method not in METHODS:
            raise TrainingError(f"unknown training method {method!r} (use {', '.join(METHODS)})")
        self._check_trainable(regions)
        outcome = train_regions(TrainingInputs.from_project(self), method, regions,
                                validate=validate, progress=progress, cancel=cancel)
        if outcome.models:
            self.replace_models(outcome.models, outcome.reports,
                                {name: outcome.inputs.record(name) for name in outcome.models})
        return outcome

    def validate(self, regions=None, *, progress: Progress = None, cancel: Cancel = None) -> dict:
        """Leave-one-take-out cross-validation of every trained CR (or those named), with each
        model's own method; the reports are kept in the project (``extra["train_reports"]``)."""
        from model.training import validation_report
        names = [n for n in (regions or self.template.names()) if n in self.models]
        data = self.training_data(names, progress=progress and (lambda f, t: progress(0.5 * f, t)),
                                  cancel=cancel)
        reports = dict(self.extra.get(REPORTS_KEY) or {})
        for j, name in enumerate(names):
            if progress is not None:
                progress(0.5 + 0.5 * j / max(len(names), 1), f"cross-validating {name}")
            reports[name] = validation_report(data[name], self.models[name].method, cancel=cancel)
        self.extra[REPORTS_KEY] = reports
        self.mark_dirty("models")
        return {n: reports[n] for n in names}

    def stale_regions(self) -> dict[str, str]:
        """{CR: what changed since its model was trained} for the CRs whose model was trained
        on other labels, polygon, registration or descriptor than the project's now (models
        without a record of what they were trained on count as fresh)."""
        from model.trainer import changed_since, training_records
        records = self.extra.get(TRAINED_ON_KEY) or {}
        names = [n for n in self.template.names()
                 if n in self.models and isinstance(records.get(n), dict)]
        current = training_records(
            self.template, self.labels, names, led_params=self.led_params,
            led_reference=self.led_reference, led_seeds=self.led_seeds(),
            laplacian_ksize=int(self.settings["laplacian_ksize"]),
            registration=self.settings.get("registration", "leds"))
        stale = {}
        for name in names:
            changed = changed_since(records[name], current[name])
            if changed:
                stale[name] = ", ".join(changed)
        return stale

    def training_summary(self) -> dict[str, str]:
        """One line per CR: how it is trained, or why it is not."""
        summary = {}
        for name in self.template.names():
            model = self.models.get(name)
            if model is not None:
                summary[name] = (f"{model.method}, {model.signatures.shape[1]} components, "
                                 f"{len(model.muscle)} training frames")
            elif name in self.damaged_regions:
                summary[name] = "stored model damaged: retrain"
            else:
                summary[name] = "untrained"
        return summary

    def analyzer(self, *, session: bool = False):
        """The project's Analyzer; `session`: the video to analyse is the session video, whose
        frames the technician's seeds refer to (model.registration.is_session_video)."""
        from model.analysis import Analyzer
        untrained = self.untrained_regions()
        if untrained:
            damaged = [n for n in untrained if n in self.damaged_regions]
            files = [p for p in self.problems if "models/" in p][:1]
            note = (f" (stored model damaged: {'; '.join([', '.join(damaged)] + files)})"
                    if damaged else "")
            raise TrainingError(f"{self.path or 'project'}: untrained CR"
                                f"{'s' if len(untrained) > 1 else ''}: {', '.join(untrained)}"
                                f"{note}; train before analysing")
        if self.led_reference is None:
            raise LedError("the project has no LED reference (LEDs of the neutral frame)")
        return Analyzer.from_project(self, session=session)

