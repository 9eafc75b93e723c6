"""Experiment tracking: MLflow on rank 0, a no-op tracker on every other rank.

``mlflow`` is imported only when a run starts (it takes seconds), so bad input fails fast.
"""

from __future__ import annotations

import fcntl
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
