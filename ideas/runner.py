"""Runs one validated training job: builds its trainer, tracks it in MLflow, writes its artifacts.

Every exit path closes the MLflow run: FINISHED, FAILED on an exception, KILLED on Ctrl-C.
"""

from __future__ import annotations

import logging
import shlex
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial
from pathlib import Path
from typing import Any

import torch
import yaml

from ideas import mpi
from ideas.checkpoint import FILENAME, CheckpointWriteError, TrainingCheckpoint, save_atomic
from ideas.config import RunSpec, load_spec
from ideas.envs.registry import make_env
from ideas.exit_codes import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_WRITE_FAILED
from ideas.failures import TrainingDiverged, first_line
from ideas.hyperparameters import typed_text
from ideas.learning_curve import plot_success
from ideas.loop import LoopObserver, LoopState
from ideas.machine import describe
from ideas.override_quoting import resume_argument
from ideas.progress import Progress
from ideas.rendering import record_episode
from ideas.resume import Resumption
from ideas.run_directory import RunDirectoryGone, check_present
from ideas.tracking import FAILURE_TAG, MlflowTracker, NullTracker, Tracker, mark_run_failed
from ideas.trainer import Trainer, build_trainer

log = logging.getLogger("ideas")


def trainer_for(spec: RunSpec) -> Trainer:
    """The trainer of ``spec``: its agent (one plugin instance per level) and its training and test envs."""
    torch.set_num_threads(spec.run.torch_threads)
    # Trained weights and Adam moments drift into subnormal floats, which run ~2x slower on CPUs.
    torch.set_flush_denormal(True)
    make = partial(make_env, spec.env_name, spec.env_params)
    return build_trainer(spec.algorithm, make, spec.level_hps, spec.run, spec.hierarchy)


def trained_run(run_dir: Path) -> tuple[Trainer, TrainingCheckpoint]:
    """The trainer of a run directory's ``checkpoint.pt``, its agent in its trained state, and the checkpoint."""
    state = TrainingCheckpoint.load(run_dir / FILENAME)
    trainer = trainer_for(load_spec(state.config))
    trainer.load_training_state(state.training)
    return trainer, state


class RunObserver(LoopObserver):
    """What a tracked run does at the loop's events: after every epoch the checkpoint, then the epoch's
    metrics in MLflow, then the progress bar (so a logged epoch is always in the checkpoint); the checkpoint
    again when a stop is requested. Only rank 0 writes checkpoints, and only into a run directory that is
    still there."""

    def __init__(
        self,
        tracker: Tracker,
        progress: Progress,
        checkpoint: Callable[[LoopState], TrainingCheckpoint],
        path: Path,
        resumed_as: str | None = None,
    ):
        self.tracker = tracker
        self.progress = progress
        self.checkpoint = checkpoint
        self.path = path
        self.resumed_as = resumed_as

    def started(self, loop: LoopState) -> None:
        """A resumed run: log the epochs its MLflow run lacks, and show and say where it continues."""
        if self.resumed_as is not None:
            log_missing_epochs(self.tracker, loop.history)
            self.progress.resume_at(loop.epoch, loop.env_steps, self.resumed_as)

    def episode_done(self, loop: LoopState, env_steps: int) -> None:
        """Advance the bar."""
        self.progress.advance(env_steps)

    def epoch_done(self, loop: LoopState, metrics: dict[str, float]) -> None:
        """Checkpoint, log, show."""
        self.save(loop)
        self.tracker.log_metrics(metrics, step=loop.env_steps)
        self.progress.epoch_done(loop.epoch, loop.env_steps, metrics["test/success_rate"], metrics["time/steps_per_s"])

    def stopping(self, loop: LoopState) -> None:
        """Checkpoint before the run stops."""
        self.save(loop)

    def save(self, loop: LoopState) -> None:
        """Write the checkpoint (rank 0), unless the run directory was removed under the run.

        Raises:
            RunDirectoryGone: the run directory or its lock is gone.
        """
        if mpi.is_root():
            check_present(self.path.parent)
            self.checkpoint(loop).save(self.path)


def execute(spec: RunSpec, config: dict[str, Any], output_dir: Path, resumed: Resumption | None = None) -> int:
    """Train ``spec`` to the end; returns the process exit code.

    Rank 0 owns the MLflow run and writes ``checkpoint.pt`` into ``output_dir`` after every epoch and on
    Ctrl-C / SIGTERM; ``resumed`` (a validated resume) continues its run. If any rank raises under MPI, the
    run is marked FAILED and the whole job is aborted so no worker waits forever in a collective.
    """
    trainer = trainer_for(spec)
    if resumed is not None and not restored(trainer, resumed.checkpoint, output_dir):
        return EXIT_BAD_INPUT
    return TrainingRun(spec, config, output_dir, trainer, resumed).run()


