"""Undo command of the Labels page: every label edit replaces project.labels by an edited copy.

Labels are a few hundred small segments, so a snapshot per edit is cheap and makes undo exact
whatever the edit was (an edge drag, a new phase, a per-CR override, an accepted proposal).
"""
from __future__ import annotations

from typing import Any

from app.commands import ProjectCommand
from model.editing import copy_labels, labels_equal
from model.labels import Labels


class LabelsEditCommand(ProjectCommand):
    """Set project.labels to a copy of `new_labels` (None = no labels); undo sets the copy taken
    when the command was made. A command that changes nothing never enters the history."""

    def __init__(self, project: Any, new_labels: Labels | None, text: str):
        super().__init__(project, text)
        self.before = copy_labels(project.labels)
        self.after = copy_labels(new_labels)
        self.setObsolete(labels_equal(self.before, self.after))

    def apply(self) -> None:
        self.project.set_labels(self.after)

    def revert(self) -> None:
        self.project.set_labels(self.before)
