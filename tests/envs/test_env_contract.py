"""What HER and the framework rely on, for every registered environment."""

import numpy as np
import pytest

from ideas.config import spec_from_overrides
from ideas.envs.registry import ENVS, make_env

NAMES = sorted(ENVS)


def build(name, *overrides, render_mode=None):
    spec = spec_from_overrides([f"env={name}", *overrides])
    return make_env(spec.env_name, spec.env_params, render_mode=render_mode)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    trajectory = [obs]
    rewards, successes = [], []
    for action in actions:
        obs, reward, terminated, _, info = env.step(action)
        assert not terminated
        trajectory.append(obs)
        rewards.append(reward)
        successes.append(info["is_success"])
    return trajectory, np.array(rewards), np.array(successes)


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_trajectory_other_seed_differs(name):
    env_a, env_b = build(name), build(name)
    actions = [env_a.action_space.sample() for _ in range(30)]
    a, _, _ = rollout(env_a, 11, actions)
    b, _, _ = rollout(env_b, 11, actions)
    for x, y in zip(a, b, strict=True):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])
    c, _, _ = rollout(env_b, 12, actions)
    assert not np.array_equal(a[0]["desired_goal"], c[0]["desired_goal"])


@pytest.mark.parametrize("name", NAMES)
def test_batched_compute_reward_equals_step_rewards_and_success(name):
    env = build(name)
    actions = [env.action_space.sample() for _ in range(40)]
    trajectory, rewards, successes = rollout(env, 3, actions)
    achieved = np.stack([o["achieved_goal"] for o in trajectory[1:]])
    desired = np.stack([o["desired_goal"] for o in trajectory[1:]])
    batch = env.unwrapped.compute_reward(achieved, desired, None)
    np.testing.assert_array_equal(batch, rewards)
    np.testing.assert_array_equal(batch == 0, successes.astype(bool))
    # A goal equal to the achieved goal is a success in the batched call too.
    np.testing.assert_array_equal(env.unwrapped.compute_reward(achieved, achieved, None), np.zeros(len(achieved)))


@pytest.mark.parametrize("name", NAMES)
def test_spaces_match_observations(name):
    env = build(name)
    obs, _ = env.reset(seed=0)
    for key, space in env.observation_space.spaces.items():
        assert obs[key].shape == space.shape, key


@pytest.mark.parametrize("name", NAMES)
def test_rgb_array_render_is_an_image(name, headless_gl):
    env = build(name, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank image
    env.close()


@pytest.mark.parametrize(
    ("gym_id", "steps"), [("ideas/BlockStack-v0", 50), ("ideas/AntReach-v0", 500), ("ideas/AntFourRooms-v0", 500)]
)
def test_importing_the_package_registers_gymnasium_ids_that_pass_the_checker(gym_id, steps, monkeypatch):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import ideas.envs  # noqa: F401 - the import registers the ids

    monkeypatch.setenv("MUJOCO_GL", "egl")
    env = gym.make(gym_id)
    assert env.spec.max_episode_steps == steps
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize(
    ("name", "overrides"),
    [
        ("AntReach", ()),
        ("AntFourRooms", ()),
        ("BlockStack", ()),
        ("BlockStack", ("env.n_blocks=2", "env.gripper_goal=none")),
    ],
)
def test_the_declared_goal_space_holds_the_goals_and_starts_of_resets(name, overrides):
    """``goal_space_bounds()``, the box a level above the bottom proposes subgoals in, fits the goal vector and
    holds every goal and every starting achieved goal."""
    env = build(name, *overrides)
    low, high = env.unwrapped.goal_space_bounds()
    shape = env.observation_space["desired_goal"].shape
    assert low.shape == high.shape == shape and np.all(low < high)
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        for key in ("desired_goal", "achieved_goal"):
            assert np.all((low <= obs[key]) & (obs[key] <= high)), (seed, key, obs[key])


def test_stable_baselines3_trains_on_blockstack_through_gymnasium(tmp_path):
    """Users of other libraries can use the task: SB3's SAC with its HerReplayBuffer runs on the plain id."""
    sb3 = pytest.importorskip("stable_baselines3", reason="the bench extra (pip install -e '.[bench]') adds SB3")
    import gymnasium as gym

    import ideas.envs  # noqa: F401

    model = sb3.SAC(
        "MultiInputPolicy",
        gym.make("ideas/BlockStack-v0"),
        replay_buffer_class=sb3.HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
        device="cpu",
    )
    model.learn(total_timesteps=300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() > 0


def test_the_adroit_notice_of_gymnasium_robotics_is_silenced():
    import subprocess
    import sys

    code = "import ideas.envs, gymnasium_robotics"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "AdroitHand" not in result.stderr
