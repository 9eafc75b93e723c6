"""The command-line entry: Hydra config in, validated run out, one clear line on bad input."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ideas import mpi
from ideas.command_line import CommandLine, command_line_problem, composed, job_config, plain
from ideas.exit_codes import EXIT_BAD_INPUT
from ideas.failures import first_line
from ideas.hyperparameters import ConfigError
from ideas.writable import unwritable_ancestor

if TYPE_CHECKING:
    from ideas.config import RunSpec
    from ideas.resume import Resumption


@dataclass
class ValidatedRun:
    """A command line that passed every check: the run, its config and, for a resume, where it continues."""

    spec: RunSpec
    config: dict[str, Any]
    resumed: Resumption | None


@dataclass
class Preflight:
    """What :func:`preflight` settled before Hydra starts.

    Attributes:
        job: a single run's config, composed once with Hydra's node, which Hydra's job runs as it is (None for a
            sweep, whose jobs Hydra composes and each is validated as it starts, for ``--cfg``, or for a command
            line left to Hydra).
        run: the validated run of ``job`` (None without one).
        lock: a resumed run's directory, already claimed (see :mod:`ideas.run_directory`).
    """

    job: DictConfig | None = None
    run: ValidatedRun | None = None
    lock: IO[str] | None = None


def preflight(argv: list[str], config_dir: Path) -> Preflight:
    """Every check of a command line before Hydra starts: nothing is created when one fails (no run folder, no
    MLflow store). A mistake in the syntax, a group, a folder or a run setting is refused before torch, MLflow
    or gymnasium is imported; ``algorithm.*`` and ``env.*`` keys need the plugin's and the env's declarations.

    Command lines with flags that change where the config comes from are left to Hydra.

    Raises:
        ConfigError: one line naming the problem and the fix.
    """
    cmd = CommandLine.parse(argv)
    if cmd.foreign:
        return Preflight()
    problem = command_line_problem(cmd, config_dir)
    if problem:
        raise ConfigError(problem)
    if cmd.multirun or cmd.printing:
        composed(cmd, config_dir)
        return Preflight()
    job = job_config(cmd, config_dir, mpi_overrides(list(cmd.overrides)))
    run = validate(plain(job), list(cmd.overrides))
    if run.resumed is None:
        return Preflight(job, run)
    continue_in_place(job, cmd, run.resumed.run_dir)
    return Preflight(job, run, claim_on_root(run.resumed.run_dir, resuming=True))


def continue_in_place(job: DictConfig, cmd: CommandLine, run_dir: Path) -> None:
    """Point a resume's Hydra job at the run's own directory (its ``train.log`` appended), with this command's
    Hydra files in ``.hydra/resume-<time>`` so the run's ``.hydra`` stays as it was started.

    Raises:
        ConfigError: ``hydra.run.dir`` names another directory.
    """
    from datetime import datetime

    from omegaconf import open_dict, read_write

    given = cmd.values().get("hydra.run.dir")
    if given is not None and Path(str(given)).resolve() != run_dir:
        raise ConfigError(
            f"resume: the run continues in its own directory {run_dir}, not in hydra.run.dir={given}; "
            "drop hydra.run.dir"
        )
    with read_write(job.hydra), open_dict(job.hydra):
        job.hydra.run.dir = str(run_dir).replace("${", "\\${")  # a path, not an interpolation
        if mpi.is_root():
            job.hydra.output_subdir = f".hydra/resume-{datetime.now():%Y-%m-%d_%H-%M-%S-%f}"


def validate(config: dict[str, Any], overrides: list[str]) -> ValidatedRun:
    """Every check of a composed config before anything starts (no env, no MLflow run, nothing written
    but a probe file): the resume target, the settings (:func:`ideas.config.load_spec`, which ends with
    :data:`ideas.config.SPEC_CHECKS`), then :data:`RUN_CHECKS` in order.

    A relative SQLite store is made absolute here, so the run records where its store is.

    Args:
        config: the composed config as a plain dict (interpolations resolved, no ``hydra`` node).
        overrides: the command line's overrides (a resumed run may change only some keys).

    Raises:
        ConfigError: one line naming the problem and the fix.
    """
    from ideas.config import load_spec

    config = with_absolute_store(config)
    resumed = None
    if config.get("resume"):
        from ideas.resume import prepare

        config, resumed = prepare(config, overrides)
    run = ValidatedRun(load_spec(config), config, resumed)
    raise_on_every_rank(first_problem(run) if mpi.is_root() else None)  # rank 0 checks, every rank answers
    return run


def raise_on_every_rank(problem: str | None) -> None:
    """Raise rank 0's ``problem`` (None: none) as a ConfigError on every rank."""
    problem = mpi.broadcast(problem)
    if problem:
        raise ConfigError(problem)


def first_problem(run: ValidatedRun) -> str | None:
    """The message of the first of :data:`RUN_CHECKS` that finds a problem with ``run``, else None."""
    return next((message for check in RUN_CHECKS if (message := check(run)) is not None), None)


def resumed_dir_problem(run: ValidatedRun) -> str | None:
    """One line if a resumed run's directory takes no new files."""
    if run.resumed is None or unwritable_ancestor(run.resumed.run_dir) is None:
        return None
    return f"resume: the run directory {run.resumed.run_dir} is not writable; make it writable, or copy it elsewhere"


