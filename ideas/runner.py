"""Runs one validated training job: builds the plugin, tracks it in MLflow, writes its artifacts.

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
from ideas.failures import first_line
from ideas.framework import Framework, TrainingDiverged
from ideas.learning_curve import plot_success
from ideas.loop import LoopObserver, LoopState
from ideas.progress import Progress
from ideas.rendering import record_episode
from ideas.tracking import MlflowTracker, NullTracker, Tracker, mark_run_failed

log = logging.getLogger("ideas")


def build_agent(spec: RunSpec) -> Framework:
    """The plugin instance for ``spec``, with its training and evaluation envs."""
    torch.set_num_threads(spec.run.torch_threads)
    # Trained weights and Adam moments drift into subnormal floats, which run ~2x slower on CPUs.
    torch.set_flush_denormal(True)
    make = partial(make_env, spec.env_name, spec.env_params)
    return spec.algorithm(make, spec.algorithm_hp, spec.run)


def trained_agent(run_dir: Path) -> tuple[Framework, TrainingCheckpoint]:
    """The agent of a run directory's ``checkpoint.pt`` in its trained state, and the checkpoint."""
    state = TrainingCheckpoint.load(run_dir / FILENAME)
    agent = build_agent(load_spec(state.config))
    agent.load_training_state(state.training)
    return agent, state


class RunObserver(LoopObserver):
    """What a tracked run does at the loop's events: after every epoch the checkpoint, then the epoch's
    metrics in MLflow, then the progress bar (so a logged epoch is always in the checkpoint); the checkpoint
    again when a stop is requested. Only rank 0 writes checkpoints."""

    def __init__(self, tracker: Tracker, progress: Progress, checkpoint: Callable[[], TrainingCheckpoint], path: Path):
        self.tracker = tracker
        self.progress = progress
        self.checkpoint = checkpoint
        self.path = path

    def started(self, loop: LoopState) -> None:
        """Show where a resumed run continues."""
        self.progress.resume_at(loop.epoch, loop.env_steps)

    def episode_done(self, loop: LoopState, env_steps: int) -> None:
        """Advance the bar."""
        self.progress.advance(env_steps)

    def epoch_done(self, loop: LoopState, metrics: dict[str, float]) -> None:
        """Checkpoint, log, show."""
        self.save()
        self.tracker.log_metrics(metrics, step=loop.env_steps)
        self.progress.epoch_done(loop.epoch, loop.env_steps, metrics["test/success_rate"], metrics["time/steps_per_s"])

    def stopping(self, loop: LoopState) -> None:
        """Checkpoint before the run stops."""
        self.save()

    def save(self) -> None:
        """Write the checkpoint (rank 0)."""
        if mpi.is_root():
            self.checkpoint().save(self.path)


def execute(spec: RunSpec, config: dict[str, Any], output_dir: Path, resumed: TrainingCheckpoint | None = None) -> int:
    """Train ``spec`` to the end; returns the process exit code.

    Rank 0 owns the MLflow run and writes ``checkpoint.pt`` into ``output_dir`` after every epoch and on
    Ctrl-C / SIGTERM; ``resumed`` (a loaded checkpoint) continues its run. If any rank raises under MPI, the
    run is marked FAILED and the whole job is aborted so no worker waits forever in a collective.
    """
    agent = build_agent(spec)
    if resumed is not None:
        try:
            agent.load_training_state(resumed.training, worker_state=mpi.is_root())
        except (RuntimeError, KeyError, ValueError) as exc:
            reason = first_line(exc, 200)
            if mpi.is_root():
                print(
                    f"error: resume: the checkpoint in {output_dir} does not fit this plugin's networks ({reason}); "
                    "it was written by another version of the code",
                    file=sys.stderr,
                )
            return EXIT_BAD_INPUT
    tracker: Tracker = NullTracker()
    run_id = None
    status = "FAILED"
    checkpoint_path = output_dir / FILENAME
    try:
        if mpi.is_root():
            tracker = MlflowTracker(
                spec.run.mlflow.tracking_uri,
                spec.run.mlflow.experiment,
                spec.params(agent.world_size),
                run_tags() | {"ideas.run_dir": str(output_dir.resolve())},
                resume_run_id=resumed.mlflow_run_id if resumed else None,
            )
            if resumed is not None:
                log_missing_epochs(tracker, agent.loop.history)
        run_id = mpi.broadcast(tracker.run_id)

        def checkpoint() -> TrainingCheckpoint:
            training = agent.training_state(include_buffer=spec.run.checkpoint.buffer)
            return TrainingCheckpoint(training, config, run_id, str(output_dir.resolve()), agent.world_size)

        total = spec.run.n_epochs * spec.run.epoch_steps * agent.world_size
        progress = Progress(total, spec.run.n_epochs, enabled=mpi.is_root())
        with stop_on_signals(agent):
            try:
                history = agent.learn(RunObserver(tracker, progress, checkpoint, checkpoint_path))
            finally:
                progress.close()
        check_workers_in_sync(agent, tracker)
        if mpi.is_root():
            write_artifacts(agent, spec, history, yaml.safe_dump(config, sort_keys=False), output_dir, tracker)
            mlflow_settings = spec.run.mlflow
            for line in summary(history, output_dir, run_id, mlflow_settings.tracking_uri, mlflow_settings.experiment):
                print(line)
                log.info(line)
        status = "FINISHED"
        return 0
    except KeyboardInterrupt:
        status = "KILLED"
        if mpi.is_root():
            print(interrupted_message(checkpoint_path, output_dir), file=sys.stderr)
        return EXIT_INTERRUPTED
    except CheckpointWriteError as exc:
        if mpi.is_root():
            print(f"error: {exc.strerror}; free space or fix the folder, then resume={output_dir}", file=sys.stderr)
        tracker.set_tag("ideas.failure", f"rank {mpi.rank()}: {failure_reason(exc)}")
        return EXIT_WRITE_FAILED
    except TrainingDiverged as exc:
        if mpi.is_root():
            print(f"error: {exc}; the last good checkpoint is {checkpoint_path}", file=sys.stderr)
        return EXIT_DIVERGED
    except Exception as exc:
        reason = failure_reason(exc)
        if mpi.is_root():
            tracker.set_tag("ideas.failure", f"rank {mpi.rank()}: {reason}")
        elif run_id is not None:
            mark_run_failed(spec.run.mlflow.tracking_uri, run_id, f"rank {mpi.rank()}: {reason}")
        if agent.world_size > 1:
            tracker.end("FAILED")
            mpi.abort_on_error(exc)
        raise
    finally:
        tracker.end(status)


