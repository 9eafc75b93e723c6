"""``resume=<run directory or MLflow run id>``: find the checkpoint, restore the run's own config, refuse
overrides that would change the experiment, and decide where and as which MLflow run the run continues.

The directory the user names is the truth: a resumed run writes there, never to the path its checkpoint
remembers. A run directory that was moved continues its MLflow run (the run's ``ideas.run_dir`` tag follows
it). A copy, whose original directory still holds its checkpoint, continues as a new MLflow run (tag
``ideas.resumed_from`` names the original), so two directories never log into one run.
"""

from __future__ import annotations

import copy
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ideas import mpi
from ideas.checkpoint import FILENAME, TrainingCheckpoint, unchecked
from ideas.hyperparameters import ConfigError
from ideas.settings import absolute_store
from ideas.store_checks import holds_store

# Overrides a resumed run may change: how long it runs and where things are, not what it learns.
# The tracking URI is not among them: the run lives in the store it was started in.
CHANGEABLE = ("resume", "n_epochs", "checkpoint.buffer", "torch_threads", "video")
GROUPS = ("algorithm", "env")
RUN_ID = re.compile(r"[0-9a-f]{32}")


@dataclass(frozen=True)
class Resumption:
    """Where and as which MLflow run a checkpointed run continues.

    Attributes:
        checkpoint: the loaded checkpoint.
        run_dir: the directory the run continues in (absolute): the one the user named.
        copied_from: the original's MLflow run id when ``run_dir`` is a copy of a run directory (it continues
            as a new MLflow run), else None.
        changes: the changeable keys this resume sets to a new value (key -> value), recorded as tags.
    """

    checkpoint: TrainingCheckpoint
    run_dir: Path
    copied_from: str | None
    changes: dict[str, Any]

    @property
    def continued_run_id(self) -> str | None:
        """The MLflow run the resumed run logs into; None: a new one (a copy)."""
        return None if self.copied_from else self.checkpoint.mlflow_run_id


def prepare(container: dict[str, Any], overrides: list[str]) -> tuple[dict[str, Any], Resumption]:
    """The config to continue with (the run's own, plus the changeable overrides) and where it continues.

    Args:
        container: the config composed for this command line (plain dict, its tracking URI absolute).
        overrides: the command line's Hydra overrides, e.g. ``["resume=outputs/x", "n_epochs=20"]``.

    Raises:
        ConfigError: no checkpoint to be found or read, or an override that changes the experiment or asks
            for fewer epochs than were trained.
    """
    target = str(container["resume"])
    path = locate(target, container["mlflow"]["tracking_uri"])
    state = TrainingCheckpoint.load(path)
    if unchecked(path) and mpi.is_root():
        print(f"warning: resume: {path} predates checkpoint digests; it is read without that check", file=sys.stderr)
    _check_owner(target, path, state)
    _check_workers(target, state)
    saved = copy.deepcopy(state.config)
    saved["mlflow"]["tracking_uri"] = absolute_store(saved["mlflow"]["tracking_uri"])
    merged, changes = _merged(container, saved, overrides)
    _check_budget(merged["n_epochs"], state.epoch)
    merged["resume"] = target
    run_dir = path.parent.resolve()
    _check_files_are_its_own(run_dir, state)
    return merged, Resumption(state, run_dir, _copied_from(run_dir, state), changes)


def locate(target: str, tracking_uri: str) -> Path:
    """The checkpoint file of a run directory, a checkpoint path, or an MLflow run id (tag ``ideas.run_dir``).

    A run id is looked up only in a store that exists: a missing SQLite file is never created.
    """
    path = Path(target)
    if path.is_dir():
        return path / FILENAME
    if path.is_file():
        return path
    unknown = (
        f"resume={target}: neither a run directory nor a run id in {tracking_uri}; "
        "pass the run's output directory or its MLflow run id"
    )
    db = Path(tracking_uri.removeprefix("sqlite:///"))
    if not RUN_ID.fullmatch(target) or (tracking_uri.startswith("sqlite:///") and not holds_store(db)):
        raise ConfigError(unknown)
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    try:
        run = MlflowClient(tracking_uri).get_run(target)
    except MlflowException:
        raise ConfigError(unknown) from None
    run_dir = run.data.tags.get("ideas.run_dir")
    if run_dir is None:
        raise ConfigError(f"resume={target}: MLflow run has no ideas.run_dir tag; pass its output directory instead")
    return Path(run_dir) / FILENAME


