"""A level's replay: its HER buffer, its observation and goal normalisers, its subgoal-test penalties, and the
normalised training batches they give."""

from __future__ import annotations

from dataclasses import fields
from typing import Any, NamedTuple

import numpy as np
import torch

from ideas.her import Episode, HerReplayBuffer, Transitions
from ideas.level import LevelSpace
from ideas.normalizer import RunningNormalizer


class Batch(NamedTuple):
    """A training batch as tensors on the training device.

    Attributes:
        inputs: (B, obs_dim + goal_dim), normalised observation and goal at t.
        actions: (B, act_dim) in [-1, 1].
        rewards: (B,) for the (possibly relabelled) goal: r_t, or Σ_{i<m} γ^i·r_{t+i} with ``n_step`` = n > 1;
            -H for a subgoal-test penalty of a level above the bottom.
        next_inputs: (B, obs_dim + goal_dim) at t + m (m = 1, or min(n, T - t)), same goal.
        discounts: (B,) γ^m, the weight of the bootstrap from ``next_inputs``: γ for one-step returns, 0 for a
            subgoal-test penalty (no bootstrap).
    """

    inputs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_inputs: torch.Tensor
    discounts: torch.Tensor


class SubgoalPenalties:
    """HAC's subgoal-test transitions of one level: (state, goal, missed subgoal) in a ring buffer; each is
    replayed with reward -H and no bootstrap, so the level learns which subgoals the levels below cannot reach.

    The ring keeps the latest ``capacity`` penalties. HAC keeps them in the level's one buffer, where they leave
    with the episodes they came from; here they leave on their own schedule, which differs only once the HER
    buffer is full and overwrites its oldest episodes."""

    def __init__(self, capacity: int, obs_dim: int, goal_dim: int, act_dim: int, penalty: float) -> None:
        self.penalty = penalty
        self.observations = np.zeros((capacity, obs_dim), np.float32)
        self.goals = np.zeros((capacity, goal_dim), np.float32)
        self.actions = np.zeros((capacity, act_dim), np.float32)
        self.count = 0
        self._next = 0

    def add(self, observation: np.ndarray, goal: np.ndarray, action: np.ndarray) -> None:
        """Keep one missed subgoal ``action`` proposed at ``observation`` for ``goal``."""
        i = self._next
        self.observations[i], self.goals[i], self.actions[i] = observation, goal, action
        self._next = (i + 1) % len(self.observations)
        self.count = min(self.count + 1, len(self.observations))

    def sample(self, n: int, rng: np.random.Generator) -> Transitions:
        """``n`` penalty transitions drawn uniformly: reward -H, discount 0."""
        i = rng.integers(0, self.count, n)
        return Transitions(
            observations=self.observations[i],
            next_observations=self.observations[i],
            goals=self.goals[i],
            actions=self.actions[i],
            rewards=np.full(n, self.penalty, np.float32),
            discounts=np.zeros(n, np.float32),
        )

    def state_dict(self) -> dict[str, Any]:
        """The kept transitions and the write position."""
        n = self.count
        kept = {"observations": self.observations[:n], "goals": self.goals[:n], "actions": self.actions[:n]}
        return kept | {"count": n, "next": self._next}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        n = int(state["count"])
        for name in ("observations", "goals", "actions"):
            getattr(self, name)[:n] = np.asarray(state[name])
        self.count, self._next = n, int(state["next"])


