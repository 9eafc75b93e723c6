"""What uniformly random actions do to the AntReach ant: ``python experiments/ant_random_actions.py``.

For each control period (``frame_skip``) and motor gear, plays 500-step episodes of uniform random actions
in [-1, 1] (what an untrained policy explores with) from reset seeds 0-9 and prints the median step at which
the ant first lies on its back (500: never), the fraction of episodes in which it does, and the median
distance the torso ends from its start. A policy that explores on its back collects little to learn walking from.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from ideas.envs.ant_reach import AntReachEnv, torso_up

STEPS = 500


def random_episode(env: AntReachEnv, seed: int, rng: np.random.Generator) -> tuple[int, float]:
    """(first step on its back or STEPS, distance from the start at the end in m) of one random episode."""
    obs, _ = env.reset(seed=seed)
    start, flipped_at = obs["achieved_goal"][:2].copy(), STEPS
    for t in range(STEPS):
        obs, *_ = env.step(rng.uniform(-1.0, 1.0, 8))
        if flipped_at == STEPS and torso_up(obs["observation"]) < 0.0:
            flipped_at = t
    return flipped_at, float(np.linalg.norm(obs["achieved_goal"][:2] - start))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame-skip", type=int, nargs="+", default=[5, 40])
    parser.add_argument("--gear", type=float, nargs="+", default=[150.0, 60.0, 30.0, 16.0])
    parser.add_argument("--episodes", type=int, default=10)
    args = parser.parse_args()
    print("| frame_skip (period) | motor gear | median step on its back | episodes on its back | median displacement |")
    print("|---|---|---|---|---|")
    for frame_skip, gear in itertools.product(args.frame_skip, args.gear):
        env = AntReachEnv(frame_skip=frame_skip, motor_gear=gear)
        rng = np.random.default_rng(0)
        flips, moved = zip(*(random_episode(env, seed, rng) for seed in range(args.episodes)), strict=True)
        flipped = np.mean(np.array(flips) < STEPS)
        print(
            f"| {frame_skip} ({frame_skip * 0.01:.2f} s) | {gear:g} | {np.median(flips):.0f} | {flipped:.1f} "
            f"| {np.median(moved):.2f} m |"
        )


if __name__ == "__main__":
    main()
