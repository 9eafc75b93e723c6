"""A run directory belongs to one run: claimed when the run starts, locked while any process trains in it.

Two runs must never share a directory (they would overwrite each other's checkpoint and artifacts, and
``resume=<run id>`` would continue the wrong one). A new run creates ``run.lock`` exclusively, so a directory
that already holds a run is refused whatever the timing; a resumed run takes the same file's ``flock``, so a
second process cannot resume a run that is still training. The operating system drops the lock when the
process ends, even on SIGKILL.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import IO

from ideas.hyperparameters import ConfigError

LOCK = "run.lock"


def claim(directory: Path, resuming: bool) -> IO[str]:
    """Lock ``directory`` for this process; keep the returned file open for as long as the run trains.

    Raises:
        ConfigError: a new run's directory already holds a run, or the run to resume is training elsewhere.
    """
    path = directory / LOCK
    flags = os.O_WRONLY | os.O_CREAT | (0 if resuming else os.O_EXCL)
    try:
        fd = os.open(path, flags, 0o644)
    except FileExistsError:
        raise ConfigError(
            f"output directory {directory} already holds another run; give this one its own with "
            f"hydra.run.dir=<new dir>, or continue that one with resume={directory}"
        ) from None
    lock = os.fdopen(fd, "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        holder = path.read_text().strip() or "another process"
        raise ConfigError(
            f"resume: the run in {directory} is still training (held by {holder}); wait for it to end or stop it"
        ) from None
    lock.truncate(0)
    lock.write(f"process {os.getpid()}\n")
    lock.flush()
    return lock
