"""One exception family for bad input: the CLI prints `str(err)` on one line and exits non-zero;
the GUI shows it in one message box. Anything else escaping is a bug."""


class CoartError(Exception):
    """Base of every user-facing error. The message names the file/segment/region at fault."""


class SourceError(CoartError):
    """A video, image folder or camera that cannot be opened or read, or has no frames."""


class LedError(CoartError):
    """The four LEDs could not be found where they were required (e.g. the neutral frame)."""


class LabelError(CoartError):
    """labels.json that is malformed or does not fit the video/template."""


class RegionError(CoartError):
    """regions.json / a CR template that is malformed or does not fit the frame."""


class TrainingError(CoartError):
    """A CR cannot be trained (no positive frames, ...) or is used untrained."""


class ProjectLoadError(CoartError):
    """A project (or character) folder that cannot be loaded: corrupt, truncated, foreign, newer."""


class ProjectSaveError(CoartError):
    """A save that failed; the previous project on disk is untouched."""


class CharacterError(CoartError):
    """A character database that is malformed or does not fit the template."""


class CancelledError(CoartError):
    """A long operation stopped because its `cancel` callback returned True."""


class RenderError(CoartError):
    """An output (video, GIF, frames, export) that cannot be written, or a render request that
    does not make sense."""
