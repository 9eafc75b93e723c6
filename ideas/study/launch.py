"""Running a study: every (environment, configuration) pair is one Hydra multirun over its unfinished seeds."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from ideas.hyperparameters import ConfigError
from ideas.study.declaration import Study, matches
from ideas.study.records import RunRecord, export_finished
from ideas.study.reuse import ran_with, runs_with_reused, settings


def runs_of(runs: list[RunRecord], study: Study, env: str, config: str) -> dict[int, RunRecord]:
    """Seed -> run for the finished runs of ``config`` on ``env`` (the latest one if a seed ran twice; the study's
    own before a reused one).

    A run that also matches a configuration with more overrides belongs to that one: ``sac`` with
    ``algorithm.n_critics: 1`` added is another configuration, not another run of ``sac``. A run of a study
    this one reuses counts only if it ran with every setting ``config`` resolves to (``ideas/study/reuse.py``).
    """
    overrides = study.overrides(env, config)
    seeds = study.seeds_for(env, config)
    more_specific = [
        other
        for other in (study.overrides(env, c) for c in study.configurations_for(env) if c != config)
        if len(other) > len(overrides)
    ]
    found: dict[int, RunRecord] = {}
    for run in sorted(runs, key=lambda r: (r.experiment == study.name, r.start_time)):  # own runs win
        seed = int(run.params["seed"])
        if seed not in seeds:
            continue
        if run.experiment != study.name:
            belongs = ran_with(run.params, settings(study, env, config))
        else:
            belongs = matches(run.params, overrides) and not any(matches(run.params, o) for o in more_specific)
        if belongs:
            found[seed] = run
    return found


def plan(
    study: Study, envs: list[str], tracking_uri: str, exports: Path | None = None
) -> list[tuple[str, str, list[int]]]:
    """(environment, configuration, seeds still to run) for every pair with unfinished seeds; a run that is
    FINISHED in the store or exported to ``exports``, or a reused study's run with the same settings, is done."""
    runs = runs_with_reused(study, tracking_uri, exports)
    todo = []
    for env in envs:
        for config in study.configurations_for(env):
            done = runs_of(runs, study, env, config)
            missing = [s for s in study.seeds_for(env, config) if s not in done]
            if missing:
                todo.append((env, config, missing))
    return todo


def declared_runs(study: Study, envs: list[str]) -> int:
    """How many runs (environment × configuration × seed) the study asks for on ``envs``."""
    return sum(len(study.seeds_for(env, config)) for env in envs for config in study.configurations_for(env))


def nothing_to_run(study: Study, envs: list[str]) -> str:
    """What the launcher says when every declared run on ``envs`` is done."""
    n = declared_runs(study, envs)
    runs = "run" if n == 1 else "runs"
    return f"all {n} {runs} of {study.name} done (FINISHED in the store or exported), nothing to run"


def check_parallel(parallel: int) -> None:
    """Raise ConfigError unless ``parallel`` (multiruns at a time) is at least 1: with 0 nothing would ever start."""
    if parallel < 1:
        raise ConfigError(f"--parallel {parallel}: expected the number of multiruns at a time, 1 or more")


def multirun_command(
    study: Study, env: str, config: str, seeds: list[int], tracking_uri: str, hydra_args: tuple[str, ...] = ()
) -> list[str]:
    """The ``python -m ideas.train -m ...`` command line (the package's entry point, so an installed package
    needs no checkout) that runs ``seeds`` of ``config`` on ``env``; ``hydra_args`` are added to it, e.g.
    ``hydra/launcher=submitit_slurm`` and that launcher's settings, to run the seeds as cluster jobs."""
    return [
        sys.executable,
        "-m",
        "ideas.train",
        "-m",
        *study.override_args(env, config),
        f"mlflow.tracking_uri={tracking_uri}",
        "seed=" + ",".join(str(s) for s in seeds),
        *hydra_args,
    ]


def run(
    study: Study,
    envs: list[str],
    tracking_uri: str,
    parallel: int,
    log_dir: Path,
    exports: Path | None = None,
    hydra_args: tuple[str, ...] = (),
) -> int:
    """Run every unfinished (environment, configuration) multirun, ``parallel`` at a time, exporting the
    finished runs to ``exports`` as each multirun ends; returns the number of failed multiruns.

    Raises:
        ConfigError: ``parallel`` below 1.
    """
    check_parallel(parallel)
    queue = plan(study, envs, tracking_uri, exports)
    if not queue:
        print(nothing_to_run(study, envs), flush=True)
        return 0
    log_dir.mkdir(parents=True, exist_ok=True)
    running: list[tuple[str, subprocess.Popen]] = []
    failures = 0
    while queue or running:
        while queue and len(running) < parallel:
            env, config, seeds = queue.pop(0)
            label = f"{env}-{config}"
            log = open(log_dir / f"{label}.log", "a")  # noqa: SIM115 - closed when the process ends
            cmd = multirun_command(study, env, config, seeds, tracking_uri, hydra_args)
            print(f"start {label} seeds {seeds}", flush=True)
            running.append((label, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)))
        time.sleep(1.0)
        for label, proc in list(running):
            if proc.poll() is not None:
                running.remove((label, proc))
                failures += proc.returncode != 0
                print(f"done  {label} (exit {proc.returncode})", flush=True)
                if exports is not None:
                    written = export_finished(study.name, tracking_uri, exports)
                    print(f"exported {len(written)} finished run(s) to {exports}", flush=True)
    return failures
