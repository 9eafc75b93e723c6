"""The training loop's position, held by the framework as one object, and the events the loop reports.

:class:`LoopState` is checkpointed as a whole, so a plugin's attributes cannot clobber the loop's counters and
the checkpoint code does not list them one by one. :class:`LoopObserver` receives every event of the loop; the
runner implements it once (checkpoint, then MLflow, then the progress bar).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import torch


@dataclass
class LoopState:
    """Where training stands.

    Attributes:
        env_steps: env steps of all workers so far.
        epoch: finished epochs.
        episode_in_epoch: training episodes collected in the current epoch.
        sums: per train-metric sums over the current epoch's updates (0-d tensors).
        epoch_seconds: rollout and update seconds of the current epoch (evaluation excluded).
        history: the metrics of every finished epoch.
        streak: consecutive evaluations at or above the early-stopping threshold.
    """

    env_steps: int = 0
    epoch: int = 0
    episode_in_epoch: int = 0
    sums: dict[str, torch.Tensor] = field(default_factory=dict)
    epoch_seconds: float = 0.0
    history: list[dict[str, float]] = field(default_factory=list)
    streak: int = 0

    def state_dict(self) -> dict[str, Any]:
        """Every field by name (containers copied), as written into the checkpoint's ``loop`` entry."""
        return {f.name: _copied(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> LoopState:
        """The state :meth:`state_dict` wrote.

        Raises:
            KeyError: a field is missing (a checkpoint of another version of the code).
        """
        return cls(**{f.name: _copied(state[f.name]) for f in fields(cls)})

    def start_epoch(self) -> None:
        """Reset the per-epoch counters once an epoch is finished."""
        self.episode_in_epoch, self.sums, self.epoch_seconds = 0, {}, 0.0


def _copied(value: Any) -> Any:
    return type(value)(value) if isinstance(value, dict | list) else value


class LoopObserver:
    """Receives the training loop's events; every method does nothing unless overridden."""

    def started(self, loop: LoopState) -> None:
        """The loop begins (or continues from a checkpoint) at ``loop``."""

    def episode_done(self, loop: LoopState, env_steps: int) -> None:
        """A training episode and its updates are done; ``env_steps`` more steps of all workers were taken."""

    def epoch_done(self, loop: LoopState, metrics: dict[str, float]) -> None:
        """An epoch is finished and evaluated; ``metrics`` is its entry of ``loop.history``."""

    def stopping(self, loop: LoopState) -> None:
        """A stop was requested; the loop raises :class:`KeyboardInterrupt` once this returns."""
