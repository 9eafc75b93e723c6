"""Search the settings that reach an env's success threshold in the fewest seconds of training (Optuna).

    python experiments/search_settings.py experiments/search/ant_reach.yaml \
        --tracking-uri sqlite:////work/store/search.db --runs /work/runs/search

The search file declares what is searched (ideas/study/search.py says how a trial is scored and pruned). Each
trial is an ordinary training run, ``experiment/train.py`` in a run directory under ``--runs``, recorded in the
MLflow store as experiment ``name``, pinned to its own core. The Optuna study is kept beside the MLflow store
(``<store>.optuna.db``), so running the same command again continues the search: finished and pruned trials
count towards ``trials``; a trial whose process died with its machine is marked failed and not counted.
Prints one line per trial and, at the end, the trials ranked.
"""

from __future__ import annotations

import argparse
import os
import queue
import sys
import time
from pathlib import Path

import optuna

from ideas.study.search import SearchSpec, minute_shortfalls, objective, suggest
from ideas.study.time_to_success import TrainingProcess

DONE = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)


class Trials:
    """Runs trials of ``spec``, each on a core taken from ``cores`` while it trains."""

    def __init__(self, spec: SearchSpec, tracking_uri: str, runs: Path, poll_seconds: float) -> None:
        self.spec = spec
        self.tracking_uri = tracking_uri
        self.runs = runs
        self.poll_seconds = poll_seconds
        self.cores: queue.Queue[int] = queue.Queue()
        for core in range(spec.parallel):
            self.cores.put(core % max(1, len(_available_cores())))

    def __call__(self, trial: optuna.Trial) -> float:
        """Train one trial's run; its objective (seconds), or :class:`optuna.TrialPruned`."""
        spec = self.spec
        overrides = [*spec.fixed, *suggest(trial, spec.space), f"seed={spec.seed(trial.number)}"]
        overrides.append(f"mlflow.experiment={spec.name}")
        trial.set_user_attr("overrides", overrides)
        core = self.cores.get()
        try:
            run_dir = self.runs / spec.name / f"trial-{trial.number:03d}"
            run = TrainingProcess(overrides, run_dir, self.tracking_uri, cores=[_available_cores()[core]])
            pruned = self._follow(trial, run)
        finally:
            self.cores.put(core)
        history = run.history()
        trial.set_user_attr("run_id", run.run_id())
        trial.set_user_attr("run_dir", str(run.run_dir))
        if pruned:
            raise optuna.TrialPruned(f"behind the median at minute {len(minute_shortfalls(history))}")
        return objective(history, spec.threshold, spec.seconds_cap)

    def _follow(self, trial: optuna.Trial, run: TrainingProcess) -> bool:
        """Report the run's minutes to Optuna while it trains; stop it when pruned or past the cap. Whether it was
        pruned.

        Raises:
            RuntimeError: the run failed (an exit code other than 0, or 130 for the stop), or it was stopped from
                outside (Ctrl-C, the search ended) before the cap: a trial cut short is not scored as if capped.
        """
        reported: set[int] = set()
        capped = False
        while run.poll() is None:
            time.sleep(self.poll_seconds)
            history = run.history()
            for minute, shortfall in minute_shortfalls(history).items():
                if minute in reported:
                    continue
                reported.add(minute)
                trial.report(shortfall, minute)
                if trial.should_prune():
                    run.stop()
                    return True
            if history and history[-1].train_seconds > self.spec.seconds_cap:
                capped = True
                run.stop()
        code = run.wait()
        if code not in (0, 130):
            raise RuntimeError(f"trial {trial.number}: training exited with code {code}; see {run.run_dir}.out")
        if code == 130 and not capped:
            history = run.history()
            trained = history[-1].train_seconds if history else 0.0
            raise RuntimeError(
                f"trial {trial.number}: stopped from outside after {trained:.0f} s of training, before the cap "
                f"({self.spec.seconds_cap:g} s): not scored (marked failed, not counted towards the trials)"
            )
        return False


def _available_cores() -> list[int]:
    return sorted(os.sched_getaffinity(0))


def study(spec: SearchSpec, tracking_uri: str) -> optuna.Study:
    """The Optuna study of ``spec``, created or continued, in the SQLite file beside the MLflow store."""
    storage = optuna.storages.RDBStorage(
        f"{tracking_uri.removesuffix('.db')}.optuna.db",
        heartbeat_interval=60,
        grace_period=180,
    )
    pruner = optuna.pruners.MedianPruner(
        n_startup_trials=spec.pruner["startup_trials"], n_warmup_steps=spec.pruner["warmup_minutes"]
    )
    sampler = optuna.samplers.TPESampler(seed=0, n_startup_trials=spec.pruner["startup_trials"])
    return optuna.create_study(
        study_name=spec.name, storage=storage, direction="minimize", pruner=pruner, sampler=sampler, load_if_exists=True
    )


def ranking(search: optuna.Study) -> list[str]:
    """The search's trials as markdown rows, best first (pruned and failed ones after), with the seed each
    trained on and the last minute of training it reported."""
    header = "| trial | state | seconds (objective) | settings | seed | minutes reported | run |"
    rows = [header, "|---|---|---|---|---|---|---|"]
    ordered = sorted(search.trials, key=lambda t: (t.value is None, t.value or 0.0, t.number))
    for t in ordered:
        value = f"{t.value:.0f}" if t.value is not None else "-"
        settings = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in t.params.items())
        seed = next((o.split("=", 1)[1] for o in t.user_attrs.get("overrides", []) if o.startswith("seed=")), "-")
        minutes = max(t.intermediate_values, default=0)
        run = t.user_attrs.get("run_id", "-")
        rows.append(f"| {t.number} | {t.state.name} | {value} | {settings} | {seed} | {minutes} | {run} |")
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("search", type=Path, help="a search file (experiments/search/*.yaml)")
    parser.add_argument("--tracking-uri", required=True, help="the MLflow store, sqlite:///<file>.db")
    parser.add_argument("--runs", type=Path, required=True, help="the folder of the trials' run directories")
    parser.add_argument("--poll-seconds", type=float, default=20.0, help="how often a trial's metrics are read")
    parser.add_argument("--ranking", action="store_true", help="print the trials so far, ranked; train nothing")
    args = parser.parse_args()
    if not args.tracking_uri.startswith("sqlite:///") or not args.tracking_uri.endswith(".db"):
        parser.error(f"--tracking-uri {args.tracking_uri}: give a SQLite store, sqlite:///<path>.db")
    spec = SearchSpec.load(args.search)
    search = study(spec, args.tracking_uri)
    done = sum(t.state in DONE for t in search.trials)
    if done < spec.trials and not args.ranking:
        trials = Trials(spec, args.tracking_uri, args.runs, args.poll_seconds)
        callback = optuna.study.MaxTrialsCallback(spec.trials, states=DONE)
        search.optimize(
            trials, n_trials=spec.trials - done, n_jobs=spec.parallel, callbacks=[callback], catch=(RuntimeError,)
        )
    print("\n".join(ranking(search)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
