"""MPI scaling on FetchReach: env-step throughput and time to 0.9 test success with 1 and 2 workers.

    python benchmarks/mpi_scaling.py [--seeds 1 2] [--workers 1 2]

Every run is an ordinary ``experiment/train.py`` run (``mpiexec -n N`` for N > 1) into a temporary MLflow
store; throughput is the median of the per-epoch ``time/steps_per_s`` (env steps of all workers per
second of rollouts and updates, evaluation excluded), time to 0.9 is the MLflow timestamp of the first epoch
at or above 0.9 minus the run's start. Prints a markdown table and writes it to benchmarks/results/.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from mlflow.tracking import MlflowClient
from result_tables import publish

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "experiment" / "train.py"


def run(workers: int, seed: int, store: Path) -> dict[str, float]:
    uri = f"sqlite:///{store / 'mlflow.db'}"
    experiment = f"w{workers}-s{seed}"
    cmd = [sys.executable, str(TRAIN), f"seed={seed}", "n_epochs=6", "epoch_steps=500", "eval_episodes=10"]
    cmd += [f"mlflow.tracking_uri={uri}", f"mlflow.experiment={experiment}", f"hydra.run.dir={store / experiment}"]
    if workers > 1:
        mpiexec = shutil.which("mpiexec") or str(Path(sys.executable).parent / "mpiexec")
        cmd = [mpiexec, "-n", str(workers), *cmd]
    subprocess.run(cmd, check=True, capture_output=True, cwd=store)
    client = MlflowClient(uri)
    (r,) = client.search_runs([client.get_experiment_by_name(experiment).experiment_id])
    rates = [m.value for m in client.get_metric_history(r.info.run_id, "time/steps_per_s")]
    success = client.get_metric_history(r.info.run_id, "test/success_rate")
    reached = [m for m in success if m.value >= 0.9]
    to_threshold = (reached[0].timestamp - r.info.start_time) / 1000 if reached else float("inf")
    steps = reached[0].step if reached else float("inf")
    return {"rate": statistics.median(rates), "time": to_threshold, "steps": steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    results: dict[int, list[dict[str, float]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            for workers in args.workers:
                results.setdefault(workers, []).append(run(workers, seed, Path(tmp)))
                print(f"workers={workers} seed={seed}: {results[workers][-1]}", flush=True)
    base = statistics.median(r["rate"] for r in results[args.workers[0]])
    lines = [
        "## MPI scaling (`python benchmarks/mpi_scaling.py`)",
        "",
        f"FetchReach, sac defaults, seeds {args.seeds}, medians over seeds; one torch thread per worker.",
        "",
        "| workers | env steps/s (all workers) | throughput ratio | time to 0.9 success | env steps to 0.9 |",
        "|---|---|---|---|---|",
    ]
    for workers, rows in results.items():
        rate = statistics.median(r["rate"] for r in rows)
        time_to = statistics.median(r["time"] for r in rows)
        steps = statistics.median(r["steps"] for r in rows)
        lines.append(f"| {workers} | {rate:.1f} | {rate / base:.2f}× | {time_to:.1f} s | {steps:.0f} |")
    publish("mpi_scaling", lines)


if __name__ == "__main__":
    main()
