"""The part of BENCHMARKS.md that is not measured by `benchmarks/suite.py`: hand-kept logs and other scripts' results.

    python benchmarks/written_sections.py     # rewrite that part of BENCHMARKS.md, keep suite.py's rows

BENCHMARKS.md is suite.py's measured rows (sections 1-5) followed by these sections, in this order: the
optimisation log, time to 0.8 on BlockStack (both hand-kept in benchmarks/), then every
benchmarks/results/*.md a benchmark script wrote. Edit those files, not BENCHMARKS.md: this script (and
every full suite run) rebuilds BENCHMARKS.md's tail from them.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "BENCHMARKS.md"
HAND_KEPT = ("optimisation_log.md", "block_stack_time_to_threshold.md")


def section_files(benchmarks_dir: Path = ROOT / "benchmarks") -> list[Path]:
    """The files whose text follows the measured rows, in document order."""
    return [benchmarks_dir / name for name in HAND_KEPT] + sorted((benchmarks_dir / "results").glob("*.md"))


def written_sections(benchmarks_dir: Path = ROOT / "benchmarks") -> list[str]:
    """The lines of those sections, each file preceded by a blank line."""
    lines: list[str] = []
    for path in section_files(benchmarks_dir):
        lines += ["", *path.read_text().splitlines()]
    return lines


def measured_part(document: str, benchmarks_dir: Path = ROOT / "benchmarks") -> list[str]:
    """The lines of ``document`` before its first written section (suite.py's header and rows).

    Raises:
        ValueError: the document does not contain the first written section's heading.
    """
    first_heading = section_files(benchmarks_dir)[0].read_text().splitlines()[0]
    lines = document.splitlines()
    if first_heading not in lines:
        raise ValueError(f"{first_heading!r} is not in the document: run `python benchmarks/suite.py` to rebuild it")
    measured = lines[: lines.index(first_heading)]
    while measured and not measured[-1].strip():
        measured.pop()
    return measured


def refresh(path: Path = BENCHMARKS, benchmarks_dir: Path = ROOT / "benchmarks") -> None:
    """Rewrite ``path``'s written sections from their files, keeping its measured rows."""
    lines = measured_part(path.read_text(), benchmarks_dir) + written_sections(benchmarks_dir)
    path.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    refresh()
