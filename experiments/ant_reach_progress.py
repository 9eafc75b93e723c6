"""How far an AntReach policy gets: ``python experiments/ant_reach_progress.py <run dir> [--episodes 20]``.

Loads the run's ``checkpoint.pt`` and plays deterministic test episodes (reset seeds 500,000 onwards, apart
from the training and evaluation seeds). A success rate of 0 can hide a policy that walks most of the way:
this prints the distance to the goal at the start, at the closest point and at the end, how often the torso
was within the threshold at some step (reached) against at the last step (success), and how often the ant
ended on its back.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ideas.envs.ant_reach import torso_up
from ideas.runner import trained_run
from ideas.trainer import Trainer

FIRST_SEED = 500_000


def episode_outcome(trainer: Trainer, seed: int) -> dict[str, float]:
    """Distances to the goal (m) and the outcome of one deterministic test episode."""
    env = trainer.envs.test
    obs, _ = env.reset(seed=seed)
    goal = obs["desired_goal"]
    start = float(np.linalg.norm(obs["achieved_goal"][:2] - goal[:2]))
    closest = start
    policy = trainer.test_policy()
    for _ in range(trainer.envs.episode_steps):
        obs, _, _, _, info = env.step(policy(obs))
        closest = min(closest, float(np.linalg.norm(obs["achieved_goal"][:2] - goal[:2])))
    threshold = env.unwrapped.distance_threshold
    return {
        "start": start,
        "closest": closest,
        "end": float(np.linalg.norm(obs["achieved_goal"][:2] - goal[:2])),
        "reached": float(closest < threshold),
        "success": float(info["is_success"]),
        "on_its_back": float(torso_up(obs["observation"]) < 0.0),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    trainer, state = trained_run(args.run_dir)
    if not hasattr(trainer.envs.test.unwrapped, "min_start_distance"):
        raise SystemExit("error: this breakdown is for AntReach runs")
    rows = [episode_outcome(trainer, FIRST_SEED + i) for i in range(args.episodes)]
    col = {key: np.array([row[key] for row in rows]) for key in rows[0]}
    print(f"{args.episodes} test episodes after {state.training['loop']['env_steps']:,} env steps")
    print(f"  success (within the threshold at the last step)   {col['success'].mean():.2f}")
    print(f"  reached (within the threshold at some step)       {col['reached'].mean():.2f}")
    print(f"  ended on its back                                 {col['on_its_back'].mean():.2f}")
    print(
        f"  median distance to the goal: start {np.median(col['start']):.2f} m, "
        f"closest {np.median(col['closest']):.2f} m, end {np.median(col['end']):.2f} m"
    )
    print(f"  median fraction of the start distance covered     {np.median(1 - col['closest'] / col['start']):.2f}")


if __name__ == "__main__":
    main()
