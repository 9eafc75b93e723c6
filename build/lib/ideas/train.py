"""The training command: ``python -m ideas.train``, ``ideas-train`` or ``python experiment/train.py``.

``algorithm=sac env=FetchReach [key=value ...]``; ``--help`` lists the config groups and keys;
``mpirun -np N python -m ideas.train ...`` runs N workers.
"""

import sys

import hydra
from omegaconf import DictConfig

from ideas.cli import composition_error, help_text, mpi_overrides, output_dir_problem, run_job, sweep_job_label
from ideas.config import CONFIG_DIR
from ideas.exit_codes import EXIT_BAD_INPUT
from ideas.hyperparameters import ConfigError

# Jobs of a sweep (-m) that failed: a sweep goes on past them and ends non-zero, saying which.
failed_jobs: list[str] = []


@hydra.main(version_base=None, config_path=str(CONFIG_DIR), config_name="config")
def hydra_task(cfg: DictConfig) -> None:
    """Hydra task: validate, train, exit non-zero on failure (in a sweep: record it and go on)."""
    code = run_job(cfg)
    if not code:
        return
    label = sweep_job_label()
    if label is None:
        sys.exit(code)
    failed_jobs.append(f"{label} (exit {code})")


def main() -> None:
    """Check the command line in one line first (Hydra's own reports span many), then hand it to Hydra."""
    problem = composition_error(sys.argv[1:], CONFIG_DIR) or output_dir_problem(sys.argv[1:])
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    if "--help" in sys.argv[1:] or "-h" in sys.argv[1:]:
        try:
            print(help_text(sys.argv[1:], CONFIG_DIR))
        except ConfigError as exc:
            print(f"error: {exc}", file=sys.stderr)
            sys.exit(EXIT_BAD_INPUT)
        return
    sys.argv += mpi_overrides(sys.argv[1:])
    hydra_task()
    if failed_jobs:
        print(f"error: {len(failed_jobs)} sweep job(s) failed: {'; '.join(failed_jobs)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
