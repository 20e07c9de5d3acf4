"""Undoable edits: every change a page makes to the project is one QUndoCommand pushed on the
window's QUndoStack (one drag = one command).

The pattern for a page's own command:

    class MovePolygonCommand(ProjectCommand):
        def __init__(self, project, region_name, old_polygon, new_polygon):
            super().__init__(project, f"Move {region_name}")
            self.region_name, self.old, self.new = region_name, old_polygon, new_polygon
        def apply(self):   self.project.template.region(self.region_name).polygon = self.new
        def revert(self):  self.project.template.region(self.region_name).polygon = self.old

    undo_stack.push(MovePolygonCommand(project, "CR5", old, new))   # push runs apply()

`apply`/`revert` call model mutators only; the base class marks the project dirty after each.
For a single value use SetValueCommand rather than a new class. Pages refresh from the undo
stack's `indexChanged` (see app.pages.base.Page), so commands never touch widgets.

A drag that pushes while it moves (live feedback) gives its commands the same `merge_id` and
`merge_key`, with a key that is new for every drag (`new_interaction_key`): consecutive pushes of
one drag merge into one undo step, and the next drag starts a new one.
"""
from __future__ import annotations

import itertools
from enum import IntEnum
from typing import Any, Callable, Hashable

import numpy as np
from PySide6.QtGui import QUndoCommand

_interaction_counter = itertools.count(1)


class MergeId(IntEnum):
    """QUndoCommand.id() values of mergeable commands; add a member for a new kind of drag."""
    NONE = -1
    SET_VALUE = 1


def new_interaction_key(*parts: Hashable) -> tuple:
    """A merge key unique to one user interaction (one drag), tagged with `parts` for reading."""
    return (*parts, next(_interaction_counter))


def mark_project_dirty(project: Any) -> None:
    """The one place the shell tells the document it has unsaved changes."""
    project.mark_dirty()


def values_equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    return bool(a == b)


class ProjectCommand(QUndoCommand):
    """Base of every undoable edit of a project: subclasses implement apply() and revert()."""

    def __init__(self, project: Any, text: str, parent: QUndoCommand | None = None):
        super().__init__(text, parent)
        self.project = project

    def apply(self) -> None:
        raise NotImplementedError(f"{type(self).__name__} must implement apply()")

    def revert(self) -> None:
        raise NotImplementedError(f"{type(self).__name__} must implement revert()")

    def redo(self) -> None:
        self.apply()
        mark_project_dirty(self.project)

    def undo(self) -> None:
        self.revert()
        mark_project_dirty(self.project)


class SetValueCommand(ProjectCommand):
    """Set one value through `setter(value)`: redo sets `new`, undo sets `old`.

    With `merge_key`, consecutive commands with the same key fold into one undo step that goes
    from the first `old` to the last `new` (for drags; see new_interaction_key). A command whose
    old and new values are equal is obsolete and never enters the history."""

    def __init__(self, project: Any, setter: Callable[[Any], None], old: Any, new: Any, text: str,
                 *, merge_key: Hashable | None = None, parent: QUndoCommand | None = None):
        super().__init__(project, text, parent)
        self.setter = setter
        self.old = old
        self.new = new
        self.merge_key = merge_key
        self.setObsolete(values_equal(old, new))

    @classmethod
    def from_getter(cls, project: Any, getter: Callable[[], Any], setter: Callable[[Any], None],
                    new: Any, text: str, **kwargs: Any) -> "SetValueCommand":
        """The same, with the old value read now from `getter()`."""
        return cls(project, setter, getter(), new, text, **kwargs)

    def apply(self) -> None:
        self.setter(self.new)

    def revert(self) -> None:
        self.setter(self.old)

    def id(self) -> int:
        return MergeId.NONE if self.merge_key is None else MergeId.SET_VALUE

    def mergeWith(self, other: QUndoCommand) -> bool:
        if not isinstance(other, SetValueCommand) or other.merge_key != self.merge_key:
            return False
        self.new = other.new
        self.setObsolete(values_equal(self.old, self.new))
        return True
