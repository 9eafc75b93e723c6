"""Experiment tracking: MLflow on rank 0, a no-op tracker on every other rank.

``mlflow`` is imported only when a run starts (it takes seconds), so bad input fails fast.
"""

from __future__ import annotations

import fcntl
import os
import sqlite3
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from ideas.failures import first_line
from ideas.writable import unwritable_ancestor


class Tracker(Protocol):
    """What the framework needs from a tracking backend."""

    run_id: str | None

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Record scalar metrics at ``step`` (cumulative env steps)."""

    def log_artifact(self, path: Path) -> None:
        """Attach a file to the run."""

    def set_tag(self, key: str, value: str) -> None:
        """Set a tag on the run."""

    def logged_steps(self, key: str) -> set[int]:
        """The steps at which metric ``key`` was logged."""

    def end(self, status: str) -> None:
        """Close the run as FINISHED, FAILED or KILLED."""


class NullTracker:
    """Records nothing (workers other than rank 0)."""

    run_id: str | None = None

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Ignore metrics."""

    def log_artifact(self, path: Path) -> None:
        """Ignore artifacts."""

    def set_tag(self, key: str, value: str) -> None:
        """Ignore tags."""

    def logged_steps(self, key: str) -> set[int]:
        """Nothing is logged."""
        return set()

    def end(self, status: str) -> None:
        """Nothing to close."""


# Bounded HTTP retries for a tracking server (MLflow's own defaults retry for minutes); a user's settings win.
HTTP_RETRIES = {
    "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "2",
    "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "1",
    "MLFLOW_HTTP_REQUEST_TIMEOUT": "10",
}


