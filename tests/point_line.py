"""A deterministic goal env for hand-computed hierarchy tests: a point on a line, x in [-1, 1].

Observation and achieved goal: (x,). An action a in [-1, 1] moves the point by ``STEP``·a. The point starts at
0; the goal is ``GOAL``. Reward 0 within ``THRESHOLD`` of the goal, else -1; the episode runs ``HORIZON`` steps.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

STEP = 0.1
GOAL = 0.8
THRESHOLD = 0.05
HORIZON = 4
ID = "tests/PointLine-v0"


class PointLine(gym.Env):
    """The point on a line (module docstring)."""

    def __init__(self) -> None:
        box = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.x = np.zeros(1, np.float32)

    def goal_space_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Subgoals anywhere on the line."""
        return np.array([-1.0], np.float32), np.array([1.0], np.float32)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """0 within THRESHOLD, else -1, vectorised over leading axes."""
        distance = np.abs(np.asarray(achieved_goal) - np.asarray(desired_goal))[..., 0]
        return -(distance > THRESHOLD).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        self.x = np.zeros(1, np.float32)
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        self.x = np.clip(self.x + STEP * np.asarray(action, np.float32), -1.0, 1.0).astype(np.float32)
        obs = self._obs()
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None))
        return obs, reward, False, False, {"is_success": float(reward == 0.0)}

    def _obs(self) -> dict[str, np.ndarray]:
        goal = np.array([GOAL], np.float32)
        return {"observation": self.x.copy(), "achieved_goal": self.x.copy(), "desired_goal": goal}


def make() -> gym.Env:
    """The env with its time limit, as gymnasium builds registered envs."""
    if ID not in gym.registry:
        gym.register(ID, entry_point=PointLine, max_episode_steps=HORIZON)
    return gym.make(ID)
