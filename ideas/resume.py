"""``resume=<run directory or MLflow run id>``: find the checkpoint, restore the run's own config, refuse
overrides that would change the experiment."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from ideas import mpi
from ideas.checkpoint import FILENAME, TrainingCheckpoint
from ideas.hyperparameters import ConfigError

# Overrides a resumed run may change: how long it runs and where things are, not what it learns.
# The tracking URI is not among them: the run lives in the store it was started in.
CHANGEABLE = ("resume", "n_epochs", "checkpoint.buffer", "torch_threads", "video")
GROUPS = ("algorithm", "env")


def prepare(container: dict[str, Any], overrides: list[str]) -> tuple[dict[str, Any], TrainingCheckpoint]:
    """The config to continue with (the run's own, plus the changeable overrides) and the checkpoint.

    Args:
        container: the config composed for this command line (plain dict).
        overrides: the command line's Hydra overrides, e.g. ``["resume=outputs/x", "n_epochs=20"]``.

    Raises:
        ConfigError: no checkpoint to be found or read, or an override that changes the experiment.
    """
    target = str(container["resume"])
    checkpoint = locate(target, container["mlflow"]["tracking_uri"])
    state = TrainingCheckpoint.load(checkpoint)
    if not Path(target).exists() and state.mlflow_run_id != target:
        raise ConfigError(
            f"resume={target}: the checkpoint in {checkpoint.parent} belongs to MLflow run "
            f"{state.mlflow_run_id}, not to this one (two runs shared a directory); "
            "resume by the run directory instead"
        )
    workers = state.world_size
    if workers != mpi.world_size():
        raise ConfigError(
            f"resume={target}: the run trained with {workers} MPI worker(s), this job has {mpi.world_size()}; "
            f"continue it with the same count (mpirun -np {workers} …)"
        )
    saved = state.config
    merged = copy.deepcopy(saved)
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if key.startswith("hydra"):
            continue
        if key in CHANGEABLE:
            _set(merged, key, _get(container, key))
            continue
        new, old = _compared(container, key), _compared(saved, key)
        if new != old:
            raise ConfigError(
                f"resume: {key}={new} would change the experiment (the run has {key}={old}); "
                "drop that override to continue the run, or start a new run without resume"
            )
    merged["resume"] = target
    return merged, state


def locate(target: str, tracking_uri: str) -> Path:
    """The checkpoint file of a run directory, a checkpoint path, or an MLflow run id (tag ``ideas.run_dir``)."""
    path = Path(target)
    if path.is_dir():
        return path / FILENAME
    if path.is_file():
        return path
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    try:
        run = MlflowClient(tracking_uri).get_run(target)
    except MlflowException:
        raise ConfigError(
            f"resume={target}: neither a run directory nor a run id in {tracking_uri}; "
            "pass the run's output directory or its MLflow run id"
        ) from None
    run_dir = run.data.tags.get("ideas.run_dir")
    if run_dir is None:
        raise ConfigError(f"resume={target}: MLflow run has no ideas.run_dir tag; pass its output directory instead")
    return Path(run_dir) / FILENAME


def _compared(cfg: dict[str, Any], key: str) -> Any:
    value = _get(cfg, key)
    return value.get("name") if key in GROUPS and isinstance(value, dict) else value


def _get(cfg: dict[str, Any], key: str) -> Any:
    node: Any = cfg
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _set(cfg: dict[str, Any], key: str, value: Any) -> None:
    *parents, last = key.split(".")
    node = cfg
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = value
