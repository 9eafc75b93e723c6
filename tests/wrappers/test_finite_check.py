"""FiniteCheck stops non-finite or out-of-box actions and reports non-finite observations with name and step;
a non-finite value is a divergence (exit 3 through the runner), told in one line."""

import gymnasium as gym
import numpy as np
import pytest

from ideas.failures import TrainingDiverged
from ideas.wrappers.finite_check import EnvDiverged, FiniteCheck


class BrokenEnv(gym.Env):
    """Returns a NaN observation at its third step."""

    observation_space = gym.spaces.Dict({"observation": gym.spaces.Box(-np.inf, np.inf, (40,))})
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return {"observation": np.zeros(40)}, {}

    def step(self, action):
        self.t += 1
        value = np.nan if self.t == 3 else 0.0
        return {"observation": np.full(40, value)}, 0.0, False, False, {}


def test_non_finite_observation_is_reported_with_env_name_and_step():
    env = FiniteCheck(BrokenEnv(), "Broken")
    env.reset()
    env.step(np.zeros(1, np.float32))
    env.step(np.zeros(1, np.float32))
    one_line = r"^Broken: non-finite observation \(entries 0, 1, 2, 3, 4, … of 40\) at step 3$"
    with pytest.raises(EnvDiverged, match=one_line):
        env.step(np.zeros(1, np.float32))
    assert issubclass(EnvDiverged, TrainingDiverged) and issubclass(EnvDiverged, FloatingPointError)


@pytest.mark.parametrize(("action", "error"), [(np.array([np.nan]), EnvDiverged), (np.array([1.5]), ValueError)])
def test_bad_actions_never_reach_the_env(action, error):
    env = FiniteCheck(BrokenEnv(), "Broken")
    env.reset()
    with pytest.raises(error, match=r"Broken: .*action"):
        env.step(action.astype(np.float32))
    assert env.unwrapped.t == 0
