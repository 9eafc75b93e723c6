"""What uniformly random actions do to the AntReach ant: ``python experiments/ant_random_actions.py``.

For each control period (``frame_skip``) and motor gear, plays 500-step episodes of uniform random actions
in [-1, 1] (what an untrained policy explores with) from reset seeds 0, 1, … and prints the median step at
which the ant first lies on its back (500: never), the episodes in which it does, and the median distance the
torso ends from its start. A policy that explores on its back collects little to learn walking from.
``--ant-v5`` adds the same row for gymnasium's Ant-v5 (its own model, 0.05 s, gear 150), played to 500 steps
without its early termination.
"""

from __future__ import annotations

import argparse
import itertools

import gymnasium as gym
import numpy as np

from ideas.envs.ant_reach import AntReachEnv, torso_up

STEPS = 500


def random_episode(env: gym.Env, seed: int, rng: np.random.Generator) -> tuple[int, float]:
    """(first step on its back or STEPS, distance from the start at the end in m) of one random episode of an
    ant whose qpos starts with the torso's xyz and quaternion (AntReach and Ant-v5 alike)."""
    env.reset(seed=seed)
    qpos = env.unwrapped.data.qpos
    start, flipped_at = qpos[:2].copy(), STEPS
    for t in range(STEPS):
        env.step(rng.uniform(-1.0, 1.0, 8))
        if flipped_at == STEPS and torso_up(qpos) < 0.0:
            flipped_at = t
    return flipped_at, float(np.linalg.norm(qpos[:2] - start))


def row(label: str, gear: float, env: gym.Env, episodes: int) -> str:
    """One table row: ``episodes`` random episodes of ``env`` from reset seeds 0, 1, …"""
    rng = np.random.default_rng(0)
    flips, moved = zip(*(random_episode(env, seed, rng) for seed in range(episodes)), strict=True)
    flipped = int(np.sum(np.array(flips) < STEPS))
    return (
        f"| {label} | {gear:g} | {np.median(flips):.0f} | {flipped} of {episodes} ({flipped / episodes:.0%}) "
        f"| {np.median(moved):.2f} m |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frame-skip", type=int, nargs="+", default=[5, 40])
    parser.add_argument("--gear", type=float, nargs="+", default=[150.0, 60.0, 30.0, 16.0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--ant-v5", action="store_true", help="add gymnasium's Ant-v5 (0.05 s, gear 150)")
    args = parser.parse_args()
    print("| ant, control period | motor gear | median step on its back | episodes on its back | median displacement |")
    print("|---|---|---|---|---|")
    for frame_skip, gear in itertools.product(args.frame_skip, args.gear):
        label = f"AntReach, {frame_skip * 0.01:.2f} s (frame_skip {frame_skip})"
        print(row(label, gear, AntReachEnv(frame_skip=frame_skip, motor_gear=gear), args.episodes), flush=True)
    if args.ant_v5:
        env = gym.make("Ant-v5", terminate_when_unhealthy=False)
        print(row("Ant-v5, 0.05 s (frame_skip 5)", 150.0, env, args.episodes), flush=True)


if __name__ == "__main__":
    main()
