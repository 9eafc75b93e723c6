"""FiniteCheck stops non-finite or out-of-box actions and reports non-finite observations with name and step."""

import gymnasium as gym
import numpy as np
import pytest

from ideas.wrappers.finite_check import FiniteCheck


class BrokenEnv(gym.Env):
    """Returns a NaN observation at its third step."""

    observation_space = gym.spaces.Dict({"observation": gym.spaces.Box(-np.inf, np.inf, (2,))})
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return {"observation": np.zeros(2)}, {}

    def step(self, action):
        self.t += 1
        value = np.nan if self.t == 3 else 0.0
        return {"observation": np.full(2, value)}, 0.0, False, False, {}


def test_non_finite_observation_is_reported_with_env_name_and_step():
    env = FiniteCheck(BrokenEnv(), "Broken")
    env.reset()
    env.step(np.zeros(1, np.float32))
    env.step(np.zeros(1, np.float32))
    with pytest.raises(FloatingPointError, match=r"Broken: non-finite observation .* at step 3"):
        env.step(np.zeros(1, np.float32))


@pytest.mark.parametrize(("action", "error"), [(np.array([np.nan]), FloatingPointError), (np.array([1.5]), ValueError)])
def test_bad_actions_never_reach_the_env(action, error):
    env = FiniteCheck(BrokenEnv(), "Broken")
    env.reset()
    with pytest.raises(error, match=r"Broken: .*action"):
        env.step(action.astype(np.float32))
    assert env.unwrapped.t == 0