class MlflowTracker:
    """One MLflow run: params, tags, per-epoch metrics and artifacts.

    An unreachable store does not stop training: each call is tried once with bounded retries
    (:data:`HTTP_RETRIES`), a failure prints one warning line, and metrics wait in memory to be sent with the
    next epoch's. Whatever is still unsent at the end stays in the run's ``checkpoint.pt`` (its history), and
    ``resume=<run dir>`` logs it and closes the run once the store is back.
    """

    def __init__(
        self,
        tracking_uri: str,
        experiment: str,
        params: Mapping[str, Any],
        tags: Mapping[str, str],
        resume_run_id: str | None = None,
    ) -> None:
        """Start a new run with ``params`` and ``tags``, or reopen ``resume_run_id`` (its params stay)."""
        for key, value in HTTP_RETRIES.items():
            os.environ.setdefault(key, value)
        import mlflow

        self._mlflow = mlflow
        self._pending: list[tuple[dict[str, float], int, int]] = []
        mlflow.set_tracking_uri(tracking_uri)
        if resume_run_id is not None:
            self.run_id = mlflow.start_run(run_id=resume_run_id).info.run_id
            return
        with store_lock(tracking_uri):
            mlflow.set_experiment(experiment)
            self.run_id = mlflow.start_run(tags=dict(tags)).info.run_id
        try:
            mlflow.log_params({k: param_text(v) for k, v in params.items()})
        except BaseException:
            self.end("FAILED")
            raise

    def logged_steps(self, key: str) -> set[int]:
        """The steps at which metric ``key`` was logged in this run."""
        return {m.step for m in self._mlflow.MlflowClient().get_metric_history(self.run_id, key)}

    @property
    def unsent_epochs(self) -> int:
        """Epochs whose metrics could not be sent yet."""
        return len(self._pending)

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Record scalar metrics at ``step`` (with the time they were produced), after any still unsent."""
        self._pending.append((dict(metrics), step, int(time.time() * 1000)))
        self._send_pending()

    def _send_pending(self) -> bool:
        from mlflow.entities import Metric

        client = self._mlflow.MlflowClient()
        while self._pending:
            metrics, step, stamp = self._pending[0]
            batch = [Metric(key, float(value), stamp, step) for key, value in metrics.items()]
            if not self._attempt(f"metrics of step {step}", client.log_batch, self.run_id, metrics=batch):
                return False
            self._pending.pop(0)
        return True

    def _attempt(self, what: str, call: Any, *args: Any, **kwargs: Any) -> bool:
        try:
            call(*args, **kwargs)
        except Exception as exc:  # an unreachable or failing store: training goes on
            reason = first_line(exc, 200)
            print(
                f"warning: tracking: could not record {what} ({reason}); training continues, "
                f"{len(self._pending)} epoch(s) of metrics waiting",
                file=sys.stderr,
            )
            return False
        return True

    def log_artifact(self, path: Path) -> None:
        """Upload one file (a failure is reported, not raised)."""
        self._attempt(f"artifact {path.name}", self._mlflow.log_artifact, str(path))

    def set_tag(self, key: str, value: str) -> None:
        """Set a tag on the run (a failure is reported, not raised)."""
        self._attempt(f"tag {key}", self._mlflow.set_tag, key, value)

    def end(self, status: str) -> None:
        """Close the run with ``status``; with metrics still unsent it stays open, to be closed on resume."""
        if self._mlflow.active_run() is None:
            return
        if not self._send_pending():
            print(
                f"warning: tracking: {self.unsent_epochs} epoch(s) of metrics and the run's end ({status}) were not "
                "recorded; they are in the run's checkpoint.pt, and resume=<run dir> records them once the store "
                "is back",
                file=sys.stderr,
            )
            return
        if not self._attempt(f"the run's end ({status})", self._mlflow.end_run, status=status):
            print("warning: tracking: resume=<run dir> closes the run once the store is back", file=sys.stderr)


def tracking_uri_problem(uri: str) -> str | None:
    """One line if runs cannot be recorded at ``uri`` (malformed, unwritable, unreachable), else None."""
    fix = "set mlflow.tracking_uri to sqlite:///<file> or http(s)://<server>"
    scheme, sep, rest = uri.partition(":")
    if not sep or scheme not in ("sqlite", "file", "http", "https", "databricks"):
        return f"mlflow.tracking_uri={uri} is not a tracking URI MLflow knows; {fix}"
    if scheme == "sqlite":
        if not rest.startswith("///") or len(rest) <= 3:
            return f"mlflow.tracking_uri={uri} is malformed (expected sqlite:///<path of the .db file>); {fix}"
        db = Path(rest[3:])
        return _unwritable(db.parent, uri, fix) or _damaged_store(db, uri)
    if scheme == "file":
        if os.environ.get("MLFLOW_ALLOW_FILE_STORE", "").lower() != "true":
            return (
                f"mlflow.tracking_uri={uri}: MLflow {_mlflow_version()} refuses its file store (maintenance mode); "
                f"{fix} (or set MLFLOW_ALLOW_FILE_STORE=true to use it anyway)"
            )
        return _unwritable(Path(rest.removeprefix("//")), uri, fix)
    if scheme in ("http", "https"):
        return _unreachable(uri, fix)
    return None


def _unwritable(folder: Path, uri: str, fix: str) -> str | None:
    blocker = unwritable_ancestor(folder)
    return None if blocker is None else f"mlflow.tracking_uri={uri}: {blocker} is not a writable folder; {fix}"


def experiment_problem(uri: str, experiment: str) -> str | None:
    """One line if ``experiment`` was deleted in the SQLite store at ``uri`` (MLflow refuses to log into it)."""
    db = Path(uri.removeprefix("sqlite:///"))
    if not uri.startswith("sqlite:///") or not db.exists():
        return None
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
        row = connection.execute(
            "SELECT experiment_id, lifecycle_stage FROM experiments WHERE name = ?", (experiment,)
        ).fetchone()
    if row is None or row[1] != "deleted":
        return None
    return (
        f"mlflow.experiment={experiment} was deleted in {db}; restore it "
        f"(mlflow experiments restore --experiment-id {row[0]}) or choose another name"
    )


def _damaged_store(db: Path, uri: str) -> str | None:
    """One line if the SQLite file ``db`` exists but is no complete MLflow store (e.g. a migration was cut off)."""
    if not db.exists():
        return None
    fix = f"move it away (mv {db} {db}.broken) and start again, or choose another mlflow.tracking_uri"
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
            tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            versions = connection.execute("SELECT count(*) FROM alembic_version").fetchone()[0] if tables else 0
    except sqlite3.Error as exc:
        return f"mlflow.tracking_uri={uri}: {db} is not a readable SQLite store ({exc}); {fix}"
    leftovers = sorted(t for t in tables if t.startswith("_alembic_tmp"))
    if leftovers or "alembic_version" not in tables or versions != 1:
        what = f"an interrupted migration left {leftovers[0]}" if leftovers else "no complete MLflow schema"
        return f"mlflow.tracking_uri={uri}: the store {db} is damaged ({what}); {fix}"
    return None


def _mlflow_version() -> str:
    from importlib.metadata import version

    return version("mlflow")


def _unreachable(uri: str, fix: str) -> str | None:
    import urllib.error
    import urllib.request

    try:
        urllib.request.urlopen(uri.rstrip("/") + "/health", timeout=5).close()
    except (urllib.error.URLError, OSError, ValueError) as exc:
        return f"mlflow.tracking_uri={uri} is unreachable ({getattr(exc, 'reason', exc)}); start the server or {fix}"
    return None


@contextmanager
def store_lock(tracking_uri: str) -> Iterator[None]:
    """Serialise the creation of an SQLite store, and make it atomic as seen from outside.

    Parallel runs on a new ``mlflow.db`` would race its migrations, and a Ctrl-C during them would leave a
    half-migrated file that no run can open. Under the lock, a missing store is built in a temporary file and
    renamed into place only when complete; an interrupted build leaves no store, and the next run builds it.
    """
    if not tracking_uri.startswith("sqlite:///"):
        yield
        return
    db = Path(tracking_uri.removeprefix("sqlite:///"))
    db.parent.mkdir(parents=True, exist_ok=True)
    with open(db.with_name(db.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not db.exists():
                _build_store(db)
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _build_store(db: Path) -> None:
    """Create and migrate a new SQLite store in a temporary file beside ``db``, then rename it to ``db``."""
    from mlflow.tracking import MlflowClient

    tmp = db.with_name(f".{db.name}.creating-{os.getpid()}")
    try:
        MlflowClient(f"sqlite:///{tmp}").search_experiments()  # runs the migrations, adds the Default experiment
        os.replace(tmp, db)
    finally:
        tmp.unlink(missing_ok=True)


def mark_run_failed(tracking_uri: str, run_id: str, reason: str) -> None:
    """Mark ``run_id`` FAILED from a process that does not own it (a crashing MPI worker), with its reason
    in the tag ``ideas.failure``."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri)
    client.set_tag(run_id, "ideas.failure", reason)
    client.set_terminated(run_id, status="FAILED")


def param_text(value: Any) -> str:
    """A setting as the run logs it: ``[256,256]`` for a sequence (as typed on the command line), else ``str``."""
    if isinstance(value, list | tuple):
        return "[" + ",".join(str(v) for v in value) + "]"
    return str(value)
