"""Where a BlockStack policy fails: ``python experiments/block_stack_failures.py <run dir> [--episodes 50]``.

Loads the run's ``checkpoint.pt``, plays deterministic test episodes (reset seeds 500,000 onwards, apart from
the training and evaluation seeds) and splits the outcomes: is the block at its goal, is the gripper at its
goal, did the block move at all, how close did the gripper come to the block. One block, with the gripper goal
above or without one (``env.gripper_goal=none``, where the gripper counts as at its goal).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ideas.framework import Framework
from ideas.runner import trained_agent

FIRST_SEED = 500_000


def episode_outcome(agent: Framework, seed: int) -> dict[str, float]:
    """Final distances and movement of one deterministic test episode."""
    env = agent.eval_env
    obs, _ = env.reset(seed=seed)
    # The gripper's position opens the observation; the block's closes the achieved goal (after the gripper's).
    goal, start_block = obs["desired_goal"], obs["achieved_goal"][-3:].copy()
    closest = np.inf
    for _ in range(agent.horizon):
        obs, _, _, _, info = env.step(agent.test_action(obs))
        gripper, block = obs["observation"][0:3], obs["achieved_goal"][-3:]
        closest = min(closest, float(np.linalg.norm(gripper - block)))
    gripper_distance = np.linalg.norm(gripper - goal[0:3]) if goal.size == 6 else 0.0
    return {
        "success": float(info["is_success"]),
        "gripper_distance": float(gripper_distance),
        "block_distance": float(np.linalg.norm(block - goal[-3:])),
        "block_start_distance": float(np.linalg.norm(start_block - goal[-3:])),
        "block_moved": float(np.linalg.norm(block - start_block)),
        "closest_approach": closest,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    agent, state = trained_agent(args.run_dir)
    if agent.goal_dim not in (3, 6):
        raise SystemExit(f"error: this breakdown is for one block (goal size 3 or 6), not goal size {agent.goal_dim}")
    rows = [episode_outcome(agent, FIRST_SEED + i) for i in range(args.episodes)]
    col = {key: np.array([row[key] for row in rows]) for key in rows[0]}
    threshold = agent.eval_env.unwrapped.distance_threshold
    block_ok, gripper_ok = col["block_distance"] < threshold, col["gripper_distance"] < threshold
    print(f"{args.episodes} test episodes after {state.training['loop']['env_steps']:,} env steps")
    print(f"  success                         {col['success'].mean():.2f}")
    print(f"  block at its goal               {block_ok.mean():.2f}")
    print(f"  gripper at its goal             {gripper_ok.mean():.2f}")
    print(f"  block at goal, gripper not      {(block_ok & ~gripper_ok).mean():.2f}")
    print(f"  block moved more than 2 cm      {(col['block_moved'] > 0.02).mean():.2f}")
    print(f"  median closest gripper-block    {np.median(col['closest_approach']):.3f} m")
    print(
        f"  median block-goal distance      {np.median(col['block_distance']):.3f} m at the end, "
        f"{np.median(col['block_start_distance']):.3f} m at the start"
    )


if __name__ == "__main__":
    main()
