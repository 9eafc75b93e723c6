"""BENCHMARKS.md's hand-kept and script-written sections are rebuilt from their files, never edited in place."""

from __future__ import annotations

import pytest

from tests.conftest import ROOT, load_script


def test_committed_benchmarks_end_with_exactly_the_written_sections():
    """Whatever follows suite.py's rows in the committed BENCHMARKS.md is what its source files build."""
    sections = load_script("benchmarks/written_sections.py")
    document = (ROOT / "BENCHMARKS.md").read_text()
    rebuilt = sections.measured_part(document) + sections.written_sections()
    assert document == "\n".join(rebuilt) + "\n", "run `python benchmarks/written_sections.py` and commit"


def test_refresh_replaces_the_written_sections_and_keeps_the_measured_rows(tmp_path):
    sections = load_script("benchmarks/written_sections.py")
    benchmarks_dir = tmp_path / "benchmarks"
    (benchmarks_dir / "results").mkdir(parents=True)
    for name in sections.HAND_KEPT:
        (benchmarks_dir / name).write_text(f"## {name}\n\nold text\n")
    (benchmarks_dir / "results" / "speed.md").write_text("## speed\n\n| a |\n")
    document = tmp_path / "BENCHMARKS.md"
    document.write_text("# Benchmarks\n\n## 1. rows\n\n| 1 |\n\n" + f"## {sections.HAND_KEPT[0]}\n\nstale\n")
    (benchmarks_dir / sections.HAND_KEPT[0]).write_text(f"## {sections.HAND_KEPT[0]}\n\nnew text\n")

    sections.refresh(document, benchmarks_dir)

    text = document.read_text()
    assert text.startswith("# Benchmarks\n\n## 1. rows\n\n| 1 |\n\n## optimisation_log.md\n\nnew text\n")
    assert "stale" not in text and "old text" in text  # the second hand-kept file, unchanged
    assert text.endswith("## speed\n\n| a |\n")


def test_a_document_without_the_written_sections_is_refused(tmp_path):
    sections = load_script("benchmarks/written_sections.py")
    document = tmp_path / "BENCHMARKS.md"
    document.write_text("# Benchmarks\n\nsomething else\n")
    with pytest.raises(ValueError, match=r"suite\.py"):
        sections.refresh(document)
    assert document.read_text() == "# Benchmarks\n\nsomething else\n"
