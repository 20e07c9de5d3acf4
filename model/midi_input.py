"""MIDI triggers (issue 16 §1): notes from a MIDI input port press and release the trigger
bound to "midi:<note>" (model.behaviours.Trigger; keys are stored in capitals, "MIDI:60").

`MidiTriggerInput(on_event).open()` opens the first input port mido finds (through
python-rtmidi) with a callback; every note on (velocity > 0) calls `on_event(key, True)`, every
note off (or note on with velocity 0, as many keyboards send) `on_event(key, False)`, on mido's
own thread. No backend or no device is one clear line (MidiUnavailable), never a traceback.
`open_input` is the seam the tests use: mido has no virtual ports without a MIDI system.
"""
from __future__ import annotations

from collections.abc import Callable

from model.errors import CoartError


class MidiUnavailable(CoartError):
    """No MIDI backend, or no input device."""


def midi_key(note: int) -> str:
    """The trigger key of a note, spelled as Trigger stores keys."""
    return f"MIDI:{int(note)}"


def is_midi_key(key: str) -> bool:
    return key.upper().startswith("MIDI:")


def _mido():
    try:
        import mido
    except ImportError:
        raise MidiUnavailable("MIDI: not available (install mido and python-rtmidi for MIDI "
                              "triggers)") from None
    return mido


def input_names() -> list[str]:
    """The MIDI input ports; MidiUnavailable when there is no backend."""
    mido = _mido()
    try:
        return list(mido.get_input_names())
    except Exception as err:          # rtmidi missing, or no MIDI system (no /dev/snd/seq)
        raise MidiUnavailable(f"MIDI: no backend ({str(err).splitlines()[0] if str(err) else err})") \
            from None


def note_event(message) -> tuple[str, bool] | None:
    """(trigger key, pressed) of a mido message, None for anything but a note."""
    kind = getattr(message, "type", None)
    if kind == "note_on":
        return midi_key(message.note), message.velocity > 0
    if kind == "note_off":
        return midi_key(message.note), False
    return None


class MidiTriggerInput:
    """One open MIDI input port turning notes into trigger events."""

    def __init__(self, on_event: Callable[[str, bool], None],
                 open_input: Callable | None = None, names: Callable[[], list[str]] | None = None):
        self.on_event = on_event
        self._open_input = open_input
        self._names = names or input_names
        self.port = None
        self.name: str | None = None

    def open(self, name: str | None = None) -> str:
        """Open port `name` (default: the first input found); returns its name."""
        if self._open_input is None:
            names = self._names()
            if not names:
                raise MidiUnavailable("MIDI: no input device found")
            name = name or names[0]
            opener = _mido().open_input
        else:
            name = name or "fake"
            opener = self._open_input
        try:
            self.port = opener(name, callback=self._message)
        except (OSError, IOError, ValueError, RuntimeError) as err:
            raise MidiUnavailable(f"MIDI: cannot open {name!r} ({err})") from None
        self.name = name
        return name

    def _message(self, message) -> None:
        event = note_event(message)
        if event is not None:
            self.on_event(*event)

    def close(self) -> None:
        port, self.port = self.port, None
        if port is not None:
            port.close()


def midi_line() -> str:
    """One line for the Triggers tab: the input ports found, or why there are none."""
    try:
        names = input_names()
    except MidiUnavailable as err:
        return str(err)
    return (f"MIDI: {', '.join(names)} (bind keys as midi:<note>, e.g. midi:60)" if names
            else "MIDI: no input device found (keyboard triggers only)")
