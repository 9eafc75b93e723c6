"""The MLflow store under faults: atomic creation under Ctrl-C, damaged, locked and in-memory stores, refused
URIs, a tracking server that goes away mid-run, artifacts that cannot be logged, MLflow's own log lines."""

import http.server
import logging
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from ideas.store_checks import SUPPORTED, experiment_problem, tracking_uri_problem
from ideas.tracking import MlflowTracker, quiet_mlflow_logs
from tests.conftest import TINY, TRAIN, experiment_id, run_train, seed_store, tracking_uri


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


@pytest.fixture
def store(tmp_path) -> str:
    """The tracking URI of a test's own copy of an empty, migrated store."""
    seed_store(tmp_path)
    return tracking_uri(tmp_path)


def fake_store(tmp_path: Path) -> Path:
    """An SQLite file that passes the store check (one alembic version), without MLflow's migrations."""
    db = tmp_path / "mlflow.db"
    with closing(sqlite3.connect(db)) as connection, connection:
        connection.execute("CREATE TABLE alembic_version (version_num VARCHAR(32))")
        connection.execute("INSERT INTO alembic_version VALUES ('abc')")
    return db


def exclusive_lock(db: Path) -> sqlite3.Connection:
    """Another writer holding ``db``: an open EXCLUSIVE transaction (rollback() releases it)."""
    connection = sqlite3.connect(db, isolation_level=None, check_same_thread=False)
    connection.execute("BEGIN EXCLUSIVE")
    return connection


def test_an_in_memory_store_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for uri in ("sqlite:///:memory:", "sqlite:///file::memory:?cache=shared"):
        assert "is an in-memory database: the run would be lost" in tracking_uri_problem(uri)
    assert list(tmp_path.iterdir()) == []
    result = run_train(tmp_path, *TINY, "mlflow.tracking_uri=sqlite:///:memory:", timeout=120)
    assert result.returncode == 2
    (error,) = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert error.startswith("error: mlflow.tracking_uri=sqlite:///") and ":memory: is an in-memory database" in error
    assert list(tmp_path.iterdir()) == []  # no ':memory:' file, no run folder


