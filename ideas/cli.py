"""The command-line entry: Hydra config in, validated run out, one clear line on bad input."""

from __future__ import annotations

import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ideas import mpi

EXIT_BAD_INPUT = 2


def run_job(cfg: DictConfig) -> int:
    """Validate ``cfg`` and train; returns the exit code (2 for bad input, before any env or MLflow run)."""
    from hydra.core.hydra_config import HydraConfig

    from ideas.config import load_spec
    from ideas.hyperparameters import ConfigError

    resumed = None
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        container = OmegaConf.to_container(cfg, resolve=True)
        container.pop("hydra", None)
        if container.get("resume"):
            from ideas.resume import prepare

            container, resumed = prepare(container, list(HydraConfig.get().overrides.task))
            output_dir = Path(resumed["run_dir"])
        spec = load_spec(container)
        check_writable(output_dir)
        check_tracking(spec.run.mlflow.tracking_uri)
        if spec.run.video:
            check_video()
    except (ConfigError, OmegaConfBaseException) as exc:
        message = str(exc).splitlines()[0]
        if mpi.is_root():
            print(f"error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from ideas.runner import execute

    return execute(spec, container, output_dir, resumed)


def check_tracking(uri: str) -> None:
    """Raise ConfigError if runs cannot be recorded at ``uri`` (rank 0 checks, every rank gets its answer)."""
    from ideas.hyperparameters import ConfigError
    from ideas.tracking import tracking_uri_problem

    problem = mpi.broadcast(tracking_uri_problem(uri) if mpi.is_root() else None)
    if problem:
        raise ConfigError(problem)


def check_video() -> None:
    """Raise ConfigError if ``video=true`` cannot render (no headless OpenGL library)."""
    from ideas.hyperparameters import ConfigError
    from ideas.rendering import gl_problem

    problem = gl_problem()
    if problem:
        raise ConfigError(problem)


def check_writable(directory: Path) -> None:
    """Raise ConfigError unless files can be created in ``directory``."""
    from ideas.hyperparameters import ConfigError

    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(
            f"output directory {directory} is not writable ({exc.strerror}); choose another with hydra.run.dir=<dir>"
        ) from None


def composition_error(argv: list[str], config_dir: Path) -> str | None:
    """One line describing why Hydra cannot compose ``argv`` (unknown group option or key), else None.

    Hydra's own report of these errors spans many lines; this check composes the same overrides first.
    Command lines with flags or a changed config search path are left to Hydra.
    """
    if any(a.startswith(("-", "hydra.searchpath", "hydra/")) for a in argv):
        return None
    argv = [a for a in argv if not a.startswith("hydra.")]
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException, MissingConfigException

    try:
        with initialize_config_dir(config_dir=str(config_dir.resolve()), version_base=None):
            compose("config", overrides=argv)
    except MissingConfigException as exc:
        group, _, option = (exc.missing_cfg_file or "").partition("/")
        return f"unknown {group} '{option}'; available: {', '.join(exc.options or [])} (pass {group}=<one of them>)"
    except HydraException as exc:
        first = str(exc).splitlines()[0]
        return f"{first} Unknown key or bad override syntax; `--help` lists the keys."
    return None


def output_dir_problem(argv: list[str]) -> str | None:
    """One line if Hydra could not create its output directory (``hydra.run.dir`` or ``./outputs``), else None."""
    import os

    target = next((Path(a.split("=", 1)[1]) for a in argv if a.startswith("hydra.run.dir=")), Path("outputs"))
    existing = target.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.is_dir() and os.access(existing, os.W_OK):
        return None
    return (
        f"output directory {target} cannot be created ({existing} is not writable); choose one with hydra.run.dir=<dir>"
    )


def mpi_overrides(argv: list[str]) -> list[str]:
    """Extra Hydra overrides so all MPI ranks share rank 0's output directory and only rank 0 writes logs."""
    if mpi.world_size() == 1:
        return []
    from datetime import datetime

    extra = []
    if not any(a.startswith("hydra.run.dir=") for a in argv):
        run_dir = mpi.broadcast(datetime.now().strftime("outputs/%Y-%m-%d/%H-%M-%S") if mpi.is_root() else None)
        extra.append(f"hydra.run.dir={run_dir}")
    if not mpi.is_root():
        extra += ["hydra.output_subdir=null", "hydra/job_logging=disabled", "hydra/hydra_logging=disabled"]
    return extra
