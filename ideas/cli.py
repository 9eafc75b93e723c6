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
    from ideas.runner import execute

    output_dir = Path(HydraConfig.get().runtime.output_dir)
    return execute(spec, OmegaConf.to_yaml(cfg, resolve=True), output_dir)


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