def recorded_run_problem(uri: str, run_id: str) -> str | None:
    """One line if MLflow run ``run_id`` cannot be continued in the store at ``uri`` (the store or the run is
    missing, or the run or its experiment was deleted), else None. Nothing is created in a missing store."""
    if uri.startswith("sqlite:///") and not holds_store(Path(uri.removeprefix("sqlite:///"))):
        return (
            f"resume: the run's MLflow store {uri} does not exist (moved or deleted); put it back, or start a new "
            "run from the checkpoint's config"
        )
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    try:
        run = client.get_run(run_id)
    except MlflowException:
        return (
            f"resume: MLflow run {run_id} is not in {uri} (purged from it, or the checkpoint means another store); "
            "start a new run instead"
        )
    restore = f"MLFLOW_TRACKING_URI={uri} mlflow"
    if run.info.lifecycle_stage == "deleted":
        return (
            f"resume: MLflow run {run_id} was deleted in {uri}; restore it ({restore} runs restore --run-id "
            f"{run_id}) or start a new run"
        )
    experiment = client.get_experiment(run.info.experiment_id)
    if experiment.lifecycle_stage == "deleted":
        return (
            f"resume: the experiment '{experiment.name}' of MLflow run {run_id} was deleted in {uri}; restore it "
            f"({restore} experiments restore --experiment-id {experiment.experiment_id}) or start a new run"
        )
    return None


def _check_owner(target: str, path: Path, state: TrainingCheckpoint) -> None:
    if not Path(target).exists() and state.mlflow_run_id != target:
        raise ConfigError(
            f"resume={target}: the checkpoint in {path.parent} belongs to MLflow run "
            f"{state.mlflow_run_id}, not to this one (two runs shared a directory); "
            "resume by the run directory instead"
        )


def _check_files_are_its_own(run_dir: Path, state: TrainingCheckpoint) -> None:
    """Refuse a checkpoint that lies in another finished run's directory (copied there): its ``config.yaml`` is
    not the checkpoint's config, and continuing would overwrite that run's ``config.yaml`` and ``policy.pt``."""
    written = run_dir / "config.yaml"
    if not written.is_file():
        return
    import yaml

    try:
        config = yaml.safe_load(written.read_text())
    except yaml.YAMLError:
        config = None
    if not isinstance(config, dict) or _fixed(config) != _fixed(state.config):
        raise ConfigError(
            f"resume: {run_dir} holds another run's files (its config.yaml is not the config of the checkpoint "
            f"there, of MLflow run {state.mlflow_run_id}); continuing would overwrite them: put checkpoint.pt into "
            "a directory of its own and resume that one"
        )


def _fixed(config: dict[str, Any]) -> dict[str, Any]:
    """A run's config without the keys a resume may change (one run's files carry it before and after)."""
    top = {key.split(".", 1)[0] for key in CHANGEABLE}
    return {key: value for key, value in config.items() if key not in top}


def _check_workers(target: str, state: TrainingCheckpoint) -> None:
    workers = state.world_size
    if workers != mpi.world_size():
        raise ConfigError(
            f"resume={target}: the run trained with {workers} MPI worker(s), this job has {mpi.world_size()}; "
            f"continue it with the same count (mpirun -np {workers} …)"
        )


def _check_budget(n_epochs: int, trained: int) -> None:
    if n_epochs < trained:
        raise ConfigError(
            f"resume: n_epochs={n_epochs} is below the {trained} epochs the run has trained; "
            f"pass n_epochs>={trained} (or drop it: the run keeps its own)"
        )


def _merged(
    container: dict[str, Any], saved: dict[str, Any], overrides: list[str]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The saved config with the command line's changeable overrides, and those that changed a value."""
    merged, changes = copy.deepcopy(saved), {}
    for override in overrides:
        key = override.split("=", 1)[0].lstrip("+~")
        if key.startswith("hydra"):
            continue
        if key in CHANGEABLE:
            value = _get(container, key)
            if key != "resume" and value != _get(saved, key):
                changes[key] = value
            _set(merged, key, value)
            continue
        new, old = _compared(container, key), _compared(saved, key)
        if new != old:
            raise ConfigError(
                f"resume: {key}={new} would change the experiment (the run has {key}={old}); "
                "drop that override to continue the run, or start a new run without resume"
            )
    return merged, changes


def _copied_from(run_dir: Path, state: TrainingCheckpoint) -> str | None:
    """The original's MLflow run id if ``run_dir`` is a copy: the directory the checkpoint was written in is
    another one and still holds a checkpoint. A moved directory (its old place gone or empty) is no copy."""
    original = Path(state.run_dir)
    if original.resolve() == run_dir or not (original / FILENAME).is_file():
        return None
    return state.mlflow_run_id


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
