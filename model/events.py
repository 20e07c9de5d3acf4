"""Change notifications of the project document (plain callbacks, no Qt).

A view subscribes with ``project.events.connect(callback)``; after each edit the document calls
``callback(aspects)`` with the frozenset of what changed, out of ``ASPECTS``. An empty set says
only that the unsaved-changes state moved (a save, an undo back to the saved state).
"""
from __future__ import annotations

from typing import Callable

TEMPLATE, LABELS, MODELS, LEDS, VIDEO, SETTINGS, CHARACTERS, TAKES = (
    "template", "labels", "models", "leds", "video", "settings", "characters", "takes")
ASPECTS: frozenset[str] = frozenset(
    (TEMPLATE, LABELS, MODELS, LEDS, VIDEO, SETTINGS, CHARACTERS, TAKES))

Observer = Callable[[frozenset], None]


class DocumentEvents:
    """The observers of one document; each is called in subscription order."""

    def __init__(self) -> None:
        self._observers: list[Observer] = []
        self.announcements = 0   # emits that named an aspect (an editor checks one happened)

    def connect(self, observer: Observer) -> None:
        if observer not in self._observers:
            self._observers.append(observer)

    def disconnect(self, observer: Observer) -> None:
        if observer in self._observers:
            self._observers.remove(observer)

    def emit(self, aspects) -> None:
        unknown = set(aspects) - ASPECTS
        if unknown:
            raise ValueError(f"unknown document aspect(s) {', '.join(sorted(unknown))}")
        changed = frozenset(aspects)
        if changed:
            self.announcements += 1
        for observer in list(self._observers):
            observer(changed)
