"""The envs of a worker: one to train in, one to test in, their first reset seeds and their random state."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

EnvFactory = Callable[[], gym.Env]
RANK_SEED_OFFSET = 1_000
EVAL_SEED_OFFSET = 100_000


class TrainingEnvs:
    """A worker's training and test env; the first reset of each is seeded (seed + 1000·rank, and 100,000
    more for the test env), later resets continue the env's own random stream."""

    def __init__(self, make_env: EnvFactory, seed: int, rank: int) -> None:
        self.train = make_env()
        self.test = make_env()
        self.first_test_seed = seed + RANK_SEED_OFFSET * rank + EVAL_SEED_OFFSET
        self._train_seed: int | None = seed + RANK_SEED_OFFSET * rank
        self._test_seed: int | None = self.first_test_seed
        self.train.action_space.seed(self._train_seed)
        self.episode_steps: int = self.train.spec.max_episode_steps

    def reset_train(self) -> dict[str, np.ndarray]:
        """Start a training episode."""
        obs, _ = self.train.reset(seed=self._train_seed)
        self._train_seed = None
        return obs

    def reset_test(self) -> dict[str, np.ndarray]:
        """Start a test episode."""
        obs, _ = self.test.reset(seed=self._test_seed)
        self._test_seed = None
        return obs

    def state_dict(self) -> dict[str, Any]:
        """Both envs' random streams and the seeds of their next reset, for checkpoints."""
        return {
            "env": self.train.unwrapped.np_random.bit_generator.state,
            "eval_env": self.test.unwrapped.np_random.bit_generator.state,
            "env_seed": self._train_seed,
            "eval_seed": self._test_seed,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore :meth:`state_dict`."""
        self.train.unwrapped.np_random.bit_generator.state = state["env"]
        self.test.unwrapped.np_random.bit_generator.state = state["eval_env"]
        self._train_seed, self._test_seed = state["env_seed"], state["eval_seed"]


def goal_box(env: gym.Env) -> tuple[np.ndarray, np.ndarray]:
    """The (low, high) box of goals the env can ask for, which levels above the bottom propose subgoals in.

    An env declares it with ``goal_space_bounds()``; a Fetch env of gymnasium-robotics gives it through its
    goal sampling (the initial gripper position, offset, ± ``target_range``).

    Raises:
        ValueError: the env declares no bounded goal space.
    """
    unwrapped = env.unwrapped
    declared = getattr(unwrapped, "goal_space_bounds", None)
    if declared is not None:
        low, high = declared()
        return np.asarray(low, np.float32), np.asarray(high, np.float32)
    if hasattr(unwrapped, "initial_gripper_xpos") and hasattr(unwrapped, "target_range"):
        centre = np.asarray(unwrapped.initial_gripper_xpos[:3], np.float64) + getattr(unwrapped, "target_offset", 0.0)
        reach = float(unwrapped.target_range)
        return (centre - reach).astype(np.float32), (centre + reach).astype(np.float32)
    space = env.observation_space["desired_goal"]
    if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
        return space.low.astype(np.float32), space.high.astype(np.float32)
    raise ValueError(f"{env.spec.id if env.spec else env} declares no bounded goal space (goal_space_bounds())")
