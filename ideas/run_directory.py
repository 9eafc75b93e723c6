"""A run directory belongs to one run: claimed when the run starts, locked while any process trains in it.

Two runs must never share a directory (they would overwrite each other's checkpoint and artifacts, and
``resume=<run id>`` would continue the wrong one). Every run holds an ``flock`` on ``run.lock`` while it
trains, so a second process is refused whatever the timing, and a new run is also refused a directory whose
earlier run left a checkpoint (a directory whose run died before its first checkpoint may be reused). The
operating system drops the lock when the process ends, even on SIGKILL. A run directory removed while its run
trains is noticed at the next checkpoint (:func:`check_present`), which stops the run instead of recreating the
folder without its lock, log and Hydra files.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import IO

from ideas.checkpoint import FILENAME
from ideas.hyperparameters import ConfigError
from ideas.override_quoting import resume_argument

LOCK = "run.lock"


class RunDirectoryGone(RuntimeError):
    """The run directory (or its lock) disappeared while the run was training."""


def check_present(directory: Path) -> None:
    """Raise :class:`RunDirectoryGone` unless ``directory`` still holds the run's ``run.lock``.

    Raises:
        RunDirectoryGone: the directory was removed (or emptied) while the run trained.
    """
    if not (directory / LOCK).is_file():
        raise RunDirectoryGone(
            f"the run directory {directory} was removed while the run was training ({LOCK} is gone); "
            "the run stopped without writing there, its MLflow run is marked FAILED"
        )


def in_use(directory: Path) -> bool:
    """Whether a process trains in ``directory`` now (holds the lock on its ``run.lock``)."""
    path = directory / LOCK
    if not path.is_file():
        return False
    with open(path) as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
    return False


def claim(directory: Path, resuming: bool) -> IO[str]:
    """Lock ``directory`` for this process; keep the returned file open for as long as the run trains.

    Raises:
        ConfigError: a new run's directory already holds a run, or the run to resume is training elsewhere.
    """
    path = directory / LOCK
    taken = resuming
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | (0 if resuming else os.O_EXCL), 0o644)
    except FileExistsError:
        fd = os.open(path, os.O_WRONLY)
        taken = True
    lock = os.fdopen(fd, "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        holder = path.read_text().strip() or "another process"
        what = "the run in {d} is still training" if resuming else "{d} is in use by a run that is training"
        raise ConfigError(
            f"{'resume: ' if resuming else ''}{what.format(d=directory)} (held by {holder}); "
            + ("wait for it to end or stop it" if resuming else "give this run its own with hydra.run.dir=<new dir>")
        ) from None
    if taken and not resuming and (directory / FILENAME).exists():
        lock.close()
        raise ConfigError(
            f"output directory {directory} already holds another run; give this one its own with "
            f"hydra.run.dir=<new dir>, or continue that one with {resume_argument(directory)}"
        )
    lock.truncate(0)
    lock.write(f"process {os.getpid()}\n")
    lock.flush()
    return lock
