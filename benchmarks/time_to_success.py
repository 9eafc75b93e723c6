"""Time to success, side by side: training seconds to an env's success threshold for several configurations.

    python benchmarks/time_to_success.py --env AntReach --seeds 301 302 \
        --config "defaults=" --config "earlier physics=env.integrator=RK4 env.timestep=0.01 env.frame_skip=40" \
        --tracking-uri sqlite:////work/store/tts.db --runs /work/runs/tts [--threshold 0.8] [--budget-seconds 900]

For every seed, the configurations train at the same time, one per core (``os.sched_setaffinity``), and the
placement turns by one core from seed to seed, so no configuration always gets the same core. Each run is an
ordinary training run (``experiment/train.py`` with the configuration's overrides, ``seed`` and the shared
``--overrides``) recorded in the MLflow store; a run still short of the threshold after ``--budget-seconds`` of
training is stopped (Ctrl-C: KILLED, its evaluations kept). Before the runs, each configuration's bare env
rate (its env under uniformly random actions, through the same wrappers, no policy, no updates) is measured in
this process.

Per configuration and seed the table gives: training seconds (rollouts and updates, evaluation excluded) to the
first evaluation at or above the threshold, env steps then, the final success, training env steps per second,
that rate as a fraction of the bare rate, and the evaluation seconds. Written to
``benchmarks/results/time_to_success_<env>.md`` with the machine named.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import time
from pathlib import Path

import numpy as np
import torch
from result_tables import RESULTS, publish

from ideas.config import spec_from_overrides
from ideas.envs.registry import make_env
from ideas.machine import describe
from ideas.study.time_to_success import THRESHOLDS, Evaluation, TrainingProcess, seconds_to, steps_to


def bare_rate(env_name: str, overrides: list[str], seconds: float) -> float:
    """Env steps per second of the env a configuration trains in (its ``env.*`` overrides applied) under uniformly
    random actions, for about ``seconds``."""
    spec = spec_from_overrides([f"env={env_name}", *(o for o in overrides if o.startswith("env."))])
    env = make_env(spec.env_name, spec.env_params)
    rng, steps = np.random.default_rng(0), 0
    env.reset(seed=0)
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def parse_config(text: str) -> tuple[str, list[str]]:
    """``label=override override …`` -> (label, overrides)."""
    label, _, overrides = text.partition("=")
    if not label:
        raise argparse.ArgumentTypeError(f"--config {text!r}: expected label=<overrides>")
    return label, shlex.split(overrides)


def run_seed(args: argparse.Namespace, seed: int, turn: int) -> dict[str, tuple[list[Evaluation], float, float]]:
    """Train every configuration on ``seed`` at once; per label (history, steps/s, evaluation seconds)."""
    cores = sorted(os.sched_getaffinity(0))
    processes = {}
    for i, (label, overrides) in enumerate(args.config):
        core = cores[(i + turn) % len(cores)]
        run_dir = args.runs / args.env / f"{label.replace(' ', '_')}-seed{seed}"
        common = [f"env={args.env}", f"seed={seed}", f"mlflow.experiment=time-to-success-{args.env}"]
        processes[label] = TrainingProcess([*common, *args.overrides, *overrides], run_dir, args.tracking_uri, [core])
    while any(p.poll() is None for p in processes.values()):
        time.sleep(args.poll_seconds)
        stop_all_if_one_failed(processes, seed)
        for process in processes.values():
            history = process.history()
            past_budget = history and history[-1].train_seconds > args.budget_seconds
            if process.poll() is None and past_budget and seconds_to(args.threshold, history) is None:
                process.stop()
    results = {}
    for label, process in processes.items():
        process.wait()
        results[label] = (process.history(), *rates(process))
    return results


def stop_all_if_one_failed(processes: dict[str, TrainingProcess], seed: int) -> None:
    """Stop every run and exit with one line if a run ended on its own with an error (a bad override, a crash):
    a table without it would compare nothing."""
    failures = {label: failure for label, p in processes.items() if (failure := p.failure())}
    if not failures:
        return
    for process in processes.values():
        process.stop()
    label, failure = next(iter(failures.items()))
    raise SystemExit(f"error: {label!r}, seed {seed}: {failure}")


def rates(process: TrainingProcess) -> tuple[float, float]:
    """The run's training env steps per second (all epochs) and its evaluation seconds in all."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(process.tracking_uri)
    run_id = process.run_id()
    if run_id is None:
        return float("nan"), float("nan")
    steps = [m.value for m in client.get_metric_history(run_id, "time/env_steps")]
    seconds = [m.value for m in client.get_metric_history(run_id, "time/train_seconds")]
    evaluation = sum(m.value for m in client.get_metric_history(run_id, "time/eval_seconds"))
    return (steps[-1] / seconds[-1] if seconds else float("nan")), evaluation


