"""Time to success: the training seconds a run needed to its first evaluation at or above a success threshold.

Speed is judged this way, not by env steps per second alone: a cheaper update that learns less per env step
may reach the threshold later. A run logs ``time/train_seconds`` (rollouts and updates, evaluation excluded)
and ``test/success_rate`` at the same steps, after every epoch; this module reads the two side by side, and
launches one training run as a subprocess whose progress can be followed while it trains (the search and the
benchmark use it).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ideas.override_quoting import hydra_quoted

TRAIN = Path(__file__).resolve().parents[2] / "experiment" / "train.py"
# Success thresholds per env: "solved" as the targets say (docs/tuning.md).
THRESHOLDS = {"FetchReach": 0.9, "BlockStack": 0.45, "AntReach": 0.8, "AntFourRooms": 0.6}


@dataclass(frozen=True)
class Evaluation:
    """One epoch's evaluation: env steps so far, training seconds so far, test success."""

    env_steps: int
    train_seconds: float
    success: float


def evaluations(success: Sequence[tuple[int, float]], seconds: Sequence[tuple[int, float]]) -> list[Evaluation]:
    """Pair a run's ``test/success_rate`` and ``time/train_seconds`` histories ((step, value), steps in env steps)
    by step, in step order; steps logged in only one of them are left out."""
    by_step = dict(seconds)
    return [Evaluation(step, by_step[step], value) for step, value in sorted(success) if step in by_step]


def seconds_to(threshold: float, history: Sequence[Evaluation]) -> float | None:
    """Training seconds to the first evaluation with success ≥ ``threshold``; ``None`` if none reached it."""
    return next((e.train_seconds for e in history if e.success >= threshold), None)


def steps_to(threshold: float, history: Sequence[Evaluation]) -> int | None:
    """Env steps to the first evaluation with success ≥ ``threshold``; ``None`` if none reached it."""
    return next((e.env_steps for e in history if e.success >= threshold), None)


def best_by(seconds: float, history: Sequence[Evaluation]) -> float:
    """The best success of the evaluations made within ``seconds`` of training (0 before the first)."""
    return max((e.success for e in history if e.train_seconds <= seconds), default=0.0)


def prepare_child(cores: Sequence[int]) -> None:
    """In a run's process, before it starts: Ctrl-C back to its default, since :meth:`TrainingProcess.stop` sends
    it (a shell without job control starts background jobs with SIGINT ignored, and a run started from one
    would not stop until its own handler is installed), and pinned to ``cores`` (all if empty)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    if cores:
        os.sched_setaffinity(0, set(cores))


class TrainingProcess:
    """``experiment/train.py`` with ``overrides`` in its own run directory, as a subprocess whose MLflow run is
    read while it trains. ``cores``: the CPUs it may run on (``os.sched_setaffinity``), so runs side by side
    each get their own."""

    def __init__(self, overrides: Sequence[str], run_dir: Path, tracking_uri: str, cores: Sequence[int] = ()):
        self.run_dir = run_dir
        self.tracking_uri = tracking_uri
        run_dir.parent.mkdir(parents=True, exist_ok=True)
        args = [
            *overrides,
            f"hydra.run.dir={hydra_quoted(str(run_dir))}",
            f"mlflow.tracking_uri={hydra_quoted(tracking_uri)}",
        ]
        self.log = (run_dir.parent / f"{run_dir.name}.out").open("w")
        self.process = subprocess.Popen(
            [sys.executable, str(TRAIN), *args],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            preexec_fn=lambda: prepare_child(cores),
        )
        self._run_id: str | None = None
        self.stopped = False

    def poll(self) -> int | None:
        """The exit code once the process ended, else ``None``."""
        return self.process.poll()

    def wait(self) -> int:
        """Wait for the run to end; its exit code."""
        code = self.process.wait()
        self.log.close()
        return code

    def stop(self) -> int:
        """Ctrl-C the run (it checkpoints and ends its MLflow run KILLED) and wait for it; its exit code."""
        if self.process.poll() is None:
            self.stopped = True
            self.process.send_signal(signal.SIGINT)
        return self.wait()

    def failure(self) -> str | None:
        """One line if the run ended on its own with a non-zero exit code, naming its output file; else None."""
        code = self.process.poll()
        if code in (None, 0) or self.stopped:
            return None
        return f"the run in {self.run_dir} ended with exit code {code}; its output: {self.log.name}"

    def run_id(self) -> str | None:
        """The MLflow run of this directory, once it was created.

        A SQLite store is not opened before the run has built it: a client opening a missing store would build
        one of its own, which the run's then replaces, and this process would go on reading the replaced file.
        """
        if self._run_id is None and self._store_exists():
            from mlflow.tracking import MlflowClient

            query = f"tags.`ideas.run_dir` = '{self.run_dir}'"
            runs = MlflowClient(self.tracking_uri).search_runs(experiment_ids=self._experiments(), filter_string=query)
            self._run_id = runs[0].info.run_id if runs else None
        return self._run_id

    def history(self) -> list[Evaluation]:
        """The evaluations logged so far (empty before the first epoch ends)."""
        from mlflow.tracking import MlflowClient

        run_id = self.run_id()
        if run_id is None:
            return []
        client = MlflowClient(self.tracking_uri)
        success, seconds = (
            [(m.step, m.value) for m in client.get_metric_history(run_id, key)]
            for key in ("test/success_rate", "time/train_seconds")
        )
        return evaluations(success, seconds)

    def _store_exists(self) -> bool:
        from ideas.store_checks import holds_store

        uri = self.tracking_uri
        return not uri.startswith("sqlite:///") or holds_store(Path(uri.removeprefix("sqlite:///")))

    def _experiments(self) -> list[str]:
        from mlflow.tracking import MlflowClient

        return [e.experiment_id for e in MlflowClient(self.tracking_uri).search_experiments()]
