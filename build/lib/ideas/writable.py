"""Whether a folder that may not exist yet could be created and written: one check for every path a run writes."""

from __future__ import annotations

import tempfile
from pathlib import Path


def nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (absolute)."""
    existing = path.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    return existing


def unwritable_ancestor(folder: Path) -> Path | None:
    """The existing ancestor of ``folder`` (or ``folder`` itself) that blocks creating it, else None.

    The check writes a temporary file there: ``os.access`` says yes to root even on read-only or
    pseudo file systems such as ``/proc``.
    """
    existing = nearest_existing(folder)
    if not existing.is_dir():
        return existing
    try:
        with tempfile.TemporaryFile(dir=existing):
            return None
    except OSError:
        return existing
