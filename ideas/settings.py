"""Top-level run settings (everything outside ``algorithm.*`` and ``env.*``), declared and validated."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ideas.hyperparameters import ConfigError, dotted, hyper

# Seeds are offset per worker and for evaluation; 32 bits leave room for both in every generator.
MAX_SEED = 2**32 - 1
MAX_EXPERIMENT_NAME = 500  # MLflow's limit on an experiment's name


def absolute_store(uri: str) -> str:
    """``uri`` with a relative SQLite path made absolute against the working directory.

    A run records the absolute form (params, config, checkpoint), so ``resume=`` from another folder finds
    its store; every other URI is returned unchanged.
    """
    prefix = "sqlite:///"
    if not uri.startswith(prefix) or uri.startswith(prefix + "/") or len(uri) == len(prefix):
        return uri
    return prefix + str(Path.cwd() / uri.removeprefix(prefix))


@dataclass(frozen=True)
class MlflowSettings:
    """Where runs are recorded."""

    tracking_uri: str = hyper(
        "sqlite:///mlflow.db", "MLflow tracking URI; the default is an SQLite file in the working directory"
    )
    experiment: str = hyper("ideas", "MLflow experiment name")

    def check_together(self, prefix: str) -> None:
        """An experiment needs a name that MLflow can store."""
        key = dotted(prefix, "experiment")
        if not self.experiment.strip():
            raise ConfigError(f"{key} is empty; name the MLflow experiment, e.g. ideas")
        if len(self.experiment) > MAX_EXPERIMENT_NAME:
            raise ConfigError(
                f"{key} is {len(self.experiment)} characters long, more than the {MAX_EXPERIMENT_NAME} MLflow "
                "stores; choose a shorter name"
            )


@dataclass(frozen=True)
class EarlyStopSettings:
    """Stop before ``n_epochs`` once the test success rate has reached a threshold."""

    success_rate: float | None = hyper(None, "stop when test/success_rate >= this (null: never)", low=0.0, high=1.0)
    patience: int = hyper(1, "consecutive epochs at or above the threshold before stopping", low=1)


@dataclass(frozen=True)
class CheckpointSettings:
    """What the per-epoch checkpoint (``checkpoint.pt`` in the run directory) holds."""

    buffer: bool = hyper(True, "include the replay buffer, so a resumed run continues exactly")


@dataclass(frozen=True)
class RunSettings:
    """Seeding, schedule, evaluation, threads and tracking of one training run."""

    seed: int = hyper(1, "random seed; worker r uses seed + 1000·r", low=0, high=MAX_SEED)
    n_epochs: int = hyper(10, "training epochs", low=1)
    epoch_steps: int = hyper(1000, "env steps per epoch per worker (a multiple of the episode length)", low=1)
    eval_episodes: int = hyper(10, "deterministic test episodes per epoch per worker", low=1)
    torch_threads: int = hyper(1, "torch threads per process (more collapse throughput on small machines)", low=1)
    device: str = hyper("cpu", "torch device", choices=("cpu", "cuda"))
    precision: str = hyper(
        "auto",
        "update matmuls: fp32, or bf16 under autocast with fp32 weights (auto: bf16 where the CPU has it natively)",
        choices=("auto", "fp32", "bf16"),
    )
    video: bool = hyper(False, "record one deterministic test episode as a GIF artifact at the end (needs libegl1)")
    resume: str | None = hyper(None, "continue a run: its directory or its MLflow run id")
    mlflow: MlflowSettings = field(default_factory=MlflowSettings)
    checkpoint: CheckpointSettings = field(default_factory=CheckpointSettings)
    early_stop: EarlyStopSettings = field(default_factory=EarlyStopSettings)

    def check_together(self, prefix: str) -> None:
        """A resume target must be named; a CUDA device must exist."""
        if self.resume is not None and not self.resume.strip():
            raise ConfigError(
                f"{dotted(prefix, 'resume')}= is empty (an unset shell variable?); pass the run directory or the "
                "MLflow run id to continue, or leave resume out to start a new run"
            )
        if self.device == "cuda":
            import torch

            if not torch.cuda.is_available():
                raise ConfigError(
                    f"{dotted(prefix, 'device')}=cuda, but this torch ({torch.__version__}) sees no CUDA device; "
                    "use device=cpu or install a CUDA build of torch"
                )
