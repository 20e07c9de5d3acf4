"""Undo commands of the Regions page: every CR edit replaces the template by an edited copy.

A snapshot of the whole template (nine small polygons) is cheap and makes undo exact whatever
the edit was: a vertex drag, a drawn polygon, a rename, muscles, a merge or a loaded template.
A CR whose pixels or muscles change loses its trained model (it was trained on other pixels);
undo gives the model back. A rename carries the model and the labels' per-CR overrides along.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from app.commands import ProjectCommand
from model.labels import Labels
from model.regions import Region, Template
from model.training import RegionModel


def copy_region(region: Region, *, name: str | None = None) -> Region:
    return Region(region.name if name is None else name, tuple(region.muscles),
                  np.array(region.polygon, dtype=np.float64, copy=True))


def copy_template(template: Template) -> Template:
    return Template(tuple(template.frame_size), [copy_region(r) for r in template.regions])


def copy_labels(labels: Labels | None) -> Labels | None:
    if labels is None:
        return None
    return Labels.from_dict(labels.to_dict())


def same_region(a: Region, b: Region) -> bool:
    """Same name, muscles and vertices."""
    return (a.name == b.name and a.muscles == b.muscles and a.polygon.shape == b.polygon.shape
            and bool(np.array_equal(a.polygon, b.polygon)))


def same_template(a: Template, b: Template) -> bool:
    return (tuple(a.frame_size) == tuple(b.frame_size) and len(a.regions) == len(b.regions)
            and all(same_region(x, y) for x, y in zip(a.regions, b.regions)))


def surviving_models(old: Template, new: Template, models: dict[str, RegionModel],
                     renames: dict[str, str]) -> dict[str, RegionModel]:
    """The models still valid after `old` -> `new`: a CR keeps its model when its polygon and
    muscles are unchanged (under its new name when renamed)."""
    old_by_name = {r.name: r for r in old.regions}
    previous_name = {new_name: old_name for old_name, new_name in renames.items()}
    kept = {}
    for region in new.regions:
        source = previous_name.get(region.name, region.name)
        before = old_by_name.get(source)
        if before is None or source not in models:
            continue
        if same_region(copy_region(before, name=region.name), region):
            kept[region.name] = models[source]
    return kept


def renamed_labels(labels: Labels | None, renames: dict[str, str]) -> Labels | None:
    """`labels` with every per-CR override naming a renamed CR updated."""
    labels = copy_labels(labels)
    if labels is None or not renames:
        return labels
    for segment in labels.segments:
        if segment.regions is not None:
            segment.regions = tuple(renames.get(name, name) for name in segment.regions)
    return labels


class TemplateEditCommand(ProjectCommand):
    """Replace project.template by `new_template` (copied); `renames` maps old CR names to new.
    A command that changes nothing is obsolete and never enters the history."""

    def __init__(self, project: Any, new_template: Template, text: str,
                 renames: dict[str, str] | None = None):
        super().__init__(project, text)
        renames = dict(renames or {})
        self.before = copy_template(project.template)
        self.after = copy_template(new_template)
        self.models_before = dict(project.models)
        self.models_after = surviving_models(self.before, self.after, project.models, renames)
        self.labels_before = copy_labels(project.labels)
        self.labels_after = renamed_labels(project.labels, renames)
        self.changes_labels = bool(renames)
        self.setObsolete(same_template(self.before, self.after))

    def dropped_models(self) -> list[str]:
        """CRs whose trained model this edit discards."""
        kept = {id(model) for model in self.models_after.values()}
        return sorted(name for name, model in self.models_before.items() if id(model) not in kept)

    def apply(self) -> None:
        self._set(self.after, self.models_after, self.labels_after)

    def revert(self) -> None:
        self._set(self.before, self.models_before, self.labels_before)

    def _set(self, template: Template, models: dict[str, RegionModel],
             labels: Labels | None) -> None:
        self.project.template = copy_template(template)
        self.project.models.clear()
        self.project.models.update(models)
        if self.changes_labels:
            self.project.labels = copy_labels(labels)
