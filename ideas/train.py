"""The training command: ``python -m ideas.train``, ``ideas-train`` or ``python experiment/train.py``.

``algorithm=sac env=FetchReach [key=value ...]``; ``--help`` lists the config groups and keys;
``mpirun -np N python -m ideas.train ...`` runs N workers.

The command line is checked before Hydra starts (:func:`ideas.cli.preflight`): a mistake is refused in one
line and leaves nothing behind, and a single run's config is composed there once. A sweep (``-m``) ends with a
summary of its jobs.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from ideas import mpi
from ideas.cli import Preflight, mpi_overrides, preflight, run_job, sweep_job_label
from ideas.command_line import hydra_initialized
from ideas.config import CONFIG_DIR
from ideas.exit_codes import EXIT_BAD_INPUT
from ideas.help_text import help_text
from ideas.hyperparameters import ConfigError


@dataclass
class Sweep:
    """The jobs of a sweep (``-m``) so far: a sweep goes on past a failed job and ends non-zero, saying which."""

    jobs: int = 0
    failed: list[str] = field(default_factory=list)
    folder: str | None = None

    def summary(self) -> str:
        """One line: how many jobs ran, how many failed, where their run directories are."""
        failed = f", {len(self.failed)} failed" if self.failed else ""
        jobs = f"{self.jobs} job{'' if self.jobs == 1 else 's'}"
        return f"sweep: {jobs}, {self.jobs - len(self.failed)} finished{failed}; run directories under {self.folder}"


def main() -> None:
    """Check the command line in one line first (Hydra's own reports span many), then run Hydra's job on the
    config the checks composed; a sweep, ``--cfg`` or a command line Hydra must read itself goes to Hydra's app."""
    argv = sys.argv[1:]
    try:
        if "--help" in argv or "-h" in argv:
            print(help_text(argv, CONFIG_DIR))
            return
        checked = preflight(argv, CONFIG_DIR)
    except ConfigError as exc:
        if mpi.is_root():
            print(f"error: {exc}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)
    if checked.job is not None:
        code = run_single(checked)
        if code:
            sys.exit(code)
        return
    sys.argv += mpi_overrides(sys.argv[1:])
    sweep = Sweep()
    run_hydra(sweep)
    if sweep.jobs and mpi.is_root():
        print(sweep.summary())
    if sweep.failed:
        print(f"error: {len(sweep.failed)} sweep job(s) failed: {'; '.join(sweep.failed)}", file=sys.stderr)
        sys.exit(1)


def run_single(checked: Preflight) -> int:
    """Run the single job whose config :func:`ideas.cli.preflight` composed and validated, as Hydra's own run does
    (its output folder, ``.hydra`` files, logging and callbacks) without composing it a second time; returns the
    exit code."""
    from hydra._internal.callbacks import Callbacks
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.utils import run_job as run_hydra_job
    from hydra.types import HydraContext, RunMode
    from omegaconf import DictConfig, read_write

    def hydra_task(cfg: DictConfig) -> int:
        return run_job(cfg, checked)

    job = checked.job
    with read_write(job.hydra):
        job.hydra.mode = RunMode.RUN  # as Hydra's own run sets it
    callbacks = Callbacks(job)
    with hydra_initialized(CONFIG_DIR):
        context = HydraContext(config_loader=GlobalHydra.instance().config_loader(), callbacks=callbacks)
        callbacks.on_run_start(config=job, config_name="config")
        result = run_hydra_job(hydra_task, job, "hydra.run.dir", None, context)
        callbacks.on_run_end(config=job, config_name="config", job_return=result)
    return result.return_value  # raises what the job raised


def run_hydra(sweep: Sweep) -> None:
    """Run the Hydra app on a command line Hydra composes itself: a sweep's jobs, each validated as it starts,
    ``--cfg``, or a command line with flags that change where the config comes from."""
    import hydra
    from omegaconf import DictConfig

    @hydra.main(version_base=None, config_path=str(CONFIG_DIR), config_name="config")
    def hydra_task(cfg: DictConfig) -> None:
        """Train; exit non-zero on failure (in a sweep: record it and go on)."""
        label = sweep_job_label()
        code = run_job(cfg)
        if label is None:
            if code:
                sys.exit(code)
            return
        from hydra.core.hydra_config import HydraConfig

        sweep.jobs += 1
        sweep.folder = HydraConfig.get().sweep.dir
        if code:
            sweep.failed.append(f"{label} (exit {code})")

    hydra_task()


if __name__ == "__main__":
    main()
