"""Undo command of the Regions page: every CR edit replaces the template by an edited copy.

A snapshot of the whole template (nine small polygons) is cheap and makes undo exact whatever
the edit was: a vertex drag, a drawn polygon, a rename, muscles, a merge or a loaded template.
The rules (a CR whose pixels or muscles change loses its model; a rename carries the model and
the labels' per-CR overrides along) are the model's: ``Project.replace_template``.
"""
from __future__ import annotations

from typing import Any

from app.commands import ProjectCommand
from model.editing import copy_template, same_template
from model.regions import Template


class TemplateEditCommand(ProjectCommand):
    """Replace project.template by `new_template` (copied); `renames` maps old CR names to new.
    A command that changes nothing is obsolete and never enters the history."""

    def __init__(self, project: Any, new_template: Template, text: str,
                 renames: dict[str, str] | None = None):
        super().__init__(project, text)
        self.renames = dict(renames or {})
        self.after = copy_template(new_template)
        self.before = project.snapshot("template", "models", "labels")
        self.setObsolete(same_template(project.template, self.after))

    def dropped_models(self) -> list[str]:
        """CRs whose trained model this edit discards (asked before it is applied)."""
        return self.project.models_dropped_by(self.after, self.renames)

    def apply(self) -> None:
        self.project.replace_template(self.after, self.renames)

    def revert(self) -> None:
        self.project.restore(self.before)