def restored(trainer: Trainer, checkpoint: TrainingCheckpoint, output_dir: Path) -> bool:
    """Load ``checkpoint`` into ``trainer``; False (after one line on rank 0) if it does not fit its networks."""
    try:
        trainer.load_training_state(checkpoint.training, worker_state=mpi.is_root())
    except (RuntimeError, KeyError, ValueError) as exc:
        if mpi.is_root():
            print(
                f"error: resume: the checkpoint in {output_dir} does not fit this plugin's networks "
                f"({first_line(exc, 200)}); it was written by another version of the code",
                file=sys.stderr,
            )
        return False
    return True


class TrainingRun:
    """One training job on this rank: its trainer, its MLflow run (rank 0), its checkpoints and artifacts.

    :meth:`run` closes the MLflow run on every exit path: FINISHED, FAILED on an exception, KILLED on Ctrl-C.
    """

    def __init__(
        self, spec: RunSpec, config: dict[str, Any], output_dir: Path, trainer: Trainer, resumed: Resumption | None
    ) -> None:
        self.spec = spec
        self.config = config
        self.output_dir = output_dir.resolve()
        self.trainer = trainer
        self.resumed = resumed
        self.tracker: Tracker = NullTracker()
        self.run_id: str | None = None
        self.checkpoint_path = self.output_dir / FILENAME

    def run(self) -> int:
        """Track, train, write the artifacts; returns the exit code."""
        status = "FAILED"
        try:
            self.open_tracking()
            self.finish(self.train())
            status = "FINISHED"
            return 0
        except KeyboardInterrupt:
            status = "KILLED"
            if mpi.is_root():
                message = interrupted_message(self.checkpoint_path, self.output_dir)
                print(message, file=sys.stderr)
                log.info(message)  # the console has it already; train.log gets it too
            return EXIT_INTERRUPTED
        except (CheckpointWriteError, RunDirectoryGone, TrainingDiverged) as exc:
            return self.stopped(exc)
        except Exception as exc:
            self.crashed(exc)
            raise
        finally:
            self.tracker.end(status)

    def open_tracking(self) -> None:
        """Rank 0 starts the MLflow run (or reopens the resumed one); every rank learns its id."""
        if mpi.is_root():
            mlflow = self.spec.run.mlflow
            continued = self.resumed.continued_run_id if self.resumed else None
            params = self.spec.params(self.trainer.world_size)
            self.tracker = MlflowTracker(mlflow.tracking_uri, mlflow.experiment, params, self.tags(), continued)
            if self.resumed is not None:
                self.record_resume(self.resumed)
        self.run_id = mpi.broadcast(self.tracker.run_id)

    def tags(self) -> dict[str, str]:
        """A new MLflow run's tags: the code, the command, the machine, the run directory, the run a copy
        continues."""
        tags = run_tags() | {"ideas.run_dir": str(self.output_dir), "ideas.machine": self.machine()}
        if self.resumed is not None and self.resumed.copied_from:
            tags["ideas.resumed_from"] = self.resumed.copied_from
        return tags

    def machine(self) -> str:
        """The machine this process trains on, in one line."""
        return describe(torch.device(self.spec.run.device))

    def record_resume(self, resumed: Resumption) -> None:
        """Where the resumed run is now (a moved directory moves its tag), the machine that trains it from the
        first epoch after the checkpoint on (``ideas.machine.from_epoch_<E>``), the settings the resume changed
        (MLflow params cannot change: ``ideas.resumed.<key>`` tags hold the new values), and the failure that
        stopped it kept as history (``ideas.failure.before_epoch_<E>``), no longer as ``ideas.failure``."""
        self.tracker.set_tag("ideas.run_dir", str(self.output_dir))
        self.tracker.set_tag(f"ideas.machine.from_epoch_{resumed.checkpoint.epoch + 1}", self.machine())
        self.tracker.retire_failure(resumed.checkpoint.epoch)
        for key, value in resumed.changes.items():
            self.tracker.set_tag(f"ideas.resumed.{key}", typed_text(value))

    def checkpoint(self, loop: LoopState) -> TrainingCheckpoint:
        """The run's checkpoint at ``loop``."""
        training = self.trainer.training_state(include_buffer=self.spec.run.checkpoint.buffer)
        directory = str(self.output_dir)
        return TrainingCheckpoint(training, self.config, self.run_id, directory, self.trainer.world_size, loop.epoch)

    def train(self) -> list[dict[str, float]]:
        """The trainer's training to the end of its budget, with the bar, the checkpoints and Ctrl-C handled."""
        run = self.spec.run
        progress = Progress(run.n_epochs * run.epoch_steps * self.trainer.world_size, run.n_epochs, mpi.is_root())
        resumed_as = None if self.resumed is None else self.resumed_label()
        observer = RunObserver(self.tracker, progress, self.checkpoint, self.checkpoint_path, resumed_as)
        with stop_on_signals(self.trainer):
            try:
                return self.trainer.learn(observer)
            finally:
                progress.close()

    def resumed_label(self) -> str:
        """The resumed run as its first line names it: the MLflow run, and the original a copy continues."""
        copied = self.resumed.copied_from if self.resumed else None
        return f"{self.run_id} (a copy of run {copied})" if copied else str(self.run_id)

    def finish(self, history: list[dict[str, float]]) -> None:
        """Check the workers agree, then (rank 0) write the artifacts and the summary."""
        check_workers_in_sync(self.trainer, self.tracker)
        if not mpi.is_root():
            return
        check_present(self.output_dir)
        config_yaml = yaml.safe_dump(self.config, sort_keys=False)
        write_artifacts(self.trainer, self.spec, history, config_yaml, self.output_dir, self.tracker)
        mlflow = self.spec.run.mlflow
        for line in summary(history, self.output_dir, self.run_id, mlflow.tracking_uri, mlflow.experiment):
            print(line)
            log.info(line)

    def stopped(self, exc: CheckpointWriteError | RunDirectoryGone | TrainingDiverged) -> int:
        """A run that cannot go on: one line (rank 0), the reason as a tag, its exit code."""
        if isinstance(exc, TrainingDiverged):
            message, code = f"{exc}; {self.last_good_checkpoint()}", EXIT_DIVERGED
        elif isinstance(exc, RunDirectoryGone):
            message, code = str(exc), EXIT_WRITE_FAILED
        else:
            message = f"{exc.strerror}; free space or fix the folder, then {self.how_to_continue()}"
            code = EXIT_WRITE_FAILED
        if self.trainer.world_size > 1:
            self.abort_job(exc, f"error: [rank {mpi.rank()}] {message}", code)
        if mpi.is_root():
            print(f"error: {message}", file=sys.stderr)
            log.info(f"error: {message}")
        self.tracker.set_tag(FAILURE_TAG, f"rank {mpi.rank()}: {failure_reason(exc)}")
        return code

    def how_to_continue(self) -> str:
        """How a run stopped by a failed checkpoint write goes on: resumed from its last checkpoint, or, if it
        had written none yet, started again."""
        if self.checkpoint_path.exists():
            return resume_argument(self.output_dir)
        return "start the run again (its first checkpoint was not written, so there is nothing to resume)"

    def last_good_checkpoint(self) -> str:
        """Where a diverged run can be continued from, if anywhere."""
        if self.checkpoint_path.exists():
            return f"the last good checkpoint is {self.checkpoint_path}"
        return "no checkpoint was written before it (it diverged in its first epoch): start the run again"

    def abort_job(self, exc: BaseException, line: str, code: int) -> None:
        """Under MPI, a rank that cannot go on fails the run and stops every rank with ``code``: the others may
        not have met the same condition and would wait forever in their next collective."""
        print(line, file=sys.stderr, flush=True)
        self.record_failure(exc)
        self.tracker.end("FAILED")
        mpi.abort_on_error(exc, code)

    def record_failure(self, exc: BaseException) -> None:
        """Name the failing rank and its exception on the run: rank 0 through its tracker, another rank in the
        store directly."""
        reason = f"rank {mpi.rank()}: {failure_reason(exc)}"
        if mpi.is_root():
            self.tracker.set_tag(FAILURE_TAG, reason)
        elif self.run_id is not None:
            mark_run_failed(self.spec.run.mlflow.tracking_uri, self.run_id, reason)

    def crashed(self, exc: Exception) -> None:
        """Record an unexpected exception on the run (from any rank) and in train.log; under MPI abort the whole
        job."""
        log.info(f"error: rank {mpi.rank()}: {failure_reason(exc)}", exc_info=exc)
        self.record_failure(exc)
        if self.trainer.world_size > 1:
            self.tracker.end("FAILED")
            mpi.abort_on_error(exc)