def summary(
    history: list[dict[str, float]], output_dir: Path, run_id: str | None, uri: str, experiment: str
) -> list[str]:
    """The lines a finished run ends with: its result and where everything is."""
    success = history[-1]["test/success_rate"] if history else float("nan")
    look = f"mlflow ui --backend-store-uri {uri}" if uri.startswith("sqlite:") else f"open {uri}"
    return [
        f"finished: test success {success:.3f} at the last evaluation ({len(history)} epochs)",
        f"  run directory: {output_dir.resolve()} (checkpoint.pt, policy.pt, config.yaml, train.log, curve)",
        f"  MLflow run:    {run_id} in experiment '{experiment}' of {uri}",
        f"  look at it:    {look}",
    ]


def interrupted_message(checkpoint_path: Path, output_dir: Path) -> str:
    """What a stopped run tells the user: where its checkpoint is, or that none was written yet."""
    if checkpoint_path.exists():
        return f"interrupted: checkpoint in {checkpoint_path}; continue with resume={output_dir}"
    return "interrupted before the first checkpoint was written; there is nothing to resume"


def failure_reason(exc: BaseException) -> str:
    """``ExceptionType: first line of its message``, at most 500 characters (an MLflow tag)."""
    return f"{type(exc).__name__}: {first_line(exc)}"[:500]


@contextmanager
def stop_on_signals(agent: Framework) -> Iterator[None]:
    """First Ctrl-C or SIGTERM: ask ``agent`` to checkpoint and stop at the next episode; second: stop now."""

    def handler(signum: int, frame: Any) -> None:
        if agent.stop_requested:
            raise KeyboardInterrupt
        agent.stop_requested = True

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


def check_workers_in_sync(agent: Framework, tracker: Tracker) -> None:
    """Compare every worker's parameter digest; record them as a tag, and fail if any worker diverged."""
    digests = mpi.gather(agent.parameter_digest())
    if not mpi.is_root():
        return
    tracker.set_tag("mpi.parameter_digests", ",".join(d[:16] for d in digests))
    if len(set(digests)) != 1:
        raise RuntimeError(f"MPI workers hold different parameters at the end of training: {digests}")


def write_artifacts(
    agent: Framework,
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
    policy = save_atomic(policy_checkpoint(agent, spec), output_dir / "policy.pt")
    title = f"{spec.algorithm_name} on {spec.env_name}, seed {spec.run.seed}"
    curve = plot_success(history, output_dir / "learning_curve.png", title)
    for path in (config_path, policy, curve):
        tracker.log_artifact(path)
    if spec.run.video:
        try:
            tracker.log_artifact(record_video(agent, spec, output_dir / "test_episode.gif"))
        except Exception as exc:  # the video is optional: the trained run and its other artifacts stand
            reason = first_line(exc)
            print(f"warning: video=true: recording the test episode failed ({reason}); no GIF logged", file=sys.stderr)
            tracker.set_tag("ideas.video_error", reason)


def record_video(agent: Framework, spec: RunSpec, path: Path) -> Path:
    """One deterministic test episode of the trained policy as a GIF."""
    env = make_env(spec.env_name, spec.env_params, render_mode="rgb_array")
    return record_episode(env, agent.test_action, path, agent.test_seed)


def policy_checkpoint(agent: Framework, spec: RunSpec) -> dict[str, Any]:
    """What a deployed policy needs (the plugin's policy weights and the normalisers) and the run's params."""
    params = {k: str(v) for k, v in spec.params(agent.world_size).items()}
    return agent.deployment_state() | {"params": params}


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
