"""A level's checkpoint state, from what its plugin declares: modules, optimisers, estimators, and the replay.

Nothing is saved by looking through a plugin's attributes: a part is saved, restored, broadcast and compared
across MPI workers because it is declared. :func:`undeclared_state` finds an attribute that holds state but is
declared nowhere, so that a forgotten declaration fails when the agent is built instead of a resumed run
silently continuing without that state.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import torch

if TYPE_CHECKING:
    from ideas.framework import Framework

# Attributes the framework owns and saves itself: the replay (with its buffer option) and the trainer's loop.
FRAMEWORK_OWNED = ("replay", "loop")


def undeclared_state(level: Framework) -> list[str]:
    """Attributes of ``level`` with ``state_dict`` and ``load_state_dict`` that no declaration names."""
    declared = [id(part) for part in level.declared_parts().values()]
    return [
        name
        for name, value in vars(level).items()
        if name not in FRAMEWORK_OWNED
        and hasattr(value, "state_dict")
        and hasattr(value, "load_state_dict")
        and id(value) not in declared
    ]


def check_declared(level: Framework) -> None:
    """Raise TypeError naming any state the plugin holds but does not declare.

    Raises:
        TypeError: with the attribute names and where to declare them.
    """
    missing = undeclared_state(level)
    if missing:
        raise TypeError(
            f"{type(level).__name__} holds {', '.join(missing)} with state but declares it in none of modules(), "
            "optimizers(), estimators(): declare it there, or it would be neither checkpointed nor synchronised"
        )


def level_state(level: Framework, include_buffer: bool) -> dict[str, Any]:
    """One level's declared parts and replay (with its HER buffer if ``include_buffer``)."""
    return {
        "parts": {name: part.state_dict() for name, part in level.declared_parts().items()},
        "replay": level.replay.state_dict(include_buffer),
    }


def load_level_state(level: Framework, state: dict[str, Any], worker_state: bool) -> None:
    """Restore :func:`level_state`; without ``worker_state`` the replay keeps its own buffer and penalties.

    Raises:
        KeyError: a declared part is missing from ``state`` (a checkpoint of another version of the code).
    """
    for name, part in level.declared_parts().items():
        part.load_state_dict(state["parts"][name])
    level.replay.load_state_dict(state["replay"], worker_state)


def parameter_digest(tensors: Iterable[torch.Tensor]) -> str:
    """SHA-256 of the tensors' bytes, in order."""
    digest = hashlib.sha256()
    for tensor in tensors:
        digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()
