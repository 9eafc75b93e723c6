"""Paths written into command lines the user is told to type: quoted for Hydra's override grammar and the shell.

Light on purpose (no torch, no Hydra): the command line's checks and the study launcher use it.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

PLAIN = re.compile(r"[\w./+:@%-]+", flags=re.ASCII)  # needs no quotes in Hydra's grammar or the shell
SHELL_SPECIAL = set('"$`\\!')


def hydra_quoted(value: str) -> str:
    """``value`` as a quoted string of Hydra's override grammar (any characters, quotes escaped)."""
    return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"


def resume_argument(directory: Path) -> str:
    """``resume=<directory>`` as it must be typed in a shell: as is for a plain path, else quoted for Hydra's
    grammar (spaces, accents, quotes, ``=``) and then for the shell (in double quotes where they suffice)."""
    text = str(directory)
    if PLAIN.fullmatch(text):
        return f"resume={text}"
    argument = f"resume={hydra_quoted(text)}"
    return f'"{argument}"' if not SHELL_SPECIAL & set(argument) else shlex.quote(argument)
