"""The pure rules of editing a project, shared by the Project's editing methods (and through
them by the studio's undo commands, the CLI and scripts).

- A CR keeps its trained model only while its polygon and muscles are unchanged: a moved
  polygon drops its own model and no other; a rename carries the model, its cross-validation
  report and the labels' per-CR overrides to the new name.
- Snapshots (``snapshot``/``restore`` on the Project) are the generic inverse of any edit.
"""
from __future__ import annotations

import numpy as np

from model.labels import Labels
from model.regions import Region, Template


def copy_region(region: Region, *, name: str | None = None) -> Region:
    return Region(region.name if name is None else name, tuple(region.muscles),
                  np.array(region.polygon, dtype=np.float64, copy=True), region.combinations)


def copy_template(template: Template) -> Template:
    return Template(tuple(template.frame_size), [copy_region(r) for r in template.regions])


def copy_labels(labels: Labels | None) -> Labels | None:
    return None if labels is None else Labels.from_dict(labels.to_dict())


def labels_equal(a: Labels | None, b: Labels | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.to_dict() == b.to_dict()


def same_region(a: Region, b: Region) -> bool:
    """Same name, muscles, combinations (pseudo-muscles) and vertices."""
    return (a.name == b.name and tuple(a.muscles) == tuple(b.muscles)
            and tuple(a.combinations) == tuple(b.combinations)
            and a.polygon.shape == b.polygon.shape
            and bool(np.array_equal(a.polygon, b.polygon)))


def same_template(a: Template, b: Template) -> bool:
    return (tuple(a.frame_size) == tuple(b.frame_size) and len(a.regions) == len(b.regions)
            and all(same_region(x, y) for x, y in zip(a.regions, b.regions)))


def surviving_names(old: Template, new: Template, trained, renames: dict[str, str]
                    ) -> dict[str, str]:
    """new CR name -> old CR name, for the CRs of `new` whose model (trained under the old
    name, one of `trained`) is still valid: same polygon and muscles (a rename alone keeps it)."""
    old_by_name = {r.name: r for r in old.regions}
    previous_name = {new_name: old_name for old_name, new_name in renames.items()}
    kept = {}
    for region in new.regions:
        source = previous_name.get(region.name, region.name)
        before = old_by_name.get(source)
        if before is not None and source in trained and same_region(
                copy_region(before, name=region.name), region):
            kept[region.name] = source
    return kept


def renamed_labels(labels: Labels | None, renames: dict[str, str]) -> Labels | None:
    """A copy of `labels` with every per-CR override naming a renamed CR updated."""
    labels = copy_labels(labels)
    if labels is None or not renames:
        return labels
    for segment in labels.segments:
        if segment.regions is not None:
            segment.regions = tuple(renames.get(name, name) for name in segment.regions)
    return labels