def summary(
    history: list[dict[str, float]], output_dir: Path, run_id: str | None, uri: str, experiment: str
) -> list[str]:
    """The lines a finished run ends with: its result and where everything is."""
    success = history[-1]["test/success_rate"] if history else float("nan")
    plural = "" if len(history) == 1 else "s"
    look = f"mlflow ui --backend-store-uri {uri}" if uri.startswith("sqlite:") else f"open {uri}"
    return [
        f"finished: test success {success:.3f} at the last evaluation ({len(history)} epoch{plural})",
        f"  run directory: {output_dir.resolve()} (checkpoint.pt, policy.pt, config.yaml, train.log, curve)",
        f"  MLflow run:    {run_id} in experiment '{experiment}' of {uri}",
        f"  look at it:    {look}",
    ]


def interrupted_message(checkpoint_path: Path, output_dir: Path) -> str:
    """What a stopped run tells the user: where its checkpoint is, or that none was written yet."""
    if checkpoint_path.exists():
        return f"interrupted: checkpoint in {checkpoint_path}; continue with {resume_argument(output_dir)}"
    return "interrupted before the first checkpoint was written; there is nothing to resume"


def failure_reason(exc: BaseException) -> str:
    """``ExceptionType: first line of its message``, at most 500 characters (an MLflow tag)."""
    return f"{type(exc).__name__}: {first_line(exc)}"[:500]


