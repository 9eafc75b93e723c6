"""``python experiment/train.py …`` for the tests, in processes forked from one that imported the heavy libraries.

A tiny run costs ~11 s of CPU as a fresh interpreter, most of it importing torch (and its compiler stack, which
the optimisers load), MLflow, Hydra, MuJoCo and matplotlib. :func:`run` starts the script instead in a child of
a multiprocessing fork server that imported them once (per test process): the child is a new process, as with
``subprocess``, with its own working directory, environment, argv and output files; it runs the script as
``__main__``, ends with the interpreter's exit status for ``SystemExit`` and uncaught exceptions, and runs the exit
handlers (MLflow ends a forgotten run there). Tests of what a fresh interpreter does (the fast refusals before
those imports, signals and their exit statuses) start one of their own.
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing
import os
import runpy
import subprocess
import sys
import tempfile
import traceback
from collections.abc import Iterator, Mapping, Sequence
from multiprocessing import forkserver
from pathlib import Path

PRELOAD = [
    "torch",
    "torch._dynamo",
    "mlflow",
    "hydra",
    "gymnasium_robotics",
    "matplotlib.pyplot",
    "ideas.train",
    "ideas.runner",
    "ideas.algorithms.sac",
    "ideas.algorithms.variance_sac",
]
ENVIRONMENT = dict(os.environ)  # as the test process started: the server imports under it, whatever a test changed
_context: multiprocessing.context.ForkServerContext | None = None


def _fork_server() -> multiprocessing.context.ForkServerContext:
    global _context
    if _context is None:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(PRELOAD)
        with _environment(ENVIRONMENT):
            forkserver.ensure_running()
        _context = context
    return _context


@contextlib.contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    """``os.environ`` set to ``env`` inside the block, and back afterwards."""
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def run(
    script: Path, args: Sequence[str], cwd: Path, env: Mapping[str, str], timeout: float
) -> subprocess.CompletedProcess:
    """Run ``script`` with ``args`` as ``subprocess.run(..., capture_output=True, text=True)`` would.

    Raises:
        subprocess.TimeoutExpired: the run took longer than ``timeout`` seconds (it is killed).
    """
    out, err = (_output_file(name) for name in ("out", "err"))
    child = _fork_server().Process(target=_main, args=(str(script), list(args), str(cwd), dict(env), out, err))
    child.start()
    child.join(timeout)
    try:
        if child.exitcode is None:
            child.kill()
            child.join()
            raise subprocess.TimeoutExpired([sys.executable, str(script), *args], timeout)
        return subprocess.CompletedProcess(
            [sys.executable, str(script), *args], child.exitcode, out.read_text(), err.read_text()
        )
    finally:
        out.unlink(missing_ok=True)
        err.unlink(missing_ok=True)


def _output_file(name: str) -> Path:
    """A new empty file outside the test's folders, for the child's stdout or stderr."""
    fd, path = tempfile.mkstemp(prefix="forked-train-", suffix=f".{name}")
    os.close(fd)
    return Path(path)


def _main(script: str, args: list[str], cwd: str, env: dict[str, str], out: Path, err: Path) -> None:
    """The child: the script as ``__main__`` with the interpreter's exit codes; ends the process itself."""
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    for fd, path in ((1, out), (2, err)):
        file = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(file, fd)
        os.close(file)
    sys.argv = [script, *args]
    try:
        runpy.run_path(script, run_name="__main__")
        code = 0
    except SystemExit as exc:
        code = _exit_code(exc.code)
    except BaseException:
        traceback.print_exc()
        code = 1
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _exit_code(code: object) -> int:
    """The interpreter's exit status for ``SystemExit(code)``: None is 0, an int itself, anything else printed
    to stderr and 1."""
    if code is None or isinstance(code, int):
        return code or 0
    print(code, file=sys.stderr)
    return 1
