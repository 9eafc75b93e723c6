"""One-line failure messages."""

from ideas.failures import first_line


def test_the_first_non_empty_line_or_the_type_name_within_the_limit():
    assert first_line(ValueError("\n  disk full  \nTraceback line")) == "disk full"
    assert first_line(KeyError()) == "KeyError"
    assert first_line(RuntimeError("x" * 600)) == "x" * 500
    assert first_line(RuntimeError("abcdef"), limit=3) == "abc"