class LevelReplay:
    """Everything a level remembers: HER episodes, normaliser statistics and, above the bottom of a hierarchy,
    subgoal-test penalties."""

    def __init__(self, space: LevelSpace, hp: Any, rng: np.random.Generator, device: torch.device,
                 windows: int = 0) -> None:
        """``hp`` holds the framework's replay settings (:class:`~ideas.framework.FrameworkHyperparameters`);
        ``windows``: the hindsight windows the level keeps per attempt (``hierarchy.hindsight_windows``)."""
        self.rng = rng
        self.device = device
        # The share of the kept transitions that start where the level proposed a subgoal: H of H + n·(H - 1).
        self.proposed_share = space.horizon / (space.horizon + windows * (space.horizon - 1))
        self.obs_norm = RunningNormalizer(space.obs_dim, clip=hp.norm_clip)
        self.goal_norm = RunningNormalizer(space.goal_dim, clip=hp.norm_clip)
        self.buffer = HerReplayBuffer(
            capacity=hp.buffer_size,
            horizon=space.horizon,
            obs_dim=space.obs_dim,
            goal_dim=space.goal_dim,
            act_dim=space.act_dim,
            her_k=hp.her_k,
            reward_fn=space.reward_fn,
            rng=rng,
            priority=hp.her_priority,
            dt=space.dt,
            n_step=hp.n_step,
            gamma=hp.gamma,
        )
        self.penalties = None
        if space.index > 0:
            dims = (space.obs_dim, space.goal_dim, space.act_dim)
            self.penalties = SubgoalPenalties(hp.buffer_size, *dims, penalty=-float(space.horizon))

    def store(self, episode: Episode) -> None:
        """Keep one episode (an attempt, in a hierarchy) and fold it into the normalisers (all workers together)."""
        self.buffer.store(episode)
        self._normalise([episode])

    def store_windows(self, windows: list[Episode]) -> None:
        """Keep a level's hindsight windows of one episode (``ideas/hierarchy.py``), folded into the normalisers
        in one update (all workers together)."""
        if not windows:
            return
        for window in windows:
            self.buffer.store(window)
        self._normalise(windows)

    def _normalise(self, episodes: list[Episode]) -> None:
        """Fold the observations and goals of ``episodes`` into the normalisers (all workers together)."""
        self.obs_norm.update(np.concatenate([e.observations for e in episodes]))
        self.goal_norm.update(np.concatenate([g for e in episodes for g in (e.desired_goals, e.achieved_goals)]))

    def inputs(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The normalised network input (..., obs_dim + goal_dim) of observations and goals."""
        return np.concatenate([self.obs_norm(observation), self.goal_norm(goal)], axis=-1)

    def sample(self, batch_size: int) -> Batch:
        """A relabelled, normalised batch; subgoal-test penalties take the share of it they would take without
        hindsight windows (their count over the penalties and the transitions kept from subgoals the level
        proposed), and the rest is drawn from every kept transition, windows included. With n windows of an
        attempt of H subgoals, a penalty is therefore replayed (H + n·(H - 1)) / H times as often as a proposed
        transition: windows add variety to the rest of the batch without diluting the penalties."""
        t = self.buffer.sample(batch_size - self._penalty_share(batch_size))
        if self.penalties is not None and len(t.rewards) < batch_size:
            t = _joined(t, self.penalties.sample(batch_size - len(t.rewards), self.rng))
        inputs = self.inputs(t.observations, t.goals)
        next_inputs = self.inputs(t.next_observations, t.goals)
        arrays = (inputs, t.actions, t.rewards, next_inputs, t.discounts)
        return Batch(*(torch.from_numpy(np.ascontiguousarray(a)).to(self.device) for a in arrays))

    def _penalty_share(self, batch_size: int) -> int:
        if self.penalties is None or self.penalties.count == 0:
            return 0
        kept = self.buffer.n_transitions * self.proposed_share
        return int(self.rng.binomial(batch_size, self.penalties.count / (self.penalties.count + kept)))

    def normalizer_state(self) -> dict[str, torch.Tensor]:
        """The normalisers' statistics as tensors, for a deployed policy."""
        return {
            f"{name}.{key}": torch.as_tensor(value)
            for name, norm in (("obs_norm", self.obs_norm), ("goal_norm", self.goal_norm))
            for key, value in norm.state_dict().items()
        }

    def state_dict(self, include_buffer: bool) -> dict[str, Any]:
        """Normalisers, penalties and (if ``include_buffer``) the HER buffer."""
        state: dict[str, Any] = {"obs_norm": self.obs_norm.state_dict(), "goal_norm": self.goal_norm.state_dict()}
        if self.penalties is not None:
            state["penalties"] = self.penalties.state_dict()
        if include_buffer:
            state["buffer"] = self.buffer.state_dict()
        return state

    def load_state_dict(self, state: dict[str, Any], worker_state: bool) -> None:
        """Restore :meth:`state_dict`; without ``worker_state`` only the shared normalisers."""
        self.obs_norm.load_state_dict(state["obs_norm"])
        self.goal_norm.load_state_dict(state["goal_norm"])
        if not worker_state:
            return
        if self.penalties is not None:
            self.penalties.load_state_dict(state["penalties"])
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])


def _joined(a: Transitions, b: Transitions) -> Transitions:
    return Transitions(**{f.name: np.concatenate([getattr(a, f.name), getattr(b, f.name)]) for f in fields(a)})
