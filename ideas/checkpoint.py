"""Checkpoint files: written atomically, read without executing code, a run's checkpoint checked by its digest.

Files are ``torch.save`` archives of tensors, numbers, strings and containers only (numpy arrays are stored as
tensors), so they are read with ``torch.load(weights_only=True)``: opening one never runs code. A run's
``checkpoint.pt`` starts with one text line carrying the SHA-256 digest of the archive that follows it, so a
file changed after it was written (a flipped byte, a truncation) is refused instead of continuing on corrupt
state. Its keys are the fields of :class:`TrainingCheckpoint`, defined here and nowhere else.

A checkpoint written before digests (format ``ideas-checkpoint-1``: a bare archive) is still read, unchecked;
:func:`unchecked` tells it apart so a resume can say so.
"""

from __future__ import annotations

import hashlib
import io
import os
from collections.abc import Iterable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ideas.hyperparameters import ConfigError

FORMAT = "ideas-checkpoint-2"
LEGACY_FORMAT = "ideas-checkpoint-1"  # no digest line; the epoch only inside the training state
FILENAME = "checkpoint.pt"
DIGEST_LINE = b"ideas-checkpoint sha256="


class CheckpointWriteError(OSError):
    """A checkpoint could not be written (full disk, lost permission); the message names the file and the cause."""


def save_atomic(state: dict[str, Any], path: Path) -> Path:
    """Write ``state`` as a torch archive to ``path`` atomically (see :func:`write_atomic`).

    Raises:
        CheckpointWriteError: the file could not be written, with the reason (e.g. no space left on device).
    """
    return write_atomic([_serialised(state)], path)


def write_atomic(parts: Iterable[bytes | memoryview], path: Path) -> Path:
    """Write ``parts`` one after the other to a temporary file beside ``path``, sync it, then rename over ``path``.

    A crash or a full disk during the write leaves the previous file intact and no temporary file behind;
    the sync before the rename keeps a power loss from leaving a renamed but empty file.

    Raises:
        CheckpointWriteError: the file could not be written, with the reason (e.g. no space left on device).
    """
    tmp = path.with_name(path.name + ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            for part in parts:
                f.write(part)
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
        training: the plugin's training state (``Framework.training_state``), opaque here.
        config: the run's resolved config, which a resumed run continues with.
        mlflow_run_id: the MLflow run the resumed run keeps logging to (``None`` without tracking).
        run_dir: the run directory (absolute) the checkpoint was written in.
        world_size: the number of MPI workers, which a resumed run must match.
        epoch: the epochs finished when it was written (a resumed run's ``n_epochs`` may not be below it).
    """

    training: dict[str, Any]
    config: dict[str, Any]
    mlflow_run_id: str | None
    run_dir: str
    world_size: int
    epoch: int

    def save(self, path: Path) -> Path:
        """Write this checkpoint atomically to ``path``: the digest line, then the archive it digests."""
        # Not dataclasses.asdict: that would deep-copy the replay buffer.
        archive = _serialised({"format": FORMAT, **{f.name: getattr(self, f.name) for f in fields(self)}})
        digest = hashlib.sha256(archive).hexdigest().encode()
        return write_atomic([DIGEST_LINE + digest + b"\n", archive], path)

    @classmethod
    def load(cls, path: Path) -> TrainingCheckpoint:
        """Read a training checkpoint, checking its digest.

        Raises:
            ConfigError: the file is missing, truncated or changed since it was written, not a torch archive,
                or not an ideas checkpoint.
        """
        state = _read(path)
        if state.get("format") == LEGACY_FORMAT:
            state = _upgraded(state)
        missing = [f.name for f in fields(cls) if f.name not in state]
        if missing:
            raise ConfigError(f"resume: {path} lacks {', '.join(missing)}; it was written by another version")
        return cls(**{f.name: state[f.name] for f in fields(cls)})


def unchecked(path: Path) -> bool:
    """Whether the checkpoint at ``path`` predates digests (format ``ideas-checkpoint-1``), so it was read unchecked."""
    with open(path, "rb") as f:
        return f.read(len(DIGEST_LINE)) != DIGEST_LINE


def load(path: Path) -> dict[str, Any]:
    """Read a file written by :func:`save_atomic` with ``weights_only=True``."""
    return torch.load(path, map_location="cpu", weights_only=True)


def _read(path: Path) -> dict[str, Any]:
    """The archive of a training checkpoint, its digest checked when it has one."""
    if not path.is_file():
        raise ConfigError(f"resume: no checkpoint at {path}; pass a run directory that holds {FILENAME} or its run id")
    with open(path, "rb") as f:
        first = f.readline(len(DIGEST_LINE) + 65)
        if first.startswith(DIGEST_LINE):
            archive = f.read()
            if hashlib.sha256(archive).hexdigest().encode() != first[len(DIGEST_LINE) :].strip():
                raise ConfigError(
                    f"resume: {path} is not a readable checkpoint (its content does not match the sha256 digest "
                    "written with it: it was truncated or corrupted); resume from a good copy or start a new run"
                )
            source: Any = io.BytesIO(archive)
        else:
            source = path
    try:
        state = torch.load(source, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated archive, foreign pickle, refused global: all the same to the user
        reason = _first_line(exc)
        raise ConfigError(f"resume: {path} is not a readable checkpoint ({reason}); it may be truncated") from None
    if not isinstance(state, dict) or state.get("format") not in (FORMAT, LEGACY_FORMAT):
        raise ConfigError(f"resume: {path} is not an ideas training checkpoint (format {FORMAT} expected)")
    return state


def _upgraded(state: dict[str, Any]) -> dict[str, Any]:
    """A format-1 checkpoint's fields in today's layout: its epoch was kept only in the training loop's state."""
    loop = state.get("training", {}).get("loop", {})
    return state | ({"epoch": loop["epoch"]} if "epoch" in loop else {})


def _serialised(state: dict[str, Any]) -> memoryview:
    """``state`` as the bytes of a torch archive (in memory, so a failing write reports the system's reason)."""
    payload = io.BytesIO()
    torch.save(_to_tensors(state), payload)
    return payload.getbuffer()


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
