"""The resume= hints a run prints can be pasted into a shell as they are, whatever the directory is called."""

import subprocess
from pathlib import Path

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser

from ideas.override_quoting import resume_argument


@pytest.mark.parametrize("directory", ["/tmp/runs/a-1", "/tmp/my runs/été", "/tmp/it's", "/tmp/a$b", "/tmp/x=1,y"])
def test_the_hint_through_the_shell_and_hydra_gives_the_directory_back(directory):
    hint = resume_argument(Path(directory))
    echoed = subprocess.run(["bash", "-c", f"printf '%s\\n' {hint}"], capture_output=True, text=True)
    (word,) = echoed.stdout.splitlines()
    override = OverridesParser.create().parse_override(word)
    assert override.key_or_group == "resume" and override.value() == directory
    assert (hint == f"resume={directory}") == (directory == "/tmp/runs/a-1")  # plain paths stay plain
