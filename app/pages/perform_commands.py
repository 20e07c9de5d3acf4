"""Undo commands of the Perform page: adding a recorded take, deleting one (model/takes.py).

The take is encoded (npz, with its frames) in a worker before the command exists, so pushing
it is quick; the command keeps the bytes, so redo after undo stores exactly the same take.
"""
from __future__ import annotations

from app.commands import ProjectCommand
from model.takes import TakeInfo, add_encoded_take, delete_take, restore_take


class AddTakeCommand(ProjectCommand):
    aspects = ("takes",)

    def __init__(self, project, info: TakeInfo, data: bytes):
        super().__init__(project, f"Record {info.name}")
        self.info, self.data = info, data

    def apply(self) -> None:
        add_encoded_take(self.project, self.info, self.data)

    def revert(self) -> None:
        delete_take(self.project, self.info.id)


class DeleteTakeCommand(ProjectCommand):
    aspects = ("takes",)

    def __init__(self, project, info: TakeInfo):
        super().__init__(project, f"Delete {info.name}")
        self.info = info
        self.position = 0

    def apply(self) -> None:
        self.position = delete_take(self.project, self.info.id)

    def revert(self) -> None:
        restore_take(self.project, self.info, self.position)


class SetPuppetCommand(ProjectCommand):
    """One edit of the puppet settings (smoothing, a trigger, a curve, the behaviours)."""

    aspects = ("settings",)

    def __init__(self, project, settings: dict, text: str):
        super().__init__(project, text)
        self.before = project.settings.get("puppet", {})
        self.after = settings

    def apply(self) -> None:
        self.project.set_setting("puppet", self.after)

    def revert(self) -> None:
        self.project.set_setting("puppet", self.before)
