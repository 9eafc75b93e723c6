"""The training loop's position, held by the trainer as one object, and the events the loop reports.

:class:`LoopState` is checkpointed as a whole, so a plugin's attributes cannot clobber the loop's counters and
the checkpoint code does not list them one by one. :class:`LoopObserver` receives every event of the loop; the
runner implements it once (checkpoint, then MLflow, then the progress bar).
"""

from __future__ import annotations

import math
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
        sums: per train-metric sums over the current epoch's updates (0-d tensors), keyed ``<prefix><key>``.
        epoch_seconds: rollout and update seconds of the current epoch (evaluation excluded).
        history: the metrics of every finished epoch.
        streak: consecutive evaluations at or above the early-stopping threshold.
        update_credit: per level, the fraction of an update owed but not yet taken (``updates_per_step`` times
            the transitions stored, carried across episodes so that any rate is honoured on average).
        update_counts: per metric prefix (``train/`` or ``level<i>/``), the updates of the current epoch.
        subgoal_counts: per ``level<i>/<what>``, the subgoals of the current epoch's training episodes.
    """

    env_steps: int = 0
    epoch: int = 0
    episode_in_epoch: int = 0
    sums: dict[str, torch.Tensor] = field(default_factory=dict)
    epoch_seconds: float = 0.0
    history: list[dict[str, float]] = field(default_factory=list)
    streak: int = 0
    update_credit: dict[int, float] = field(default_factory=dict)
    update_counts: dict[str, int] = field(default_factory=dict)
    subgoal_counts: dict[str, float] = field(default_factory=dict)

    def owed_updates(self, level: int, earned: float) -> int:
        """Add ``earned`` updates to ``level``'s credit and take the whole ones: how many updates to run now."""
        credit = self.update_credit.get(level, 0.0) + earned
        whole = math.floor(credit + 1e-9)
        self.update_credit[level] = credit - whole
        return whole

    def add_update(self, prefix: str, metrics: dict[str, torch.Tensor]) -> None:
        """Sum one update's metrics into the epoch's, as ``<prefix><key>``."""
        self.update_counts[prefix] = self.update_counts.get(prefix, 0) + 1
        for key, value in metrics.items():
            name = prefix + key
            self.sums[name] = self.sums.get(name, 0.0) + value.detach().float()

    def add_subgoal_counts(self, counts: dict[str, float]) -> None:
        """Add one training episode's subgoal counts (``level<i>/<what>``) to the epoch's."""
        for name, count in counts.items():
            self.subgoal_counts[name] = self.subgoal_counts.get(name, 0.0) + count

    def train_metrics(self) -> dict[str, float]:
        """The epoch's metric sums averaged over its updates of the same prefix."""
        return {name: float(total) / self.update_counts[_prefix(name)] for name, total in self.sums.items()}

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

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Take over the position :meth:`state_dict` wrote, in place (every level holds this one object).

        Raises:
            KeyError: a field is missing (a checkpoint of another version of the code).
        """
        restored = self.from_state_dict(state)
        for f in fields(self):
            setattr(self, f.name, getattr(restored, f.name))

    def start_epoch(self) -> None:
        """Reset the per-epoch counters once an epoch is finished."""
        self.episode_in_epoch, self.sums, self.epoch_seconds = 0, {}, 0.0
        self.update_counts, self.subgoal_counts = {}, {}


def _prefix(name: str) -> str:
    return name[: name.index("/") + 1]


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
