"""One rule for the names a user gives things (regions, muscles, characters, takes).

Names end up in file names, folder names and CSV headers, so they are identifiers: letters,
digits, ``_ - .``, not starting with a dot or a dash, at most 64 characters, and not a name
Windows reserves for a device (CON, NUL, COM1, ... also with an extension: ``nul.txt``).
A name never holds a slash, a space, a control character, ``..`` alone, or an empty string, so it
can never become a path outside the folder it is stored in.
"""
from __future__ import annotations

import re

from model.errors import CoartError

MAX_NAME_LENGTH = 64
_NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")
_WINDOWS_RESERVED = frozenset(
    ["CON", "PRN", "AUX", "NUL", "CONIN$", "CONOUT$"]
    + [f"{device}{n}" for device in ("COM", "LPT") for n in "123456789¹²³"])


class InvalidNameError(CoartError):
    """A region, muscle, character or take name that is not an identifier."""


def name_problem(kind: str, name: object) -> str | None:
    """Why `name` is not a valid `kind` name (one line naming it), or None when it is valid."""
    if not isinstance(name, str):
        return f"{kind} name must be text, got {type(name).__name__}"
    shown = repr(name if len(name) <= 80 else name[:80] + "...")
    rule = f"letters, digits, _ - . only, at most {MAX_NAME_LENGTH} characters"
    if not name:
        return f"{kind} name is empty ({rule})"
    if len(name) > MAX_NAME_LENGTH:
        return f"{kind} name {shown} is {len(name)} characters long; at most {MAX_NAME_LENGTH}"
    if name.startswith("."):
        return f"{kind} name {shown} starts with a dot ({rule}, not starting with a dot)"
    if not _NAME_RE.fullmatch(name):
        return f"{kind} name {shown} is not an identifier ({rule}, starting with a letter, digit or _)"
    if name.endswith("."):
        return f"{kind} name {shown} ends with a dot (Windows cannot store it)"
    if name.split(".")[0].upper() in _WINDOWS_RESERVED:
        return f"{kind} name {shown} is reserved for a device on Windows"
    return None


def is_valid_name(name: object) -> bool:
    return name_problem("", name) is None


def check_name(kind: str, name: object) -> str:
    """`name` itself when it is a valid `kind` name ("region", "character", "take", ...);
    InvalidNameError with one line naming it otherwise."""
    problem = name_problem(kind, name)
    if problem is not None:
        raise InvalidNameError(problem)
    return name
