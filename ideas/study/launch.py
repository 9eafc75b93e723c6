"""Running a study: every (environment, configuration) pair is one Hydra multirun over its seeds not yet run,
and every interrupted run that left a checkpoint is continued where it stopped (``resume=``), so a study of
runs longer than a working day goes on across days on one machine; finished runs are exported as they end."""

from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ideas.hyperparameters import ConfigError
from ideas.override_quoting import hydra_quoted
from ideas.study.claims import Claims, claims_folder
from ideas.study.declaration import Study, matches
from ideas.study.records import RunRecord, export_finished, from_mlflow
from ideas.study.reuse import ran_with, runs_with_reused, settings

INTERRUPTED = ("RUNNING", "KILLED")  # a run stopped without ending: killed, or its machine went away
EXPORT_EVERY = 60.0  # seconds between looks for runs finished inside a multirun that still goes on


@dataclass(frozen=True)
class Job:
    """One process of a study: a multirun over ``seeds`` not run yet, or the continuation of one interrupted run
    (its seed, in its directory ``resume``), of ``config`` on ``env``."""

    label: str
    command: list[str]
    env: str = ""
    config: str = ""
    seeds: tuple[int, ...] = ()
    resume: Path | None = None


@dataclass(frozen=True)
class Pacing:
    """How the launcher hands out runs.

    ``split_seeds`` gives every seed a process of its own instead of one multirun per configuration, so
    ``--parallel`` slots fill even when a single configuration is left; ``max_runs`` starts at most that many
    runs (continued ones included) and leaves the rest to the next launch, e.g. as many as fit before the machine
    goes away.
    """

    split_seeds: bool = False
    max_runs: int | None = None

    def __post_init__(self) -> None:
        if self.max_runs is not None and self.max_runs < 1:
            raise ConfigError(f"--max-runs {self.max_runs}: expected the number of runs to start, 1 or more")


def runs_of(runs: list[RunRecord], study: Study, env: str, config: str) -> dict[int, RunRecord]:
    """Seed -> run for the finished runs of ``config`` on ``env`` (the latest one if a seed ran twice; the study's
    own before a reused one): the last of :func:`runs_by_seed`'s runs of each seed."""
    return {seed: found[-1] for seed, found in runs_by_seed(runs, study, env, config).items()}


def runs_by_seed(runs: list[RunRecord], study: Study, env: str, config: str) -> dict[int, list[RunRecord]]:
    """Seed -> every run among ``runs`` of ``config`` on ``env``, a reused study's first, then the study's own by
    start time.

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
    found: dict[int, list[RunRecord]] = {}
    for run in sorted(runs, key=lambda r: (r.experiment == study.name, r.start_time)):  # own runs win
        seed = int(run.params["seed"])
        if seed not in seeds:
            continue
        if run.experiment != study.name:
            belongs = ran_with(run.params, settings(study, env, config))
        else:
            belongs = matches(run.params, overrides) and not any(matches(run.params, o) for o in more_specific)
        if belongs:
            found.setdefault(seed, []).append(run)
    return found


def duplicate_runs(runs: list[RunRecord], study: Study, env: str, config: str) -> dict[int, list[RunRecord]]:
    """Seed -> the study's own runs of ``config`` on ``env``, for every seed that has more than one."""
    by_seed = runs_by_seed(runs, study, env, config)
    own = {seed: [r for r in found if r.experiment == study.name] for seed, found in by_seed.items()}
    return {seed: found for seed, found in own.items() if len(found) > 1}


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


def unfinished(stopped: list[RunRecord], study: Study, env: str, config: str) -> dict[int, Path]:
    """Seed -> run directory for the seeds of ``config`` on ``env`` whose latest run among ``stopped`` (the
    store's RUNNING or KILLED runs) names its directory."""
    runs = runs_of(stopped, study, env, config)
    directories = {seed: Path(run.tags.get("ideas.run_dir", "")) for seed, run in runs.items()}
    return {seed: d for seed, d in directories.items() if d.name}


def resumable(directory: Path) -> bool:
    """Whether ``directory`` holds a checkpoint to continue from."""
    from ideas.checkpoint import FILENAME  # torch, imported only where runs are launched (not by the report)

    return (directory / FILENAME).is_file()


