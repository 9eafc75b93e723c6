"""Experiment tracking: MLflow on rank 0, a no-op tracker on every other rank.

``mlflow`` is imported only when a run starts (it takes seconds), so bad input fails fast.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol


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


class MlflowTracker:
    """One MLflow run: params, tags, per-epoch metrics and artifacts."""

    def __init__(
        self,
        tracking_uri: str,
        experiment: str,
        params: Mapping[str, Any],
        tags: Mapping[str, str],
        resume_run_id: str | None = None,
    ) -> None:
        """Start a new run with ``params`` and ``tags``, or reopen ``resume_run_id`` (its params stay)."""
        import mlflow

        self._mlflow = mlflow
        mlflow.set_tracking_uri(tracking_uri)
        if resume_run_id is not None:
            self.run_id = mlflow.start_run(run_id=resume_run_id).info.run_id
            return
        with store_lock(tracking_uri):
            mlflow.set_experiment(experiment)
            self.run_id = mlflow.start_run(tags=dict(tags)).info.run_id
        try:
            mlflow.log_params({k: _param_text(v) for k, v in params.items()})
        except BaseException:
            self.end("FAILED")
            raise

    def logged_steps(self, key: str) -> set[int]:
        """The steps at which metric ``key`` was logged in this run."""
        return {m.step for m in self._mlflow.MlflowClient().get_metric_history(self.run_id, key)}

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Record scalar metrics at ``step``."""
        self._mlflow.log_metrics(dict(metrics), step=step)

    def log_artifact(self, path: Path) -> None:
        """Upload one file."""
        self._mlflow.log_artifact(str(path))

    def set_tag(self, key: str, value: str) -> None:
        """Set a tag on the run."""
        self._mlflow.set_tag(key, value)

    def end(self, status: str) -> None:
        """Close the run with ``status``."""
        if self._mlflow.active_run() is not None:
            self._mlflow.end_run(status=status)


def tracking_uri_problem(uri: str) -> str | None:
    """One line if runs cannot be recorded at ``uri`` (malformed, unwritable, unreachable), else None."""
    fix = "set mlflow.tracking_uri to sqlite:///<file>, file:<folder> or http(s)://<server>"
    scheme, sep, rest = uri.partition(":")
    if not sep or scheme not in ("sqlite", "file", "http", "https", "databricks"):
        return f"mlflow.tracking_uri={uri} is not a tracking URI MLflow knows; {fix}"
    if scheme == "sqlite":
        if not rest.startswith("///") or len(rest) <= 3:
            return f"mlflow.tracking_uri={uri} is malformed (expected sqlite:///<path of the .db file>); {fix}"
        return _unwritable(Path(rest[3:]).parent, uri, fix)
    if scheme == "file":
        return _unwritable(Path(rest.removeprefix("//")), uri, fix)
    if scheme in ("http", "https"):
        return _unreachable(uri, fix)
    return None


def _unwritable(folder: Path, uri: str, fix: str) -> str | None:
    existing = folder.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.is_dir() and os.access(existing, os.W_OK):
        return None
    return f"mlflow.tracking_uri={uri}: {existing} is not a writable folder; {fix}"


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
    """Serialise the creation of an SQLite store: parallel runs on a new ``mlflow.db`` race its migrations."""
    if not tracking_uri.startswith("sqlite:///"):
        yield
        return
    db = Path(tracking_uri.removeprefix("sqlite:///"))
    db.parent.mkdir(parents=True, exist_ok=True)
    with open(db.with_name(db.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def mark_run_failed(tracking_uri: str, run_id: str) -> None:
    """Mark ``run_id`` FAILED from a process that does not own it (a crashing MPI worker)."""
    from mlflow.tracking import MlflowClient

    MlflowClient(tracking_uri).set_terminated(run_id, status="FAILED")


def _param_text(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ",".join(str(v) for v in value) + "]"
    return str(value)
