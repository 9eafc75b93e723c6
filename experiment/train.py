"""Train an agent: ``python experiment/train.py algorithm=sac env=FetchReach [key=value ...]``.

``--help`` lists the config groups and keys; ``mpirun -np N python experiment/train.py ...`` runs N workers.
"""

import sys

import hydra
from omegaconf import DictConfig

from ideas.cli import mpi_overrides, run_job


@hydra.main(version_base=None, config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    """Hydra task: validate, train, exit non-zero on failure."""
    code = run_job(cfg)
    if code:
        sys.exit(code)


if __name__ == "__main__":
    sys.argv += mpi_overrides(sys.argv[1:])
    main()