def table(args: argparse.Namespace, results: dict[int, dict], bare: dict[str, float]) -> list[str]:
    lines = [
        f"## Time to {args.threshold:g} on {args.env}, side by side (`python benchmarks/time_to_success.py`)",
        "",
        f"Machine: {describe(torch.device('cpu'))}. Env {args.env}, threshold {args.threshold}, training budget"
        f" {args.budget_seconds:.0f} s per run, seeds {', '.join(map(str, results))}; configurations side by side,"
        " one per core. Bare env rate: its env under random actions, no policy, no updates.",
        "",
        "| configuration | overrides | seed | seconds to threshold | env steps then | final success | env steps/s"
        " | bare env steps/s | fraction of bare | evaluation s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, overrides in args.config:
        reached = []
        for seed, by_label in results.items():
            history, rate, evaluation = by_label[label]
            seconds, steps = seconds_to(args.threshold, history), steps_to(args.threshold, history)
            reached.append(seconds)
            final = history[-1].success if history else float("nan")
            lines.append(
                f"| {label} | `{' '.join(overrides) or '(defaults)'}` | {seed} | {_cell(seconds, '.0f')} |"
                f" {_cell(steps, 'd')} | {final:.2f} | {rate:.0f} | {bare[label]:.0f} | {rate / bare[label]:.2f} |"
                f" {evaluation:.0f} |"
            )
        got = [s for s in reached if s is not None]
        median = statistics.median(got) if len(got) == len(reached) else None
        summary = f"{_cell(median, '.0f')} ({len(got)} of {len(reached)} reached)"
        lines.append(f"| {label} | | median | {summary} | | | | | | |")
    return lines


def _cell(value: float | int | None, fmt: str) -> str:
    return "not reached" if value is None else format(value, fmt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, choices=sorted(THRESHOLDS))
    parser.add_argument("--config", type=parse_config, action="append", required=True, help="label=overrides")
    parser.add_argument("--seeds", type=int, nargs="+", required=True)
    parser.add_argument("--overrides", nargs="*", default=[], help="overrides of every run (e.g. n_epochs=30)")
    parser.add_argument("--threshold", type=float, default=None, help="default: the env's (THRESHOLDS)")
    parser.add_argument("--budget-seconds", type=float, default=900.0)
    parser.add_argument("--tracking-uri", required=True)
    parser.add_argument("--runs", type=Path, required=True, help="folder of the run directories")
    parser.add_argument("--poll-seconds", type=float, default=20.0)
    parser.add_argument("--bare-seconds", type=float, default=20.0, help="how long the bare rate is measured")
    parser.add_argument("--out", default=None, help="result name (default time_to_success_<env>)")
    parser.add_argument("--results-dir", type=Path, default=RESULTS, help="where the table is written")
    args = parser.parse_args()
    args.threshold = THRESHOLDS[args.env] if args.threshold is None else args.threshold
    bare = {label: bare_rate(args.env, overrides, args.bare_seconds) for label, overrides in args.config}
    results: dict[int, dict] = {}
    for turn, seed in enumerate(args.seeds):  # the table is rewritten after every seed: a stopped run keeps it
        results[seed] = run_seed(args, seed, turn)
        publish(args.out or f"time_to_success_{args.env}", table(args, results, bare), args.results_dir)


if __name__ == "__main__":
    main()
