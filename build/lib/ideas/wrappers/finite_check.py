"""A wrapper that stops bad numbers at the env boundary."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class FiniteCheck(gym.Wrapper):
    """Rejects non-finite or out-of-box actions and reports non-finite observations with env name and step."""

    def __init__(self, env: gym.Env, name: str) -> None:
        super().__init__(env)
        self.name = name
        self._step = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset and check the first observation."""
        self._step = 0
        obs, info = self.env.reset(**kwargs)
        self._check_obs(obs)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict]:
        """Check the action, step, check the observation."""
        space = self.env.action_space
        if not np.all(np.isfinite(action)):
            raise FloatingPointError(f"{self.name}: non-finite action {action} at step {self._step}")
        if not space.contains(np.asarray(action, dtype=space.dtype)):
            raise ValueError(f"{self.name}: action {action} outside the action space at step {self._step}")
        self._step += 1
        result = self.env.step(action)
        self._check_obs(result[0])
        return result

    def _check_obs(self, obs: dict[str, np.ndarray]) -> None:
        for key, value in obs.items():
            if not np.all(np.isfinite(value)):
                raise FloatingPointError(f"{self.name}: non-finite {key} {value} at step {self._step}")
