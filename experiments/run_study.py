"""Run (or continue) a study: ``python experiments/run_study.py curious_sac [--env FetchReach] [--parallel 2]``.

Each (environment, configuration) pair is one Hydra multirun of ``experiment/train.py`` over the seeds
that have no FINISHED run yet, in the MLflow experiment named after the study or among its exports
(``experiments/results/<study>/runs/``), so a study continues where it stopped, on any machine. A run that
was interrupted (killed, or its machine stopped) and left a checkpoint is continued from it with ``resume=``
on the machine that holds it. A run that another process trains right now, checkpointed yet or not, is left
to it, so two launchers on one store never train a seed twice. Finished runs are exported there as they end:
commit them.
"""

import argparse
import sys
from pathlib import Path

from ideas.hyperparameters import ConfigError
from ideas.study.declaration import load_study, resolve_study_path
from ideas.study.launch import Pacing, check_parallel, jobs, nothing_to_run, run

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    """Run (or, with ``--dry-run``, print) the study's unfinished multiruns; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", help="name of a file in experiments/ (without .yaml) or a path")
    parser.add_argument("--env", action="append", help="environment(s) of the study to run (default: all)")
    parser.add_argument("--parallel", type=int, default=2, help="multiruns at a time (default 2, one per core)")
    parser.add_argument("--tracking-uri", default="sqlite:///mlflow.db", help="MLflow store")
    parser.add_argument("--logs", type=Path, default=Path("multirun/logs"), help="folder of the multirun logs")
    parser.add_argument("--exports", type=Path, help="run exports (default: experiments/results/<study>/runs)")
    parser.add_argument(
        "--split-seeds",
        action="store_true",
        help="one process per seed instead of one multirun per configuration, so every --parallel slot fills",
    )
    parser.add_argument("--max-runs", type=int, help="start at most this many runs; the rest wait for the next launch")
    parser.add_argument("--dry-run", action="store_true", help="print the commands instead of running them")
    parser.add_argument(
        "--hydra",
        action="append",
        default=[],
        metavar="OVERRIDE",
        help="added to every multirun (not to a continued run), e.g. --hydra hydra/launcher=submitit_slurm "
        "--hydra hydra.launcher.partition=gpu",
    )
    args = parser.parse_args(argv)
    try:
        check_parallel(args.parallel)
        pacing = Pacing(args.split_seeds, args.max_runs)
        study = load_study(resolve_study_path(args.study, HERE))
        envs = args.env or list(study.environments)
        unknown = [e for e in envs if e not in study.environments]
        if unknown:
            known = ", ".join(study.environments)
            raise ConfigError(f"--env {unknown[0]} is not in the study; its environments: {known}")
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    exports = args.exports or HERE / "results" / study.name / "runs"
    if args.dry_run:
        todo, training = jobs(study, envs, args.tracking_uri, exports, tuple(args.hydra), pacing)
        for line in [*training, *(" ".join(job.command) for job in todo)]:
            print(line)
        if not todo and not training:
            print(nothing_to_run(study, envs))
        return 0
    failures = run(study, envs, args.tracking_uri, args.parallel, args.logs, exports, tuple(args.hydra), pacing)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
