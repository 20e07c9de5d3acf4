"""Perform page, the triggers: bound keys and MIDI notes fire the puppet's triggers in the
live thread. A mixin of PerformPage (it works on the page's own attributes)."""
from __future__ import annotations

from PySide6.QtCore import QObject, Signal, Slot


class _MidiBridge(QObject):
    """Carries MIDI note events from mido's thread to the page (a queued signal)."""
    event = Signal(str, bool)


class PerformTriggers:
    """Trigger keys and MIDI input (mixed into PerformPage)."""

    def keyPressEvent(self, event) -> None:  # noqa: N802
        if not self._trigger_key(event, True):
            super().keyPressEvent(event)

    def keyReleaseEvent(self, event) -> None:  # noqa: N802
        if not self._trigger_key(event, False):
            super().keyReleaseEvent(event)

    def _trigger_key(self, event, pressed: bool) -> bool:
        """A bound trigger key: sent to the live thread (auto-repeats ignored); True if bound."""
        if self.project is None:
            return False
        from PySide6.QtGui import QKeySequence
        key = QKeySequence(event.key()).toString().upper()
        from model.behaviours import Trigger
        bound = any(Trigger.from_dict(t).key == key
                    for t in self.project.settings.get("puppet", {}).get("triggers", []))
        if not bound:
            return False
        if not event.isAutoRepeat():
            self.apply_trigger(key, pressed)
        return True

    @Slot(str, bool)
    def apply_trigger(self, key: str, pressed: bool) -> None:
        """A trigger key (keyboard or "MIDI:<note>") went down / up."""
        self.pressed_triggers = (self.pressed_triggers | {key}) if pressed else (
            self.pressed_triggers - {key})
        if self.live is not None:
            self.live.trigger(key, pressed)

    def _bound_midi(self) -> bool:
        from model.midi_input import is_midi_key
        triggers = self.project.settings.get("puppet", {}).get("triggers", [])
        return any(is_midi_key(str(t.get("key", ""))) for t in triggers if isinstance(t, dict))

    def _open_midi(self) -> None:
        """While playing with a MIDI trigger bound: notes from the first MIDI input fire it
        (no backend or device: the Triggers tab's line says so)."""
        from model.midi_input import MidiTriggerInput, MidiUnavailable
        if self.midi is not None or not self._bound_midi():
            return
        midi = MidiTriggerInput(self._midi_bridge.event.emit, open_input=self._midi_opener)
        try:
            name = midi.open()
        except MidiUnavailable as err:
            self.puppet_panel.midi_label.setText(str(err))
            return
        self.midi = midi
        self.puppet_panel.midi_label.setText(f"MIDI: listening on {name}")

    def _close_midi(self) -> None:
        midi, self.midi = self.midi, None
        if midi is not None:
            midi.close()
