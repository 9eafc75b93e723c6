"""How far the lower level of a trained hierarchy gets toward subgoals at given distances:
``python experiments/subgoal_reach.py <run dir> [--distances 0 1 2 3] [--heights 0] [--trials 20]``.

Loads the run's checkpoint, resets the test env from seeds 1000, 1001, … and asks the bottom level,
deterministic, to reach a subgoal ``d`` m from the torso in a random horizontal direction, ``h`` m above
the torso's height for each of ``--heights`` (0: at its height), within its time scale; the subgoal is held in
the box the level above proposes in, as its subgoals are. Prints per distance and height the share of attempts
that end within the env's threshold (what counts as reached), the share that pass within it at some step, and
the mean final and closest distance.
A subgoal level can only learn to propose what the level below reaches, so this separates a lower level that
cannot walk yet from an upper level that proposes badly.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from ideas.framework import Framework
from ideas.runner import trained_run


def attempt(bottom: Framework, upper: Framework, env, seed: int, distance: float, height: float,
            rng: np.random.Generator) -> list[float]:
    """The torso's distance to a subgoal ``distance`` m away horizontally and ``height`` m above the torso, held
    in the box ``upper`` proposes subgoals in, after each of the bottom level's actions."""
    obs, _ = env.reset(seed=seed)
    angle = rng.uniform(0.0, 2.0 * np.pi)
    offset = np.array([distance * np.cos(angle), distance * np.sin(angle), height])
    subgoal = np.clip(obs["achieved_goal"] + offset, upper.space.action_low, upper.space.action_high)
    distances = []
    for _ in range(bottom.space.horizon):
        action = bottom.policy_action(obs["observation"], subgoal.astype(np.float32), deterministic=True)
        obs, *_ = env.step(bottom.space.to_box(action))
        distances.append(float(np.linalg.norm(obs["achieved_goal"] - subgoal)))
    return distances


def main() -> None:
    """Print one line per distance (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a run directory of a hierarchy (with checkpoint.pt)")
    parser.add_argument("--distances", type=float, nargs="+", default=[0.0, 1.0, 2.0, 3.0])
    parser.add_argument("--heights", type=float, nargs="+", default=[0.0], help="subgoal z above the torso, m")
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, _ = trained_run(args.run_dir)
    if len(trainer.agent.levels) < 2:
        parser.error(f"{args.run_dir} holds a flat agent; this measures the lower level of a hierarchy")
    bottom, upper, env = trainer.agent.levels[0], trainer.agent.levels[1], trainer.envs.test
    threshold = float(env.unwrapped.distance_threshold)
    rng = np.random.default_rng(0)
    print(f"{args.run_dir}: lower level, {bottom.space.horizon} actions per subgoal, threshold {threshold} m")
    for distance, height in ((d, h) for d in args.distances for h in args.heights):
        trials = [attempt(bottom, upper, env, 1000 + t, distance, height, rng) for t in range(args.trials)]
        runs = np.array(trials)
        final, closest = runs[:, -1], runs.min(axis=1)
        reached, passed = np.mean(final < threshold), np.mean(closest < threshold)
        print(f"  {distance:4.1f} m, {height:+.2f} m up: reached {reached:.2f}, passed {passed:.2f}, "
              f"final {final.mean():.2f} m, closest {closest.mean():.2f} m")


if __name__ == "__main__":
    main()