def jobs(
    study: Study,
    envs: list[str],
    tracking_uri: str,
    exports: Path | None = None,
    hydra_args: tuple[str, ...] = (),
    pacing: Pacing = Pacing(),
) -> tuple[list[Job], list[str]]:
    """What is left to do: one job per interrupted run to continue and one multirun per (environment,
    configuration) over its seeds never started or stopped before their first checkpoint (one per seed with
    ``pacing.split_seeds``), at most ``pacing.max_runs`` runs in all; and a line for each unfinished run that
    another process is training right now, checkpointed yet or not (left to it, so that two launchers never
    train one seed twice)."""
    from ideas.run_directory import in_use

    todo: list[Job] = []
    training: list[str] = []
    todo_plan = plan(study, envs, tracking_uri, exports)
    left = pacing.max_runs if pacing.max_runs is not None else declared_runs(study, envs)
    stopped = from_mlflow(study.name, tracking_uri, statuses=INTERRUPTED) if todo_plan else []
    for env, config, seeds in todo_plan:
        label = f"{env}-{config}"
        started = {s: d for s, d in unfinished(stopped, study, env, config).items() if s in seeds}
        busy = {s: d for s, d in started.items() if in_use(d)}
        for seed, directory in busy.items():
            training.append(f"{label} seed {seed} is training in {directory} now; left to it")
        continued = {s: d for s, d in started.items() if s not in busy and resumable(d)}
        for seed, directory in list(continued.items())[:left]:
            todo.append(Job(f"{label}-seed{seed}", resume_command(directory), env, config, (seed,), directory))
            left -= 1
        fresh = [s for s in seeds if s not in busy and s not in continued][:left]
        left -= len(fresh)
        groups = [(f"{label}-seed{s}", [s]) for s in fresh] if pacing.split_seeds else [(label, fresh)]
        for name, group in groups:
            if group:
                command = multirun_command(study, env, config, group, tracking_uri, hydra_args)
                todo.append(Job(name, command, env, config, tuple(group)))
    return todo, training


def resume_command(directory: Path) -> list[str]:
    """The command that continues the run in ``directory`` from its checkpoint, in its own MLflow run."""
    return [sys.executable, "-m", "ideas.train", f"resume={hydra_quoted(str(directory))}"]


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
    pacing: Pacing = Pacing(),
) -> int:
    """Run every job of :func:`jobs`, ``parallel`` at a time, exporting the runs that finished to ``exports``
    as each job ends and every ``EXPORT_EVERY`` seconds meanwhile; returns the number of failed jobs.

    Just before a job starts, its seeds are claimed (``ideas/study/claims.py``) and the store is read again: a
    seed another launcher holds or has finished meanwhile is left out, so launchers that share a store never
    train a seed twice. Each launcher writes its own logs, ``<log_dir>/<job>.<host>-<pid>.log``.

    Raises:
        ConfigError: ``parallel`` below 1.
    """
    check_parallel(parallel)
    queue, training = jobs(study, envs, tracking_uri, exports, hydra_args, pacing)
    for line in training:
        print(line, flush=True)
    if not queue:
        if not training:
            print(nothing_to_run(study, envs), flush=True)
        return 0
    log_dir.mkdir(parents=True, exist_ok=True)
    claims = Claims(claims_folder(tracking_uri, log_dir))
    running: list[tuple[Job, subprocess.Popen]] = []
    failures = 0
    exported_at = time.monotonic()
    try:
        while queue or running:
            while queue and len(running) < parallel:
                job = claimed(queue.pop(0), study, claims, tracking_uri, exports, hydra_args)
                if job is None:
                    continue
                log = open(log_dir / f"{job.label}.{claims.owner}.log", "a")  # noqa: SIM115 - closed with the process
                print(f"start {job.label}: {' '.join(job.command[3:])}", flush=True)
                try:
                    running.append((job, subprocess.Popen(job.command, stdout=log, stderr=subprocess.STDOUT)))
                except OSError as exc:
                    claims.release(study.name, job.env, job.config, job.seeds)
                    print(f"error: {job.label} did not start ({exc}); its seeds are free again", flush=True)
                    failures += 1
            time.sleep(1.0)
            claims.refresh()
            ended = [(job, proc) for job, proc in running if proc.poll() is not None]
            for job, proc in ended:
                running.remove((job, proc))
                claims.release(study.name, job.env, job.config, job.seeds)
                failures += proc.returncode != 0
                print(f"done  {job.label} (exit {proc.returncode})", flush=True)
            if exports is not None and (ended or time.monotonic() - exported_at >= EXPORT_EVERY):
                exported_at = time.monotonic()
                written = export_finished(study.name, tracking_uri, exports)
                if ended or written:
                    print(f"exported {len(written)} finished run(s) to {exports}", flush=True)
    finally:
        for job, _ in running:
            claims.release(study.name, job.env, job.config, job.seeds)
    return failures


def claimed(
    job: Job, study: Study, claims: Claims, tracking_uri: str, exports: Path | None, hydra_args: tuple[str, ...]
) -> Job | None:
    """``job`` with the seeds this launcher could claim and that are still to run, its command rebuilt for them;
    ``None`` (after a line saying why) if none is left."""
    won, refused = claims.acquire(study.name, job.env, job.config, job.seeds)
    for line in refused:
        print(line, flush=True)
    done = runs_of(runs_with_reused(study, tracking_uri, exports), study, job.env, job.config)
    finished = [s for s in won if s in done]
    claims.release(study.name, job.env, job.config, finished)
    for seed in finished:
        print(f"{job.env}-{job.config} seed {seed} has finished meanwhile; not run again", flush=True)
    seeds = tuple(s for s in won if s not in finished)
    if not seeds:
        return None
    if job.resume is not None or seeds == job.seeds:
        return replace(job, seeds=seeds)
    command = multirun_command(study, job.env, job.config, list(seeds), tracking_uri, hydra_args)
    return replace(job, command=command, seeds=seeds)
