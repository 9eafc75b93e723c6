"""The time-to-success benchmark end to end on a tiny budget: two configurations side by side on two seeds,
every run an MLflow run, the table read from their histories."""

import subprocess
import sys

import pytest
from mlflow.tracking import MlflowClient

from ideas.study.time_to_success import Evaluation
from tests.conftest import ROOT, TINY, load_script


def test_two_configurations_train_side_by_side_and_the_table_reads_their_runs(tmp_path):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    command = [
        sys.executable, str(ROOT / "benchmarks" / "time_to_success.py"), "--env", "FetchReach", "--seeds", "3", "4",
        "--config", "small=algorithm.hidden=[16,16]", "--config", "wide=algorithm.hidden=[64,64]",
        "--overrides", *(o for o in TINY if not o.startswith("algorithm.hidden")), "--threshold", "0.0",
        "--tracking-uri", uri, "--runs", str(tmp_path / "runs"), "--poll-seconds", "0.5", "--bare-seconds", "1",
        "--results-dir", str(tmp_path / "results"),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("time-to-success-FetchReach").experiment_id])
    assert sorted((r.data.params["algorithm.hidden"], r.data.params["seed"]) for r in runs) == [
        ("[16,16]", "3"), ("[16,16]", "4"), ("[64,64]", "3"), ("[64,64]", "4")]
    table = (tmp_path / "results" / "time_to_success_FetchReach.md").read_text()
    rows = [line for line in table.splitlines() if line.startswith(("| small |", "| wide |"))]
    assert len(rows) == 6  # two seeds and a median per configuration
    # Threshold 0: the first evaluation reaches it, after the run's first epoch of training.
    for run in runs:
        first = client.get_metric_history(run.info.run_id, "time/train_seconds")[0].value
        label = "small" if run.data.params["algorithm.hidden"] == "[16,16]" else "wide"
        assert any(r.startswith(f"| {label} |") and f"| {run.data.params['seed']} | {first:.0f} | 50 |" in r
                   for r in rows)
    assert "2 of 2 reached" in table and "Bare env rate: its env under random actions" in table


def test_the_table_is_rewritten_after_every_seed_so_a_stopped_benchmark_keeps_the_seeds_it_finished(
    tmp_path, monkeypatch
):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))  # its sibling result_tables, as when run as a script
    bench = load_script("benchmarks/time_to_success.py")
    history = [Evaluation(500, 4.0, 0.5), Evaluation(1000, 9.0, 0.95)]

    def one_seed(args, seed, turn):
        if seed == 4:
            raise KeyboardInterrupt  # the benchmark stopped during the second seed
        return {label: (history, 110.0, 3.0) for label, _ in args.config}

    monkeypatch.setattr(bench, "bare_rate", lambda env, overrides, seconds: 1000.0)
    monkeypatch.setattr(bench, "run_seed", one_seed)
    monkeypatch.setattr(sys, "argv", [
        "time_to_success.py", "--env", "FetchReach", "--seeds", "3", "4", "--config", "small=algorithm.hidden=[16]",
        "--tracking-uri", "sqlite:///unused.db", "--runs", str(tmp_path), "--results-dir", str(tmp_path),
    ])
    with pytest.raises(KeyboardInterrupt):
        bench.main()
    table = (tmp_path / "time_to_success_FetchReach.md").read_text()
    assert "seeds 3;" in table
    assert "| small | `algorithm.hidden=[16]` | 3 | 9 | 1000 | 0.95 | 110 | 1000 | 0.11 | 3 |" in table
    assert "| small | | median | 9 (1 of 1 reached) |" in table


def test_a_run_that_fails_stops_the_others_and_is_named_in_one_line(tmp_path):
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    command = [
        sys.executable, str(ROOT / "benchmarks" / "time_to_success.py"), "--env", "FetchReach", "--seeds", "3",
        "--config", "long, with a comma=n_epochs=1000", "--config", "broken=algorithm.batch_size=0",
        "--overrides", *(o for o in TINY if not o.startswith("n_epochs")), "--tracking-uri", uri,
        "--runs", str(tmp_path / "runs"), "--poll-seconds", "0.5", "--bare-seconds", "1",
        "--results-dir", str(tmp_path / "results"),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode != 0
    assert result.stderr.strip().splitlines()[-1].startswith("error: 'broken', seed 3: the run in ")
    assert not (tmp_path / "results").exists()
    long_run = tmp_path / "runs" / "FetchReach" / "long,_with_a_comma-seed3"
    assert "Ambiguous value" not in (long_run.parent / f"{long_run.name}.out").read_text()
    if (tmp_path / "m.db").exists():
        client = MlflowClient(uri)
        assert all(r.info.status != "RUNNING" for r in client.search_runs(
            [e.experiment_id for e in client.search_experiments()]))
