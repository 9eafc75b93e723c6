"""How a failure is told in one line (the first line of an exception's message), and training's own failure."""

from __future__ import annotations


def first_line(exc: BaseException, limit: int = 500) -> str:
    """The first non-empty line of ``exc``'s message (at most ``limit`` characters), or its type's name."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return (lines[0] if lines else type(exc).__name__)[:limit]


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became NaN or infinite."""
