"""What one level of an agent acts on: its spaces, its episode length and how its actions map to the world.

A flat agent has one level, the bottom, which acts in the env's action box for the whole episode. An agent of
several levels (HAC, Levy et al. 2019) stacks levels whose actions are subgoals: level i > 0 acts in the
subgoal space (the env's goal space, inside the box the env declares), and each of its actions gives level
i - 1 exactly ``time_scales[i-1]`` actions to reach that subgoal. Every level is goal-conditioned: its input is
the env's observation and its (sub)goal, and its reward is the env's -1 / 0 reward for that (sub)goal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ideas.loop import LoopState

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class LevelSpace:
    """The spaces and the episode length of one level.

    Attributes:
        index: 0 for the bottom level, which acts in the env.
        levels: the number of levels of the agent (1: flat).
        obs_dim: size of the env's observation, the level's state.
        goal_dim: size of a (sub)goal, the env's goal space.
        action_low: (act_dim,) low corner of the box the level's actions in [-1, 1] are mapped onto: the env's
            action box at the bottom, the subgoal box above it.
        action_high: (act_dim,) high corner of that box.
        horizon: the level's actions per attempt: the env's episode length for a flat agent, the time scale
            H_1 for the bottom of a hierarchy, the episode length over the product of all time scales for
            the top level.
        reward_fn: the env's vectorised reward (achieved (B, g), goal (B, g)) -> (B,), -1 or 0.
        dt: seconds per action of the level (for energy-based replay priority): the env's step at the bottom,
            H times the level below's above it.
        steps_per_action: env steps one action of the level lasts: 1 at the bottom, the product of the time
            scales below it above.
        subgoal_offset: (goal_dim,) for a level above the bottom that proposes subgoals relative to the achieved
            goal where it acts (HIRO-style): action 1 is that far from it, per coordinate; None for subgoals
            anywhere in the box (HAC) and at the bottom.
    """

    index: int
    levels: int
    obs_dim: int
    goal_dim: int
    action_low: np.ndarray
    action_high: np.ndarray
    horizon: int
    reward_fn: RewardFn
    dt: float
    steps_per_action: int = 1
    subgoal_offset: np.ndarray | None = None

    @property
    def act_dim(self) -> int:
        """Size of the level's action: the env's action at the bottom, a subgoal above it."""
        return int(self.action_low.shape[0])

    @property
    def name(self) -> str:
        """``level<i>``, the prefix of this level's metrics in a hierarchy."""
        return f"level{self.index}"

    @property
    def in_hierarchy(self) -> bool:
        """Whether the agent has more than one level."""
        return self.levels > 1

    def to_box(self, action: np.ndarray) -> np.ndarray:
        """A policy action in [-1, 1] mapped onto the level's action box (env action or subgoal)."""
        low, high = self.action_low, self.action_high
        return np.clip(low + (action + 1.0) * 0.5 * (high - low), low, high)

    def from_box(self, value: np.ndarray) -> np.ndarray:
        """The policy action in [-1, 1] that :meth:`to_box` maps onto ``value`` (clipped into the box).

        Hindsight action transitions use it: the subgoal the level below actually reached, as an action.
        """
        low, high = self.action_low, self.action_high
        span = np.where(high > low, high - low, 1.0)
        return np.clip(2.0 * (value - low) / span - 1.0, -1.0, 1.0).astype(np.float32)

    def subgoal(self, action: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """The subgoal (env goal coordinates, inside the box) that ``action`` in [-1, 1] proposes where the
        achieved goal is ``origin``: ``origin + action · subgoal_offset``, or :meth:`to_box` without offsets."""
        if self.subgoal_offset is None:
            return self.to_box(action)
        return np.clip(origin + action * self.subgoal_offset, self.action_low, self.action_high)

    def subgoal_action(self, subgoal: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """The action in [-1, 1] that :meth:`subgoal` maps onto ``subgoal`` from ``origin`` (clipped when it
        lies beyond the offsets). Hindsight action transitions use it for the subgoal actually reached.

        A level below that went further than the offsets allow gets the nearest action the policy can propose,
        as HIRO clips its relabelled goals to the goal range. In 4 exploring episodes of AntReach's development
        run (seed 1 at 62,000 env steps, docs/tuning.md) 9 % of the upper level's attempts and 11 % of its
        hindsight windows' subgoals ended further than the offsets allow, by a median factor of 1.13."""
        if self.subgoal_offset is None:
            return self.from_box(subgoal)
        return np.clip((subgoal - origin) / self.subgoal_offset, -1.0, 1.0).astype(np.float32)

    def reached(self, achieved: np.ndarray, goal: np.ndarray) -> bool:
        """Whether ``achieved`` is within the env's threshold of ``goal`` (reward 0)."""
        return bool(np.asarray(self.reward_fn(achieved[None], goal[None]))[0] == 0.0)


@dataclass
class Level:
    """What a plugin instance is given to learn one level: its space, the random stream of its worker, how many
    hindsight windows its replay keeps per attempt (0 at the bottom) and the loop position it may read (one
    object for every level of the agent, owned by the trainer)."""

    space: LevelSpace
    rng: np.random.Generator
    hindsight_windows: int
    loop: LoopState