def test_a_locked_store_is_waited_for_then_named_as_locked_not_damaged(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("ideas.store_checks.LOCK_WAIT_S", 2.0)
    monkeypatch.setattr("ideas.store_checks.LOCK_NOTICE_S", 0.5)
    db = fake_store(tmp_path)
    holder = exclusive_lock(db)
    started = time.monotonic()
    problem = tracking_uri_problem(tracking_uri(tmp_path))
    assert time.monotonic() - started >= 2.0
    holder.rollback()
    assert problem == (
        f"mlflow.tracking_uri={tracking_uri(tmp_path)}: {db} is locked by another process (still after 2 s); "
        "start again once that process is done with it"
    )
    notices = capsys.readouterr().err.splitlines()
    assert 2 <= len(notices) <= 5 and all(line.startswith("waiting: tracking: ") for line in notices)
    assert f"{db} is locked by another process; retrying for up to 2 s (0 s so far)" in notices[0]
    assert tracking_uri_problem(tracking_uri(tmp_path)) is None  # free again: a healthy store


def test_a_store_freed_while_waiting_is_used(tmp_path, monkeypatch):
    monkeypatch.setattr("ideas.store_checks.LOCK_WAIT_S", 60.0)
    holder = exclusive_lock(fake_store(tmp_path))
    threading.Timer(1.0, holder.rollback).start()
    started = time.monotonic()
    assert tracking_uri_problem(tracking_uri(tmp_path)) is None
    assert 1.0 <= time.monotonic() - started < 30


def test_a_store_locked_mid_run_costs_one_warning_line_and_no_traceback(store, tmp_path, capfd):
    tracker = MlflowTracker(store, "busy", {"seed": 1}, {})
    holder = exclusive_lock(tmp_path / "mlflow.db")
    try:
        capfd.readouterr()
        tracker.log_metrics({"m": 1.0}, step=1)  # MLflow waits 20 s for the lock, then gives up
        err = capfd.readouterr().err
    finally:
        holder.rollback()
    assert err.count("\n") == 1, err
    assert err.startswith("warning: tracking: could not record metrics of step 1 (") and "database is locked" in err
    tracker.log_metrics({"m": 2.0}, step=2)  # the lock is gone: both epochs are sent
    tracker.end("FINISHED")
    assert sorted(m.step for m in MlflowClient(store).get_metric_history(tracker.run_id, "m")) == [1, 2]


def test_mlflows_start_up_lines_are_replaced_by_one_of_ours(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    uri = tracking_uri(tmp_path)
    MlflowTracker(uri, "first", {"seed": 1}, {}).end("FINISHED")
    out, err = capfd.readouterr()
    artifacts = MlflowClient(uri).get_experiment_by_name("first").artifact_location
    assert artifacts == (tmp_path / "mlflow.db.artifacts" / "first").as_uri()  # beside its store
    assert out == f"tracking: new experiment 'first' in new MLflow store {uri}; its artifacts go to {artifacts}\n"
    assert err == ""  # no "Creating initial MLflow database tables...", no "Experiment with name ... does not exist"
    MlflowTracker(uri, "first", {"seed": 2}, {}).end("FINISHED")
    assert capfd.readouterr() == ("", "")
    MlflowTracker(uri, "second", {"seed": 1}, {}).end("FINISHED")
    assert capfd.readouterr().out.startswith(f"tracking: new experiment 'second' in {uri}; its artifacts go to ")


def test_artifacts_that_cannot_be_logged_are_named_in_the_summary_and_a_tag(store, tmp_path, capfd):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    MlflowClient(store).create_experiment("blocked", artifact_location=str(blocker / "mlruns"))
    config = tmp_path / "config.yaml"
    config.write_text("seed: 1\n")
    tracker = MlflowTracker(store, "blocked", {"seed": 1}, {})
    tracker.log_artifact(config)
    tracker.end("FINISHED")
    out, err = capfd.readouterr()
    assert err.startswith("warning: tracking: could not record artifact config.yaml (")
    assert err.rstrip().endswith("; the file stays in the run directory")
    assert out.startswith("  not in MLflow: config.yaml (") and out.endswith("); they are only in the run directory\n")
    run = MlflowClient(store).get_run(tracker.run_id)
    assert run.info.status == "FINISHED"
    assert run.data.tags["ideas.artifacts_missing"].startswith("config.yaml (")


class Answers(http.server.BaseHTTPRequestHandler):
    """A web server that answers every GET with ``status`` and ``body``."""

    status = 404
    body = b"<html>not here</html>"

    def do_GET(self) -> None:
        self.send_response(self.status)
        self.end_headers()
        self.wfile.write(self.body)

    def log_message(self, *args) -> None:
        """Quiet."""


@contextmanager
def web_server(status: int, body: bytes) -> Iterator[str]:
    handler = type("Handler", (Answers,), {"status": status, "body": body})
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


def test_a_web_server_that_is_not_mlflow_is_named_in_one_line():
    with web_server(404, b"<html>not here</html>") as uri:
        assert tracking_uri_problem(uri) == (
            f"mlflow.tracking_uri={uri} answers, but is not an MLflow tracking server "
            "(GET /api/2.0/mlflow/experiments/search: HTTP 404); point it at the server started by mlflow server, "
            f"or {SUPPORTED}"
        )
    with web_server(200, b"<html>a web page</html>") as uri:
        assert "is not an MLflow tracking server (GET /api/2.0/mlflow/experiments/search: not JSON)" in (
            tracking_uri_problem(uri)
        )
    with web_server(401, b"{}") as uri:
        assert "refused this user (HTTP 401); set MLFLOW_TRACKING_USERNAME" in tracking_uri_problem(uri)
    with web_server(200, b'{"experiments": []}') as uri:  # what MLflow's server answers
        assert tracking_uri_problem(uri) is None


def test_database_uris_are_mlflows_and_a_missing_driver_is_named():
    problem = tracking_uri_problem("postgresql://me:secret@db.example:5432/mlflow")
    assert problem.startswith("mlflow.tracking_uri=postgresql://me:***@db.example:5432/mlflow needs the database")
    assert "secret" not in problem and "; pip install psycopg[binary]" in problem
    assert "pip install PyMySQL" in tracking_uri_problem("mysql+pymysql://me@db.example/mlflow")
    assert "is malformed (" in tracking_uri_problem("postgresql+nodriver://db.example/mlflow")


def test_databricks_uris_need_credentials_and_a_workspace_path(tmp_path, monkeypatch):
    for key in ("DATABRICKS_HOST", "DATABRICKS_TOKEN", "DATABRICKS_CLIENT_SECRET"):
        monkeypatch.delenv(key, raising=False)
    config = tmp_path / "databrickscfg"
    monkeypatch.setenv("DATABRICKS_CONFIG_FILE", str(config))
    assert tracking_uri_problem("databricks") == (
        f"mlflow.tracking_uri=databricks has no Databricks credentials (no profile [DEFAULT] in {config}); "
        "set DATABRICKS_HOST and DATABRICKS_TOKEN, or add the profile with databricks configure"
    )
    assert "add the profile with databricks configure --profile work" in tracking_uri_problem("databricks://work")
    config.write_text("[work]\nhost = https://x.cloud.databricks.com\ntoken = t\n")
    assert tracking_uri_problem("databricks://work") is None
    monkeypatch.setenv("DATABRICKS_HOST", "https://x.cloud.databricks.com")
    monkeypatch.setenv("DATABRICKS_TOKEN", "t")
    assert tracking_uri_problem("databricks") is None
    assert "is malformed" in tracking_uri_problem("databricks:work")
    assert experiment_problem("databricks", "ideas") == (
        "mlflow.experiment=ideas: a Databricks workspace names experiments by their path; "
        "pass one, e.g. mlflow.experiment=/Users/<you>/ideas"
    )
    assert experiment_problem("databricks://work", "/Users/me/ideas") is None


def test_mlflows_sqlalchemy_tracebacks_are_filtered_and_its_warnings_kept(capfd):
    quiet_mlflow_logs()
    quiet_mlflow_logs()  # once is enough: no second filter
    logger = logging.getLogger("mlflow.store.db.utils")
    assert len(logger.filters) == 1
    try:
        raise RuntimeError("database is locked")
    except RuntimeError:
        logger.exception("SQLAlchemy database error. The following exception is caught.")
    logger.info("Creating initial MLflow database tables...")
    logger.warning("something MLflow wants said")
    err = capfd.readouterr().err
    assert "Traceback" not in err and "Creating initial" not in err and "something MLflow wants said" in err


def test_an_empty_store_file_is_a_new_store_not_a_damaged_one(tmp_path):
    (tmp_path / "mlflow.db").touch()  # what `touch` makes, and what MLflow itself leaves before its first tables
    assert tracking_uri_problem(tracking_uri(tmp_path)) is None
    result = run_train(tmp_path, *TINY, "n_epochs=1")
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs([experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"


def test_two_sqlite_stores_of_one_folder_keep_their_artifacts_apart_beside_themselves(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("a.db", "b.db"):
        MlflowTracker(f"sqlite:///{tmp_path / name}", "ideas", {"seed": 1}, {}).end("FINISHED")
    locations = [MlflowClient(f"sqlite:///{tmp_path / n}").get_experiment_by_name("ideas").artifact_location
                 for n in ("a.db", "b.db")]
    assert locations == [(tmp_path / f"{n}.artifacts" / "ideas").as_uri() for n in ("a.db", "b.db")]
    assert not (tmp_path / "mlruns").exists()


def test_a_resumed_run_keeps_its_old_failure_as_history_not_as_its_failure(tmp_path):
    uri = tracking_uri(tmp_path)
    first = MlflowTracker(uri, "ideas", {"seed": 1}, {})
    first.set_tag("ideas.failure", "rank 0: OSError: No space left on device")
    first.end("FAILED")
    resumed = MlflowTracker(uri, "ideas", {}, {}, resume_run_id=first.run_id)
    resumed.retire_failure(epoch=3)
    resumed.end("FINISHED")
    tags = MlflowClient(uri).get_run(first.run_id).data.tags
    assert "ideas.failure" not in tags
    assert tags["ideas.failure.before_epoch_4"] == "rank 0: OSError: No space left on device"
