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

    try:
        container = OmegaConf.to_container(cfg, resolve=True)
        spec = load_spec(container)
    except (ConfigError, OmegaConfBaseException) as exc:
        message = str(exc).splitlines()[0]
        if mpi.is_root():
            print(f"error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if spec.run.video:
        from ideas.rendering import gl_problem

        problem = gl_problem()
        if problem:
            if mpi.is_root():
                print(f"error: {problem}", file=sys.stderr)
            return EXIT_BAD_INPUT
    from ideas.runner import execute

    output_dir = Path(HydraConfig.get().runtime.output_dir)
    return execute(spec, OmegaConf.to_yaml(cfg, resolve=True), output_dir)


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
