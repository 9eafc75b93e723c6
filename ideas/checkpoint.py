"""Checkpoint files: written atomically, read without executing code; the training checkpoint's layout.

Files are ``torch.save`` archives of tensors, numbers, strings and containers only (numpy arrays are stored as
tensors), so :func:`load` can use ``torch.load(weights_only=True)``: opening one never runs code. The keys of a
run's ``checkpoint.pt`` are the fields of :class:`TrainingCheckpoint`, defined here and nowhere else.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ideas.hyperparameters import ConfigError

FORMAT = "ideas-checkpoint-1"
FILENAME = "checkpoint.pt"


class CheckpointWriteError(OSError):
    """A checkpoint could not be written (full disk, lost permission); the message names the file and the cause."""


def save_atomic(state: dict[str, Any], path: Path) -> Path:
    """Write ``state`` to a temporary file beside ``path``, sync it to disk, then rename over ``path``.

    A crash or a full disk during the write leaves the previous file intact and no temporary file behind;
    the sync before the rename keeps a power loss from leaving a renamed but empty file. The archive is
    serialised in memory first, so a failing write reports the operating system's reason.

    Raises:
        CheckpointWriteError: the file could not be written, with the reason (e.g. no space left on device).
    """
    payload = io.BytesIO()
    torch.save(_to_tensors(state), payload)
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(payload.getbuffer())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CheckpointWriteError(exc.errno, f"cannot write {path}: {exc.strerror or exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


@dataclass(frozen=True)
class TrainingCheckpoint:
    """A run's ``checkpoint.pt``: everything needed to continue it exactly.

    Attributes:
        training: the plugin's training state (``Framework.training_state``: parts, RNGs, loop, buffer).
        config: the run's resolved config, which a resumed run continues with.
        mlflow_run_id: the MLflow run the resumed run keeps logging to (``None`` without tracking).
        run_dir: the run directory (absolute), where a resumed run keeps writing.
        world_size: the number of MPI workers, which a resumed run must match.
    """

    training: dict[str, Any]
    config: dict[str, Any]
    mlflow_run_id: str | None
    run_dir: str
    world_size: int

    def save(self, path: Path) -> Path:
        """Write this checkpoint atomically to ``path``, marked with the format tag :meth:`load` checks."""
        # Not dataclasses.asdict: that would deep-copy the replay buffer.
        return save_atomic({"format": FORMAT, **{f.name: getattr(self, f.name) for f in fields(self)}}, path)

    @classmethod
    def load(cls, path: Path) -> TrainingCheckpoint:
        """Read a training checkpoint.

        Raises:
            ConfigError: the file is missing, truncated, not a torch archive, or not an ideas checkpoint.
        """
        state = _load_tagged(path)
        missing = [f.name for f in fields(cls) if f.name not in state]
        if missing:
            raise ConfigError(f"resume: {path} lacks {', '.join(missing)}; it was written by another version")
        return cls(**{f.name: state[f.name] for f in fields(cls)})


def load(path: Path) -> dict[str, Any]:
    """Read a file written by :func:`save_atomic` with ``weights_only=True``."""
    return torch.load(path, map_location="cpu", weights_only=True)


def _load_tagged(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(f"resume: no checkpoint at {path}; pass a run directory that holds {FILENAME} or its run id")
    try:
        state = load(path)
    except Exception as exc:  # truncated archive, foreign pickle, refused global: all the same to the user
        reason = _first_line(exc)
        raise ConfigError(f"resume: {path} is not a readable checkpoint ({reason}); it may be truncated") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise ConfigError(f"resume: {path} is not an ideas training checkpoint (format {FORMAT} expected)")
    return state


def _first_line(exc: Exception) -> str:
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    unpickler = [line for line in lines if line.startswith("WeightsUnpickler error")]
    return (unpickler or lines or [type(exc).__name__])[0][:160]


def _to_tensors(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {k: _to_tensors(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return type(obj)(_to_tensors(v) for v in obj)
    return obj
