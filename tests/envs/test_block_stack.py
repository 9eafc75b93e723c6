"""BlockStack: goal layout per variant, success semantics on hand-placed states, observation size."""

import numpy as np
import pytest

from ideas.envs.block_stack import EDGE, TABLE_TOP, BlockStackEnv


@pytest.mark.parametrize(
    ("n", "gripper_goal", "goal_size"), [(1, "above", 6), (1, "none", 3), (3, "above", 12), (4, "none", 12)]
)
def test_shapes_per_variant(n, gripper_goal, goal_size):
    env = BlockStackEnv(n_blocks=n, gripper_goal=gripper_goal)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (10 + 16 * n,)
    assert obs["achieved_goal"].shape == obs["desired_goal"].shape == (goal_size,)


def test_goal_is_a_tower_with_the_gripper_above():
    env = BlockStackEnv(n_blocks=3, gripper_height=0.1)
    env.reset(seed=4)
    goal = env.goal.reshape(-1, 3)
    gripper, blocks = goal[0], goal[1:]
    np.testing.assert_allclose(blocks[:, :2], np.repeat(blocks[:1, :2], 3, axis=0))
    np.testing.assert_allclose(blocks[:, 2], TABLE_TOP + (np.arange(3) + 0.5) * EDGE)
    np.testing.assert_allclose(gripper, blocks[-1] + [0, 0, 0.1])
    assert np.all(np.abs(blocks[0, :2] - env.initial_gripper_xpos[:2]) <= 0.15)


def test_blocks_start_apart_on_the_table():
    env = BlockStackEnv(n_blocks=4)
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        blocks = obs["achieved_goal"].reshape(-1, 3)[1:]
        np.testing.assert_allclose(blocks[:, 2], TABLE_TOP + EDGE / 2, atol=1e-6)
        gaps = [np.linalg.norm(a[:2] - b[:2]) for i, a in enumerate(blocks) for b in blocks[i + 1 :]]
        assert min(gaps) >= 0.08


def test_success_needs_every_component_within_the_threshold():
    env = BlockStackEnv(n_blocks=2, distance_threshold=0.05)
    goal = np.array([1.3, 0.7, 0.6, 1.3, 0.7, 0.425, 1.3, 0.7, 0.475])
    on_target = goal.copy()
    assert env.compute_reward(on_target, goal, None) == 0.0
    just_inside = goal.copy()
    just_inside[3] += 0.049
    assert env.compute_reward(just_inside, goal, None) == 0.0
    just_outside = goal.copy()
    just_outside[6] += 0.051
    assert env.compute_reward(just_outside, goal, None) == -1.0
    gripper_missing = goal.copy()
    gripper_missing[2] += 0.2
    assert env.compute_reward(gripper_missing, goal, None) == -1.0
    batch = np.stack([on_target, just_inside, just_outside, gripper_missing])
    np.testing.assert_array_equal(env.compute_reward(batch, np.tile(goal, (4, 1)), None), [0.0, 0.0, -1.0, -1.0])


def test_block_placed_exactly_on_target_succeeds_in_the_simulation():
    env = BlockStackEnv(n_blocks=1, gripper_goal="none")
    env.reset(seed=1)
    adr = env._block_qpos[0]
    env.data.qpos[adr : adr + 3] = env.goal
    env.data.qvel[:] = 0
    obs, reward, _, _, info = env.step(np.zeros(4))
    assert reward == 0.0 and info["is_success"] == 1.0
    np.testing.assert_allclose(obs["achieved_goal"], env.goal, atol=0.01)


OVER = np.array([0.0, 0.0, 0.05])  # where the open gripper waits above the block
CARRY_HEIGHT = np.array([0.0, 0.0, 0.02])  # the block is carried this far above its goal, then set down


def toward(position, target):
    """A saturating proportional step: the env moves the gripper by at most 5 cm per unit of action."""
    return np.clip(10.0 * (target - position), -1.0, 1.0)


def scripted_episode(env, seed):
    """Reach over the block, grasp it, carry it to its goal, release, lift the gripper to its goal."""
    obs, _ = env.reset(seed=seed)
    gripper_goal, block_goal = obs["desired_goal"][:3], obs["desired_goal"][3:6]
    phase, wait = "over", 0
    for _ in range(50):
        gripper, block = obs["observation"][:3], obs["observation"][10:13]
        action, fingers_open = np.zeros(4), phase in ("over", "down", "release", "lift")
        if phase == "over":
            action[:3] = toward(gripper, block + OVER)
            phase = "down" if np.linalg.norm(gripper - block - OVER) < 0.02 else phase
        elif phase == "down":
            action[:3] = toward(gripper, block)
            phase = "grasp" if np.linalg.norm(gripper - block) < 0.01 else phase
        elif phase == "grasp":
            wait += 1
            phase = "carry" if wait >= 2 else phase
        elif phase == "carry":
            action[:3] = toward(block, block_goal + CARRY_HEIGHT)
            phase = "place" if np.linalg.norm(block[:2] - block_goal[:2]) < 0.01 else phase
        elif phase == "place":
            action[:3] = toward(block, block_goal)
            phase, wait = ("release", 0) if abs(block[2] - block_goal[2]) < 0.005 else (phase, wait)
        elif phase == "release":
            wait += 1
            phase = "lift" if wait >= 2 else phase
        else:
            action[:3] = toward(gripper, gripper_goal)
        action[3] = 1.0 if fingers_open else -1.0
        obs, _, _, _, info = env.step(action)
    return info["is_success"]


def gripper_only_episode(env, seed):
    """Move only the gripper to its goal, never touching the block: success only if the block starts there."""
    obs, _ = env.reset(seed=seed)
    for _ in range(50):
        obs, _, _, _, info = env.step(np.append(toward(obs["observation"][:3], obs["desired_goal"][:3]), 1.0))
    return info["is_success"]


def test_the_default_task_is_solvable_within_the_episode_and_far_above_the_free_floor():
    """The ceiling a scripted controller reaches beside the floor a policy gets for free (README numbers)."""
    env = BlockStackEnv()
    ceiling = np.mean([scripted_episode(env, seed) for seed in range(100)])
    floor = np.mean([gripper_only_episode(env, seed) for seed in range(100)])
    assert ceiling >= 0.9
    assert floor <= 0.15
