"""Undoable edits: every change a page makes to the project is one QUndoCommand pushed on the
window's QUndoStack (one drag = one command).

The rules of an edit live in the model (``Project`` methods such as ``replace_template``,
``seed_leds``, ``replace_models``); a command only calls the method in ``apply`` and the
inverse in ``revert``, usually ``project.restore(snapshot)`` of what the edit touches:

    class MovePolygonCommand(ProjectCommand):
        def __init__(self, project, template):
            super().__init__(project, "Move CR5")
            self.before = project.snapshot("template", "models")
            self.template = template
        def apply(self):   self.project.replace_template(self.template)
        def revert(self):  self.project.restore(self.before)

    undo_stack.push(MovePolygonCommand(project, edited))   # push runs apply()

The project announces what changed (model.events) and the pages refresh from that, so commands
never touch widgets. Undoing back to a state restores that state's revision, so the document
is clean again exactly when the history is back at the saved state. For a single value use
SetValueCommand rather than a new class (``aspects`` names what it changes).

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

from model.events import ASPECTS

_interaction_counter = itertools.count(1)


class MergeId(IntEnum):
    """QUndoCommand.id() values of mergeable commands; add a member for a new kind of drag."""
    NONE = -1
    SET_VALUE = 1


def new_interaction_key(*parts: Hashable) -> tuple:
    """A merge key unique to one user interaction (one drag), tagged with `parts` for reading."""
    return (*parts, next(_interaction_counter))


def values_equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    return bool(a == b)


class ProjectCommand(QUndoCommand):
    """Base of every undoable edit of a project: subclasses implement apply() and revert().
    `aspects` (model.events) are announced after a step whose apply/revert called no
    announcing Project method (a plain setter); empty means every aspect."""

    aspects: tuple[str, ...] = ()

    def __init__(self, project: Any, text: str, parent: QUndoCommand | None = None):
        super().__init__(text, parent)
        self.project = project
        self._revision_before: int | None = None
        self._revision_after: int | None = None

    def apply(self) -> None:
        raise NotImplementedError(f"{type(self).__name__} must implement apply()")

    def revert(self) -> None:
        raise NotImplementedError(f"{type(self).__name__} must implement revert()")

    def redo(self) -> None:
        current = self.project.changes
        if self._revision_before is None:
            self._revision_before = current
        self._step(self.apply)
        if current == self._revision_before and self._revision_after is not None:
            self.project.restore_revision(self._revision_after)  # the state it had after redo
        self._revision_after = self.project.changes

    def undo(self) -> None:
        current = self.project.changes
        self._step(self.revert)
        if current == self._revision_after:
            self.project.restore_revision(self._revision_before)

    def _step(self, step) -> None:
        revision, announced = self.project.changes, self.project.events.announcements
        step()
        aspects = self.aspects or ASPECTS
        if self.project.changes == revision:  # a plain setter: the edit is announced here
            self.project.mark_dirty(*aspects)
        elif self.project.events.announcements == announced:  # changed without naming what
            self.project.events.emit(aspects)


class SetValueCommand(ProjectCommand):
    """Set one value through `setter(value)`: redo sets `new`, undo sets `old`.

    With `merge_key`, consecutive commands with the same key fold into one undo step that goes
    from the first `old` to the last `new` (for drags; see new_interaction_key). A command whose
    old and new values are equal is obsolete and never enters the history."""

    def __init__(self, project: Any, setter: Callable[[Any], None], old: Any, new: Any, text: str,
                 *, merge_key: Hashable | None = None, aspects: tuple[str, ...] = (),
                 parent: QUndoCommand | None = None):
        super().__init__(project, text, parent)
        self.aspects = tuple(aspects)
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
        self._revision_after = other._revision_after  # the document's state is the other's
        self.setObsolete(values_equal(self.old, self.new))
        if self.isObsolete() and self.project.changes == self._revision_after:
            self.project.restore_revision(self._revision_before)  # dragged back to the start
        return True
