"""Train an agent: ``python experiment/train.py algorithm=sac env=FetchReach [key=value ...]``.

``--help`` lists the config groups and keys; ``mpirun -np N python experiment/train.py ...`` runs N workers.
"""

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from ideas.cli import composition_error, mpi_overrides, output_dir_problem, run_job
from ideas.exit_codes import EXIT_BAD_INPUT

CONFIG_DIR = Path(__file__).resolve().parent.parent / "conf"


@hydra.main(version_base=None, config_path=str(CONFIG_DIR), config_name="config")
def main(cfg: DictConfig) -> None:
    """Hydra task: validate, train, exit non-zero on failure."""
    code = run_job(cfg)
    if code:
        sys.exit(code)


if __name__ == "__main__":
    problem = composition_error(sys.argv[1:], CONFIG_DIR) or output_dir_problem(sys.argv[1:])
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    sys.argv += mpi_overrides(sys.argv[1:])
    main()
