"""Where the standalone benchmark scripts put their tables: printed, and written to benchmarks/results/<name>.md."""

from __future__ import annotations

import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def publish(name: str, lines: list[str], folder: Path = RESULTS) -> Path:
    """Print the table's lines and write them to `folder/<name>.md`; returns the file written."""
    text = "\n".join(lines)
    print(text)
    sys.stdout.flush()
    out = folder / f"{name}.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")
    return out
