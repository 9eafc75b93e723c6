"""Where a BlockStack policy fails: ``python experiments/block_stack_failures.py <run dir> [--episodes 50]``.

Loads the run's ``checkpoint.pt``, plays deterministic test episodes (reset seeds 500,000 onwards, apart from
the training and evaluation seeds) and splits the outcomes per block (block 1 is the tower's bottom): is it at
its goal, is the gripper at its goal, did the block move at all, how close did the gripper come to it. Any
number of blocks, with the gripper goal above or without one (``env.gripper_goal=none``, where the gripper
counts as at its goal).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ideas.runner import trained_run
from ideas.trainer import Trainer

FIRST_SEED = 500_000


def episode_outcome(trainer: Trainer, seed: int) -> dict[str, np.ndarray]:
    """Final distances and movement of one deterministic test episode: scalars, or (n_blocks,) per block."""
    env = trainer.envs.test
    n = env.unwrapped.n_blocks
    obs, _ = env.reset(seed=seed)
    goal, start = obs["desired_goal"], obs["achieved_goal"].copy()
    closest = np.full(n, np.inf)
    policy = trainer.test_policy()
    for _ in range(trainer.envs.episode_steps):
        obs, _, _, _, info = env.step(policy(obs))
        # The gripper's position opens the observation; the blocks' close the achieved goal.
        blocks = obs["achieved_goal"][-3 * n :].reshape(n, 3)
        closest = np.minimum(closest, np.linalg.norm(blocks - obs["observation"][0:3], axis=1))
    # The env's own per-component distances (the gripper's first when it has a goal), as its success uses them.
    end, begin = env.unwrapped.goal_distances(obs["achieved_goal"], goal), env.unwrapped.goal_distances(start, goal)
    return {
        "success": np.array(float(info["is_success"])),
        "gripper_distance": np.array(end[0] if end.size > n else 0.0),
        "block_distance": end[-n:],
        "block_start_distance": begin[-n:],
        "block_moved": env.unwrapped.goal_distances(obs["achieved_goal"], start)[-n:],
        "closest_approach": closest,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    trainer, state = trained_run(args.run_dir)
    rows = [episode_outcome(trainer, FIRST_SEED + i) for i in range(args.episodes)]
    col = {key: np.stack([row[key] for row in rows]) for key in rows[0]}
    threshold = trainer.envs.test.unwrapped.distance_threshold
    blocks_ok, gripper_ok = col["block_distance"] < threshold, col["gripper_distance"] < threshold
    print(f"{args.episodes} test episodes after {state.training['loop']['env_steps']:,} env steps")
    print(f"  success                         {col['success'].mean():.2f}")
    print(f"  gripper at its goal             {gripper_ok.mean():.2f}")
    print(f"  all blocks at goal, gripper not {(blocks_ok.all(1) & ~gripper_ok).mean():.2f}")
    for i in range(blocks_ok.shape[1]):
        print(f"  block {i + 1}")
        print(f"    at its goal                   {blocks_ok[:, i].mean():.2f}")
        print(f"    moved more than 2 cm          {(col['block_moved'][:, i] > 0.02).mean():.2f}")
        print(f"    median closest gripper-block  {np.median(col['closest_approach'][:, i]):.3f} m")
        print(
            f"    median block-goal distance    {np.median(col['block_distance'][:, i]):.3f} m at the end, "
            f"{np.median(col['block_start_distance'][:, i]):.3f} m at the start"
        )


if __name__ == "__main__":
    main()
