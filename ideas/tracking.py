"""Experiment tracking: MLflow on rank 0, a no-op tracker on every other rank (the store's checks before a run
starts: ``ideas/store_checks.py``).

``mlflow`` is imported only when a run starts (it takes seconds), so bad input fails fast.
"""

from __future__ import annotations

import fcntl
import logging
import os
import re
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol

from ideas.failures import first_line
from ideas.hyperparameters import typed_text
from ideas.store_checks import holds_store


class Tracker(Protocol):
    """What the framework needs from a tracking backend."""

    run_id: str | None

    def log_metrics(self, metrics: Mapping[str, float], step: int) -> None:
        """Record scalar metrics at ``step`` (cumulative env steps)."""

    def log_artifact(self, path: Path) -> None:
        """Attach a file to the run."""

    def set_tag(self, key: str, value: str) -> None:
        """Set a tag on the run."""

    def log_policy_model(self, policy: Path) -> None:
        """Log a run's ``policy.pt`` as its MLflow model ``policy`` (``ideas/mlflow_model.py``)."""

    def retire_failure(self, epoch: int) -> None:
        """A resumed run: keep its ``ideas.failure`` tag as ``ideas.failure.before_epoch_<epoch + 1>``."""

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

    def log_policy_model(self, policy: Path) -> None:
        """Ignore the model."""

    def retire_failure(self, epoch: int) -> None:
        """Nothing to retire."""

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

    An unreachable or busy store does not stop training: each call is tried once with bounded retries
    (:data:`HTTP_RETRIES`), a failure prints one warning line (MLflow's own tracebacks of it are silenced), and
    metrics wait in memory to be sent with the next epoch's. Whatever is still unsent at the end stays in the
    run's ``checkpoint.pt`` (its history), and ``resume=<run dir>`` logs it and closes the run once the store is
    back. Artifacts that could not be logged are named when the run ends, on stdout and in the tag
    ``ideas.artifacts_missing``.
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

        quiet_mlflow_logs()
        self._mlflow = mlflow
        self._pending: list[tuple[dict[str, float], int, int]] = []
        self._missing_artifacts: list[str] = []
        self._artifact_error = ""
        mlflow.set_tracking_uri(tracking_uri)
        if resume_run_id is not None:
            self.run_id = mlflow.start_run(run_id=resume_run_id).info.run_id
            return
        with store_lock(tracking_uri) as created:
            new_experiment = mlflow.get_experiment_by_name(experiment) is None
            artifacts = use_experiment(tracking_uri, experiment).artifact_location
            self.run_id = mlflow.start_run(tags=dict(tags)).info.run_id
        if new_experiment:
            where = f"new MLflow store {tracking_uri}" if created else tracking_uri
            print(f"tracking: new experiment '{experiment}' in {where}; its artifacts go to {artifacts}", flush=True)
        try:
            mlflow.log_params({k: typed_text(v) for k, v in params.items()})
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
            if self._attempt(f"metrics of step {step}", client.log_batch, self.run_id, metrics=batch):
                return False
            self._pending.pop(0)
        return True

    def _attempt(self, what: str, call: Any, *args: Any, then: str = "", **kwargs: Any) -> str | None:
        """``call(*args, **kwargs)``; on failure one warning line (ending in ``then``, by default how many
        epochs of metrics wait) and the reason is returned, else None."""
        try:
            call(*args, **kwargs)
        except Exception as exc:  # an unreachable or failing store: training goes on
            reason = first_line(exc, 200)
            then = then or f"training continues, {len(self._pending)} epoch(s) of metrics waiting"
            print(f"warning: tracking: could not record {what} ({reason}); {then}", file=sys.stderr)
            return reason
        return None

    def log_artifact(self, path: Path) -> None:
        """Upload one file (a failure is reported, not raised, and named again when the run ends)."""
        then = "the file stays in the run directory"
        reason = self._attempt(f"artifact {path.name}", self._mlflow.log_artifact, str(path), then=then)
        if reason is not None:
            self._missing_artifacts.append(path.name)
            self._artifact_error = reason

    def set_tag(self, key: str, value: str) -> None:
        """Set a tag on the run (a failure is reported, not raised)."""
        self._attempt(f"tag {key}", self._mlflow.set_tag, key, value)

    def retire_failure(self, epoch: int) -> None:
        """A resumed run: its ``ideas.failure`` tag (what stopped it) moves to ``ideas.failure.before_epoch_<E>``
        (E = ``epoch + 1``, where it continues), so a run that then finishes carries no failure."""
        client = self._mlflow.MlflowClient()
        reason = client.get_run(self.run_id).data.tags.get(FAILURE_TAG)
        if reason is not None:
            client.set_tag(self.run_id, f"{FAILURE_TAG}.before_epoch_{epoch + 1}", reason)
            client.delete_tag(self.run_id, FAILURE_TAG)

    def log_policy_model(self, policy: Path) -> None:
        """Log ``policy`` as the run's MLflow model ``policy`` (a failure is reported, not raised, and named
        again when the run ends)."""
        from ideas.mlflow_model import log_policy_model

        then = "policy.pt stays in the run directory and among the artifacts"
        reason = self._attempt("the MLflow model policy", log_policy_model, policy, then=then)
        if reason is not None:
            self._missing_artifacts.append("model policy")
            self._artifact_error = reason

    def end(self, status: str) -> None:
        """Close the run with ``status``; with metrics still unsent it stays open, to be closed on resume."""
        if self._mlflow.active_run() is None:
            return
        self._report_missing_artifacts()
        if not self._send_pending():
            print(
                f"warning: tracking: {self.unsent_epochs} epoch(s) of metrics and the run's end ({status}) were not "
                "recorded; they are in the run's checkpoint.pt, and resume=<run dir> records them once the store "
                "is back",
                file=sys.stderr,
            )
            return
        if self._attempt(f"the run's end ({status})", self._mlflow.end_run, status=status):
            print("warning: tracking: resume=<run dir> closes the run once the store is back", file=sys.stderr)

    def _report_missing_artifacts(self) -> None:
        """The artifacts that could not be logged, as a summary line and the tag ``ideas.artifacts_missing``."""
        if not self._missing_artifacts:
            return
        names = ", ".join(self._missing_artifacts)
        self.set_tag(MISSING_ARTIFACTS_TAG, f"{names} ({self._artifact_error})"[:500])
        print(f"  not in MLflow: {names} ({self._artifact_error}); they are only in the run directory", flush=True)


MISSING_ARTIFACTS_TAG = "ideas.artifacts_missing"
FAILURE_TAG = "ideas.failure"
# MLflow's loggers whose INFO lines (store creation, a new experiment) are replaced by one line of ours.
CHATTY_LOGGERS = ("mlflow.store.db.utils", "mlflow.tracking.fluent")


class _QuietMlflow(logging.Filter):
    """Drops MLflow's INFO lines and the SQLAlchemy tracebacks it logs before re-raising a failed call (the
    tracker reports that failure in one warning line)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING and not record.getMessage().startswith("SQLAlchemy database error")


def quiet_mlflow_logs() -> None:
    """Silence :data:`CHATTY_LOGGERS` as :class:`_QuietMlflow` says (once per process)."""
    for name in CHATTY_LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, _QuietMlflow) for f in logger.filters):
            logger.addFilter(_QuietMlflow())


@contextmanager
def store_lock(tracking_uri: str) -> Iterator[bool]:
    """Serialise the creation of an SQLite store, and make it atomic as seen from outside; yields whether the
    store was created.

    Parallel runs on a new ``mlflow.db`` would race its migrations, and a Ctrl-C during them would leave a
    half-migrated file that no run can open. Under the lock, a missing store is built in a temporary file and
    renamed into place only when complete; an interrupted build leaves no store, and the next run builds it.
    """
    if not tracking_uri.startswith("sqlite:///"):
        yield False
        return
    db = Path(tracking_uri.removeprefix("sqlite:///"))
    db.parent.mkdir(parents=True, exist_ok=True)
    with open(db.with_name(db.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            created = not holds_store(db)
            if created:
                _build_store(db)
            yield created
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


def artifact_location(tracking_uri: str, experiment: str) -> str | None:
    """Where a new experiment of a SQLite store keeps its artifacts: beside the store, in
    ``<store>.artifacts/<experiment>`` (MLflow's default, ``./mlruns/<id>`` of the working directory, would mix
    the artifacts of every store created in one folder); ``None`` (MLflow's choice) for any other store."""
    if not tracking_uri.startswith("sqlite:///"):
        return None
    db = Path(tracking_uri.removeprefix("sqlite:///")).resolve()
    folder = re.sub(r"[^\w.-]", "_", experiment) or "_"
    return (db.parent / f"{db.name}.artifacts" / folder).as_uri()


def use_experiment(tracking_uri: str, experiment: str) -> Any:
    """Make ``experiment`` MLflow's active one, created first (its artifacts at :func:`artifact_location`) if the
    store lacks it; returns it."""
    import mlflow

    mlflow.set_tracking_uri(tracking_uri)
    if mlflow.get_experiment_by_name(experiment) is None:
        mlflow.create_experiment(experiment, artifact_location=artifact_location(tracking_uri, experiment))
    return mlflow.set_experiment(experiment)


def mark_run_failed(tracking_uri: str, run_id: str, reason: str) -> None:
    """Mark ``run_id`` FAILED from a process that does not own it (a crashing MPI worker), with its reason
    in the tag ``ideas.failure``."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri)
    client.set_tag(run_id, FAILURE_TAG, reason)
    client.set_terminated(run_id, status="FAILED")
