"""Registry of the six studio pages, in workflow order.

Each page lives in `app.pages.<key>` as the class `<Key>Page(Page)` and is imported lazily, by
name, when the window is built — so importing the registry costs nothing and each page module
is free to import the widgets it needs.
"""
from __future__ import annotations

import importlib
import importlib.util

from app.pages.base import Page

# (key, sidebar title) in the order of the artist's and technician's day (DESIGN §6).
PAGES: tuple[tuple[str, str], ...] = (
    ("capture", "Capture"),
    ("labels", "Labels"),      # before Regions: ticking a CR's muscles needs the labels
    ("regions", "Regions"),
    ("train", "Train"),
    ("character", "Character"),
    ("perform", "Perform"),
)
PAGE_KEYS: tuple[str, ...] = tuple(key for key, _ in PAGES)


def page_class(key: str) -> type[Page]:
    """The Page subclass for `key` ("capture" -> app.pages.capture.CapturePage)."""
    if key not in PAGE_KEYS:
        raise KeyError(f"unknown page {key!r}; pages are {', '.join(PAGE_KEYS)}")
    module = importlib.import_module(f"app.pages.{key}")
    return getattr(module, f"{key.capitalize()}Page")


def installed_page_keys() -> tuple[str, ...]:
    """Keys of the pages whose module exists (all six in the product; fewer while they are
    being written, so the shell stays usable)."""
    return tuple(key for key in PAGE_KEYS if importlib.util.find_spec(f"app.pages.{key}"))


def page_key(name: str) -> str:
    """A page key from a user-typed name (`--page Regions`, `--page train`)."""
    key = name.strip().lower()
    if key not in PAGE_KEYS:
        raise KeyError(f"unknown page {name!r}; pages are {', '.join(PAGE_KEYS)}")
    return key
