"""The MLflow store under faults: atomic creation under Ctrl-C, damaged stores, refused URIs, a tracking
server that goes away mid-run."""

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from ideas.tracking import tracking_uri_problem
from tests.conftest import TINY, TRAIN, experiment_id, run_train, tracking_uri


def test_ctrl_c_while_the_store_is_created_never_leaves_a_broken_store(tmp_path):
    uri = tracking_uri(tmp_path)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), *TINY, f"mlflow.tracking_uri={uri}", f"hydra.run.dir={tmp_path / 'out'}"]
    for delay in (2.5, 3.0, 3.5, 4.0, 4.5, 5.0):
        if (tmp_path / "mlflow.db").exists():
            (tmp_path / "mlflow.db").unlink()
        for leftover in (tmp_path / "out").glob("run.lock"):
            leftover.unlink()
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path, env=env)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
        assert tracking_uri_problem(uri) is None, f"Ctrl-C after {delay} s: {tracking_uri_problem(uri)}"
        assert not list(tmp_path.glob(".mlflow.db.creating-*"))


def test_a_half_migrated_store_is_named_in_one_line(tmp_path):
    db = tmp_path / "mlflow.db"
    with sqlite3.connect(db) as connection:
        connection.execute("CREATE TABLE alembic_version (version_num VARCHAR(32))")
        connection.execute("INSERT INTO alembic_version VALUES ('abc')")
        connection.execute("CREATE TABLE _alembic_tmp_tags (key VARCHAR(250))")
    result = run_train(tmp_path, *TINY, timeout=60)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, result.stderr
    assert "is damaged (an interrupted migration left _alembic_tmp_tags)" in errors[0]
    assert f"mv {db} {db}.broken" in errors[0]


def test_file_store_uris_are_refused_in_one_line(tmp_path):
    result = run_train(tmp_path, *TINY, f"mlflow.tracking_uri=file:{tmp_path / 'mlruns'}", timeout=60)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "refuses its file store" in errors[0], result.stderr


def test_a_deleted_experiment_is_named_with_the_fix(tmp_path):
    assert run_train(tmp_path, *TINY, "mlflow.experiment=gone").returncode == 0
    client = MlflowClient(tracking_uri(tmp_path))
    client.delete_experiment(experiment_id(tmp_path, "gone"))
    result = run_train(tmp_path, *TINY, "mlflow.experiment=gone", f"hydra.run.dir={tmp_path / 'again'}", timeout=60)
    assert result.returncode == 2
    assert "error: mlflow.experiment=gone was deleted" in result.stderr
    assert "mlflow experiments restore" in result.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(tmp_path: Path, port: int) -> subprocess.Popen:
    """A local MLflow tracking server on 127.0.0.1:<port>, ready when this returns."""
    cmd = [sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1"]
    cmd += ["--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}", "--default-artifact-root", str(tmp_path)]
    server = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 90
    while tracking_uri_problem(f"http://127.0.0.1:{port}") is not None:
        if time.monotonic() > deadline or server.poll() is not None:
            stop(server)
            pytest.fail("the MLflow server did not start")
        time.sleep(0.5)
    return server


def stop(server: subprocess.Popen) -> None:
    os.killpg(server.pid, signal.SIGKILL)
    server.wait()


def test_a_server_outage_does_not_stall_training_and_resume_records_the_rest(tmp_path):
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    server = start_server(tmp_path, port)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), *TINY, "n_epochs=8", f"mlflow.tracking_uri={uri}", f"hydra.run.dir={out}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    try:
        client = MlflowClient(uri)
        deadline = time.monotonic() + 120
        while not client.search_experiments(filter_string="name = 'ideas'") or not client.search_runs(
            [client.get_experiment_by_name("ideas").experiment_id]
        ):
            assert time.monotonic() < deadline, "the run never started"
            time.sleep(0.3)
        run_id = client.search_runs([client.get_experiment_by_name("ideas").experiment_id])[0].info.run_id
    finally:
        stop(server)
    outage = time.monotonic()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    assert time.monotonic() - outage < 120  # bounded retries, no stall of minutes
    assert "warning: tracking: could not record" in err
    assert "resume=<run dir> records them once the store is back" in err

    server = start_server(tmp_path, port)
    try:
        resumed = run_train(tmp_path, f"resume={out}", f"mlflow.tracking_uri={uri}", timeout=180)
        assert resumed.returncode == 0, resumed.stderr[-2000:]
        run = MlflowClient(uri).get_run(run_id)
        assert run.info.status == "FINISHED"
        steps = [m.step for m in MlflowClient(uri).get_metric_history(run_id, "time/epoch")]
        assert sorted(steps) == [50 * k for k in range(1, 9)]  # every epoch once, none lost, none twice
    finally:
        stop(server)
