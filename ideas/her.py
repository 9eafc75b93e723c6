"""Hindsight Experience Replay: whole episodes stored once, goals relabelled at sample time."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Episode:
    """One episode of T steps, float32.

    Attributes:
        observations: (T+1, obs_dim), the last one after the final step.
        achieved_goals: (T+1, goal_dim).
        desired_goals: (T, goal_dim), the goal the agent was given at each step.
        actions: (T, act_dim), in the policy's [-1, 1] range.
    """

    observations: np.ndarray
    achieved_goals: np.ndarray
    desired_goals: np.ndarray
    actions: np.ndarray


@dataclass
class Transitions:
    """A sampled batch of B relabelled transitions (numpy, float32)."""

    observations: np.ndarray  # (B, obs_dim)
    next_observations: np.ndarray  # (B, obs_dim)
    goals: np.ndarray  # (B, goal_dim), possibly relabelled
    actions: np.ndarray  # (B, act_dim)
    rewards: np.ndarray  # (B,), recomputed for the relabelled goal


class HerReplayBuffer:
    """A ring buffer of whole episodes with 'future' goal relabelling (Andrychowicz et al., 2017).

    Each stored step keeps its observation, achieved goal, desired goal and action exactly once;
    relabelled goals are looked up at sample time, so the buffer costs
    4·(obs_dim + 2·goal_dim + act_dim) bytes per transition plus one observation and one achieved goal
    per episode. Time-limit truncation is not a terminal state: every transition bootstraps.
    """

    def __init__(
        self,
        capacity: int,
        horizon: int,
        obs_dim: int,
        goal_dim: int,
        act_dim: int,
        her_k: int,
        reward_fn: RewardFn,
        rng: np.random.Generator,
    ) -> None:
        """Args:
        capacity: transitions kept; rounded down to whole episodes (at least one).
        horizon: T, the steps of every episode.
        her_k: relabelled goals per real goal; relabel probability k / (k + 1).
        reward_fn: the env's vectorised ``compute_reward`` (achieved (B, g), desired (B, g)) -> (B,).
        rng: source of the sampling randomness.
        """
        self.horizon = horizon
        self.max_episodes = max(1, capacity // horizon)
        self.future_p = her_k / (her_k + 1.0)
        self.reward_fn = reward_fn
        self.rng = rng
        self.observations = np.zeros((self.max_episodes, horizon + 1, obs_dim), np.float32)
        self.achieved_goals = np.zeros((self.max_episodes, horizon + 1, goal_dim), np.float32)
        self.desired_goals = np.zeros((self.max_episodes, horizon, goal_dim), np.float32)
        self.actions = np.zeros((self.max_episodes, horizon, act_dim), np.float32)
        self.n_episodes = 0
        self._next = 0

    @property
    def nbytes(self) -> int:
        """Bytes of the storage arrays."""
        return sum(a.nbytes for a in (self.observations, self.achieved_goals, self.desired_goals, self.actions))

    def state_dict(self) -> dict[str, np.ndarray | int]:
        """The stored episodes (only the filled rows) and the write position, for checkpoints."""
        n = self.n_episodes
        return {
            "observations": self.observations[:n],
            "achieved_goals": self.achieved_goals[:n],
            "desired_goals": self.desired_goals[:n],
            "actions": self.actions[:n],
            "n_episodes": n,
            "next": self._next,
        }

    def load_state_dict(self, state: dict[str, np.ndarray | int]) -> None:
        """Restore :meth:`state_dict` into a buffer of the same shape."""
        n = int(state["n_episodes"])
        for name in ("observations", "achieved_goals", "desired_goals", "actions"):
            getattr(self, name)[:n] = np.asarray(state[name])
        self.n_episodes, self._next = n, int(state["next"])

    def store(self, episode: Episode) -> None:
        """Write one episode, overwriting the oldest when full."""
        i = self._next
        self.observations[i] = episode.observations
        self.achieved_goals[i] = episode.achieved_goals
        self.desired_goals[i] = episode.desired_goals
        self.actions[i] = episode.actions
        self._next = (i + 1) % self.max_episodes
        self.n_episodes = min(self.n_episodes + 1, self.max_episodes)

    def sample(self, batch_size: int) -> Transitions:
        """Sample transitions uniformly; with probability k/(k+1) the goal becomes an achieved goal of the
        same episode at a future step t' in [t+1, T], and the reward is recomputed for it."""
        if self.n_episodes == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        ep = self.rng.integers(0, self.n_episodes, batch_size)
        t = self.rng.integers(0, self.horizon, batch_size)
        relabel = self.rng.random(batch_size) < self.future_p
        future_t = t + 1 + (self.rng.random(batch_size) * (self.horizon - t)).astype(np.int64)
        goals = self.desired_goals[ep, t]
        goals[relabel] = self.achieved_goals[ep[relabel], future_t[relabel]]
        rewards = self.reward_fn(self.achieved_goals[ep, t + 1], goals)
        return Transitions(
            observations=self.observations[ep, t],
            next_observations=self.observations[ep, t + 1],
            goals=goals,
            actions=self.actions[ep, t],
            rewards=np.asarray(rewards, np.float32),
        )