@contextmanager
def stop_on_signals(trainer: Trainer) -> Iterator[None]:
    """First Ctrl-C or SIGTERM: ask ``trainer`` to checkpoint and stop at the next episode; second: stop now."""

    def handler(signum: int, frame: Any) -> None:
        if trainer.stop_requested:
            raise KeyboardInterrupt
        trainer.stop_requested = True

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def log_missing_epochs(tracker: Tracker, history: list[dict[str, float]]) -> None:
    """Log the checkpointed epochs whose metrics a killed run did not get to log (no gaps, no duplicates)."""
    logged = tracker.logged_steps("time/epoch")
    for metrics in history:
        step = int(metrics["time/env_steps"])
        if step not in logged:
            tracker.log_metrics(metrics, step=step)


def check_workers_in_sync(trainer: Trainer, tracker: Tracker) -> None:
    """Compare every worker's parameter digest; record them as a tag, and fail if any worker diverged."""
    digests = mpi.gather(trainer.agent.parameter_digest())
    if not mpi.is_root():
        return
    tracker.set_tag("mpi.parameter_digests", ",".join(d[:16] for d in digests))
    if len(set(digests)) != 1:
        raise RuntimeError(f"MPI workers hold different parameters at the end of training: {digests}")


def write_artifacts(
    trainer: Trainer,
    spec: RunSpec,
    history: list[dict[str, float]],
    config_yaml: str,
    output_dir: Path,
    tracker: Tracker,
) -> None:
    """The resolved config, the final policy checkpoint and the learning curve, saved and logged."""
    output_dir.mkdir(parents=True, exist_ok=True)
    config_path = output_dir / "config.yaml"
    config_path.write_text(config_yaml)
    deployed = policy_checkpoint(trainer, spec) | {"config": yaml.safe_load(config_yaml)}
    policy = save_atomic(deployed, output_dir / "policy.pt")
    title = f"{spec.algorithm_name} on {spec.env_name}, seed {spec.run.seed}"
    curve = plot_success(history, output_dir / "learning_curve.png", title)
    for path in (config_path, policy, curve):
        tracker.log_artifact(path)
    tracker.log_policy_model(policy)
    if spec.run.video:
        try:
            tracker.log_artifact(record_video(trainer, spec, output_dir / "test_episode.gif"))
        except Exception as exc:  # the video is optional: the trained run and its other artifacts stand
            reason = first_line(exc)
            print(f"warning: video=true: recording the test episode failed ({reason}); no GIF logged", file=sys.stderr)
            tracker.set_tag("ideas.video_error", reason)


def record_video(trainer: Trainer, spec: RunSpec, path: Path) -> Path:
    """One deterministic test episode of the trained policy as a GIF."""
    env = make_env(spec.env_name, spec.env_params, render_mode="rgb_array")
    return record_episode(env, trainer.test_policy(), path, trainer.test_seed)


def policy_checkpoint(trainer: Trainer, spec: RunSpec) -> dict[str, Any]:
    """What a deployed policy needs (the plugin's policy weights and the normalisers) and the run's params."""
    params = {k: str(v) for k, v in spec.params(trainer.world_size).items()}
    return trainer.agent.deployment_state() | {"params": params}


def run_tags() -> dict[str, str]:
    """Git commit of the code and the command line that started the run."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5, check=True
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    return {"mlflow.source.git.commit": commit, "git_commit": commit, "command": shlex.join(sys.argv)}
