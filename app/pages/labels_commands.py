"""Undo command of the Labels page: every label edit replaces project.labels by an edited copy.

Labels are a few hundred small segments, so a snapshot per edit is cheap and makes undo exact
whatever the edit was (an edge drag, a new phase, a per-CR override, an accepted proposal).
"""
from __future__ import annotations

from typing import Any

from app.commands import ProjectCommand
from app.pages.regions_commands import copy_labels
from model.labels import Labels


def labels_equal(a: Labels | None, b: Labels | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.to_dict() == b.to_dict()


class LabelsEditCommand(ProjectCommand):
    """Set project.labels to a copy of `new_labels` (None = no labels); undo sets the copy taken
    when the command was made. A command that changes nothing never enters the history."""

    def __init__(self, project: Any, new_labels: Labels | None, text: str):
        super().__init__(project, text)
        self.before = copy_labels(project.labels)
        self.after = copy_labels(new_labels)
        self.setObsolete(labels_equal(self.before, self.after))

    def apply(self) -> None:
        self.project.labels = copy_labels(self.after)

    def revert(self) -> None:
        self.project.labels = copy_labels(self.before)
