"""Hindsight Experience Replay: whole episodes stored once, goals relabelled at sample time."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
GRAVITY = 9.81
ENERGY_CLIP = 0.5  # the clip of a transition's energy gain (Zhao & Tresp, 2018)


def trajectory_energy(achieved_goals: np.ndarray, dt: float, clip: float = ENERGY_CLIP) -> np.ndarray:
    """The energy-based priority of one episode (Zhao & Tresp, 2018, "Energy-Based Hindsight Experience
    Prioritization"): how much energy each point its achieved goals name gained.

    Args:
        achieved_goals: (T+1, 3·k), the xyz positions of the k points a goal names (gripper, blocks, torso).
        dt: seconds per env step.

    Returns:
        (k,) per point Σ_t clip(E_t - E_{t-1}, 0, clip), with E_t = g·z_t + ½·|v_t|² and
        v_t = (p_t - p_{t-1}) / dt per unit mass; a point that never moved scores 0.
    """
    points = achieved_goals.reshape(achieved_goals.shape[0], -1, 3).astype(np.float64)
    velocity = np.diff(points, axis=0) / dt  # (T, k, 3)
    energy = GRAVITY * points[1:, :, 2] + 0.5 * np.square(velocity).sum(-1)  # (T, k)
    return np.clip(np.diff(energy, axis=0), 0.0, clip).sum(0)


def episode_priorities(energies: np.ndarray) -> np.ndarray:
    """(E,) replay weights from per-point energies (E, k): Σ_points energy / (mean energy of that point).

    Each point counts on its own scale, so a gripper that moves in every episode does not drown a block that
    moves in a few; with one point this is plain energy-proportional replay.
    """
    means = energies.mean(0)
    return (energies / np.where(means > 0.0, means, 1.0)).sum(1)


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
    rewards: np.ndarray  # (B,), Σ_{i<m} γ^i·r_{t+i}, recomputed for the relabelled goal
    discounts: np.ndarray  # (B,), γ^m: the weight of the bootstrap from next_observations = s_{t+m}


class HerReplayBuffer:
    """A ring buffer of whole episodes with 'future' goal relabelling (Andrychowicz et al., 2017).

    Each stored step keeps its observation, achieved goal, desired goal and action exactly once;
    relabelled goals are looked up at sample time, so the buffer costs
    4·(obs_dim + 2·goal_dim + act_dim) bytes per transition plus one observation and one achieved goal
    per episode. Time-limit truncation is not a terminal state: every transition bootstraps. With
    ``n_step`` > 1 a transition carries the discounted reward of up to n steps, all for its one (relabelled)
    goal, and bootstraps from the state m = min(n, T - t) steps later (uncorrected n-step returns, as in
    multi-step HER, Yang et al. 2021: faster propagation of the sparse reward, biased by the behaviour's actions).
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
        priority: str = "uniform",
        dt: float = 1.0,
        n_step: int = 1,
        gamma: float = 1.0,
    ) -> None:
        """Args:
        capacity: transitions kept; rounded down to whole episodes (at least one).
        horizon: T, the most steps of an episode; shorter episodes keep their own length (hindsight windows
            of a level above the bottom of a hierarchy are one subgoal shorter than its attempts).
        her_k: relabelled goals per real goal; relabel probability k / (k + 1).
        reward_fn: the env's vectorised ``compute_reward`` (achieved (B, g), desired (B, g)) -> (B,).
        rng: source of the sampling randomness.
        priority: ``uniform`` episodes, or ``energy``: episodes drawn in proportion to
            :func:`episode_priorities` of their :func:`trajectory_energy` (goals must be stacks of xyz
            points), so that the few episodes in which an object moved are replayed more often than the many
            in which it stood still.
        dt: seconds per env step, for the energy's velocities.
        n_step: n, the reward steps a transition sums before it bootstraps.
        gamma: γ, the discount of those rewards and of the bootstrap.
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
        self.priority = priority
        self.dt = dt
        self.n_step = n_step
        self.gamma = gamma
        self.lengths = np.full(self.max_episodes, horizon, np.int64)  # T_e, the steps of each stored episode
        self.energy = np.zeros((self.max_episodes, goal_dim // 3), np.float64)
        self._cumulative: np.ndarray | None = None  # cumulative replay weights, rebuilt after a store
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
            "lengths": self.lengths[:n],
            "n_episodes": n,
            "next": self._next,
        }

    def load_state_dict(self, state: dict[str, np.ndarray | int]) -> None:
        """Restore :meth:`state_dict` into a buffer of the same shape."""
        n = int(state["n_episodes"])
        for name in ("observations", "achieved_goals", "desired_goals", "actions"):
            getattr(self, name)[:n] = np.asarray(state[name])
        self.lengths[:n] = np.asarray(state.get("lengths", np.full(n, self.horizon)))  # older checkpoints: all T
        self.n_episodes, self._next = n, int(state["next"])
        if self.priority == "energy":
            self.energy[:n] = [trajectory_energy(a[: length + 1], self.dt)
                               for a, length in zip(self.achieved_goals[:n], self.lengths[:n], strict=True)]
            self._cumulative = None

    @property
    def n_transitions(self) -> int:
        """Transitions stored: the steps of all stored episodes."""
        return int(self.lengths[: self.n_episodes].sum())

    def store(self, episode: Episode) -> None:
        """Write one episode of at most T steps, overwriting the oldest when full."""
        steps = len(episode.actions)
        if not 0 < steps <= self.horizon:
            raise ValueError(f"an episode of {steps} steps does not fit a buffer of episodes of {self.horizon}")
        i = self._next
        self.observations[i, : steps + 1] = episode.observations
        self.achieved_goals[i, : steps + 1] = episode.achieved_goals
        self.desired_goals[i, :steps] = episode.desired_goals
        self.actions[i, :steps] = episode.actions
        self.lengths[i] = steps
        if self.priority == "energy":
            self.energy[i] = trajectory_energy(episode.achieved_goals, self.dt)
            self._cumulative = None
        self._next = (i + 1) % self.max_episodes
        self.n_episodes = min(self.n_episodes + 1, self.max_episodes)

    def _sample_episodes(self, batch_size: int) -> np.ndarray:
        """(B,) episode indices: uniform, or in proportion to :func:`episode_priorities` (uniform while no
        point has moved)."""
        n = self.n_episodes
        if self.priority == "energy" and self._cumulative is None:  # once per stored episode, not per update
            self._cumulative = np.cumsum(episode_priorities(self.energy[:n]))
        if self.priority != "energy" or self._cumulative[-1] == 0.0:
            return self.rng.integers(0, n, batch_size)
        total = self._cumulative[-1]
        return np.searchsorted(self._cumulative, self.rng.random(batch_size) * total, side="right")

    def sample(self, batch_size: int) -> Transitions:
        """Sample transitions (episodes as :meth:`_sample_episodes` draws them, steps uniformly); with
        probability k/(k+1) the goal becomes an achieved goal of the same episode at a future step t' in
        [t+1, T_e], and the rewards are recomputed for it."""
        if self.n_episodes == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        ep = self._sample_episodes(batch_size)
        length = self.lengths[ep]  # T_e, (B,)
        t = self.rng.integers(0, length)
        relabel = self.rng.random(batch_size) < self.future_p
        future_t = t + 1 + (self.rng.random(batch_size) * (length - t)).astype(np.int64)
        goals = self.desired_goals[ep, t]
        goals[relabel] = self.achieved_goals[ep[relabel], future_t[relabel]]
        steps = np.minimum(self.n_step, length - t)  # m, (B,)
        rewards = self._discounted_rewards(ep, t, steps, goals)
        return Transitions(
            observations=self.observations[ep, t],
            next_observations=self.observations[ep, t + steps],
            goals=goals,
            actions=self.actions[ep, t],
            rewards=rewards.astype(np.float32),
            discounts=np.power(self.gamma, steps).astype(np.float32),
        )

    def _discounted_rewards(self, ep: np.ndarray, t: np.ndarray, steps: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """(B,) Σ_{i<m} γ^i·r(achieved_{t+i+1}, goal) for m = ``steps`` (B,)."""
        total = np.zeros(len(t), np.float64)
        for i in range(int(steps.max(initial=0))):  # a batch may be all subgoal-test penalties
            reached = np.minimum(t + i + 1, self.horizon)  # steps past an episode's end are masked out below
            reward = np.asarray(self.reward_fn(self.achieved_goals[ep, reached], goals), np.float64)
            total += np.where(i < steps, self.gamma**i * reward, 0.0)
        return total
