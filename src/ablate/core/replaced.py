"""A library function replaced for the length of a ``with`` block, where the library offers no
setting for what ablate changes (Lightning's watcher of a multi-device run's processes)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def replaced(owner, name: str, value) -> Iterator[None]:
    """``owner.name`` is ``value`` while open, and what it was after. If a release renames it,
    nothing is replaced: the library's own behaviour stays (and the test of the replacement fails)."""
    if not hasattr(owner, name):
        yield
        return
    original = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield
    finally:
        setattr(owner, name, original)