def tracking_problem(run: ValidatedRun) -> str | None:
    """One line if runs cannot be recorded in the run's experiment at its tracking URI."""
    from ideas.store_checks import experiment_problem, tracking_uri_problem

    uri, experiment = run.spec.run.mlflow.tracking_uri, run.spec.run.mlflow.experiment
    return tracking_uri_problem(uri) or experiment_problem(uri, experiment)


def continued_run_problem(run: ValidatedRun) -> str | None:
    """One line if the MLflow run a resume continues is missing or deleted."""
    if run.resumed is None or run.resumed.continued_run_id is None:
        return None
    from ideas.resume import recorded_run_problem

    return recorded_run_problem(run.spec.run.mlflow.tracking_uri, run.resumed.continued_run_id)


def video_problem(run: ValidatedRun) -> str | None:
    """One line if ``video=true`` cannot render (no headless OpenGL library)."""
    if not run.spec.run.video:
        return None
    from ideas.rendering import gl_problem

    return gl_problem()


RUN_CHECKS: tuple[Callable[[ValidatedRun], str | None], ...] = (
    resumed_dir_problem,
    tracking_problem,
    continued_run_problem,
    video_problem,
)


def with_absolute_store(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` with a relative SQLite tracking URI made absolute against the working directory."""
    mlflow = config.get("mlflow")
    if not isinstance(mlflow, dict) or not isinstance(mlflow.get("tracking_uri"), str):
        return config
    from ideas.settings import absolute_store

    return config | {"mlflow": mlflow | {"tracking_uri": absolute_store(mlflow["tracking_uri"])}}


def run_job(cfg: DictConfig, checked: Preflight | None = None) -> int:
    """Validate ``cfg`` (unless ``checked`` holds it validated) and train; returns the exit code (2 for bad
    input, before any env or MLflow run)."""
    from hydra.core.hydra_config import HydraConfig

    hydra = HydraConfig.get()
    hydra_dir = Path(hydra.runtime.output_dir)
    run, lock = (checked.run, checked.lock) if checked is not None else (None, None)
    try:
        if run is None:
            container = OmegaConf.to_container(cfg, resolve=True)
            container.pop("hydra", None)
            run = validate(container, list(hydra.overrides.task))
        output_dir = run.resumed.run_dir if run.resumed is not None else hydra_dir
        if lock is None:
            lock = claim_on_root(output_dir, resuming=run.resumed is not None)
    except (ConfigError, OmegaConfBaseException) as exc:
        message = first_line(exc)
        label = sweep_job_label()
        if mpi.is_root():
            print(f"error: {label + ': ' if label else ''}{message}", file=sys.stderr)
            remove_unused_output_dir(hydra_dir)
        return EXIT_BAD_INPUT
    from ideas.runner import execute

    try:
        return execute(run.spec, run.config, output_dir, run.resumed)
    finally:
        if lock is not None:
            lock.close()


HYDRA_FILES = {".hydra", "train.log"}


def remove_unused_output_dir(directory: Path) -> None:
    """Remove the folder Hydra made for a rejected command if it holds only Hydra's own files (and its
    ``outputs/<date>`` parent and ``outputs`` if they are left empty), so bad input leaves nothing behind."""
    import shutil

    if not directory.is_dir() or not {p.name for p in directory.iterdir()} <= HYDRA_FILES:
        return
    shutil.rmtree(directory, ignore_errors=True)
    if directory.parent.parent.name in ("outputs", "multirun"):
        with contextlib.suppress(OSError):
            directory.parent.rmdir()
            directory.parent.parent.rmdir()


def sweep_job_label() -> str | None:
    """``job #N (its overrides)`` inside a Hydra sweep (``-m``), else None."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    config = HydraConfig.get()
    if config.mode != RunMode.MULTIRUN:
        return None
    return f"job #{config.job.num} ({' '.join(config.overrides.task)})"


def claim_on_root(output_dir: Path, resuming: bool) -> IO[str] | None:
    """Rank 0 claims the run directory (see :mod:`ideas.run_directory`); every rank raises its ConfigError."""
    from ideas.run_directory import claim

    lock, problem = None, None
    if mpi.is_root():
        try:
            lock = claim(output_dir, resuming)
        except ConfigError as exc:
            problem = str(exc)
    raise_on_every_rank(problem)
    return lock


def mpi_overrides(argv: list[str]) -> list[str]:
    """Extra Hydra overrides so all MPI ranks share rank 0's output directory (a resume's is its run's) and only
    rank 0 writes logs."""
    if mpi.world_size() == 1:
        return []
    from datetime import datetime

    extra = []
    placed = any(a.startswith("hydra.run.dir=") or (a.startswith("resume=") and a != "resume=null") for a in argv)
    if not placed:
        run_dir = mpi.broadcast(datetime.now().strftime("outputs/%Y-%m-%d/%H-%M-%S-%f") if mpi.is_root() else None)
        extra.append(f"hydra.run.dir={run_dir}")
    if not mpi.is_root():
        extra += ["hydra.output_subdir=null", "hydra/job_logging=disabled", "hydra/hydra_logging=disabled"]
    return extra
