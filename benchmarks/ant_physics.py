"""The ants' physics step: what it costs and whether it is still the same task.

    python benchmarks/ant_physics.py [--episodes 40] [--walks 20]

For each physics setting (the default, RK4 at 0.01 s × 40; semi-implicit Euler at 0.005 s × 80; and settings
tried and rejected), on the same seeds in this one process: AntReach env steps per second under uniformly
random actions (the simulator's ceiling for training; the settings take turns episode by episode, so a change
in the machine's load falls on all alike), the share of random-action episodes of 500 steps that put the ant
on its back, the scripted trot of tests/envs/test_ant_four_rooms.py through AntFourRooms' doorways (goals
reached within 500 steps, the median first step within reach), and the do-nothing floor (zero actions: goals
reached). Prints a markdown table and writes it to ``benchmarks/results/ant_physics.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch
from result_tables import publish

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from ideas.envs.ant_four_rooms import AntFourRoomsEnv
from ideas.envs.ant_reach import AntReachEnv, torso_up
from ideas.machine import describe
from tests.envs.test_ant_four_rooms import walk_episode

EPISODE = 500
# (label, integrator, timestep, frame_skip): every one a 0.4 s control period.
PHYSICS = (
    ("RK4 0.01 s × 40 (default)", "RK4", 0.01, 40),
    ("Euler 0.005 s × 80", "Euler", 0.005, 80),
    ("RK4 0.02 s × 20", "RK4", 0.02, 20),
    ("Euler 0.01 s × 40", "Euler", 0.01, 40),
)


def random_actions(episodes: int) -> list[tuple[float, int]]:
    """Per setting of ``PHYSICS``: (env steps per second, episodes that ended with the torso's up axis pointing
    down). The settings take turns episode by episode, so a change in the machine's load falls on all alike."""
    envs = [AntReachEnv(integrator=i, timestep=t, frame_skip=f) for _, i, t, f in PHYSICS]
    seconds, flipped = [0.0] * len(envs), [0] * len(envs)
    for seed in range(episodes):
        for k, env in enumerate(envs):
            rng = np.random.default_rng(seed)
            env.reset(seed=seed)
            down = False
            start = time.perf_counter()
            for _ in range(EPISODE):
                obs, *_ = env.step(rng.uniform(-1.0, 1.0, 8))
                down = down or torso_up(obs["observation"]) < 0.0
            seconds[k] += time.perf_counter() - start
            flipped[k] += down
    return [(episodes * EPISODE / s, n) for s, n in zip(seconds, flipped, strict=True)]


def scripted_and_floor(integrator: str, timestep: float, frame_skip: int, walks: int) -> tuple[int, float, int]:
    """(goals the trot reached, median first step within reach, goals zero actions reached in 5 episodes)."""
    env = AntFourRoomsEnv(integrator=integrator, timestep=timestep, frame_skip=frame_skip)
    outcomes = [walk_episode(env, seed, EPISODE) for seed in range(walks)]
    first = [reached for success, reached in outcomes if reached is not None]
    floor = 0
    for seed in range(5):
        env.reset(seed=seed)
        floor += any(env.step(np.zeros(8))[4]["is_success"] for _ in range(EPISODE))
    return int(sum(s for s, _ in outcomes)), statistics.median(first) if first else float("nan"), floor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40, help="random-action episodes per setting")
    parser.add_argument("--walks", type=int, default=20, help="scripted AntFourRooms episodes per setting")
    args = parser.parse_args()
    lines = [
        "## The ants' physics step: its cost and the task (`python benchmarks/ant_physics.py`)",
        "",
        f"Machine: {describe(torch.device('cpu'))}. Random actions: {args.episodes} AntReach episodes of {EPISODE}"
        f" steps; scripted trot: AntFourRooms seeds 0-{args.walks - 1}; do-nothing floor: 5 AntFourRooms episodes.",
        "",
        "| physics | random-action env steps/s | ratio to RK4 0.01 s | flipped | trot reached | trot median first step"
        " | do-nothing reached |",
        "|---|---|---|---|---|---|---|",
    ]
    rows = []
    random_play = random_actions(args.episodes)
    for (label, integrator, timestep, frame_skip), (rate, flipped) in zip(PHYSICS, random_play, strict=True):
        reached, first, floor = scripted_and_floor(integrator, timestep, frame_skip, args.walks)
        rows.append((label, rate, flipped, reached, first, floor))
    reference = rows[0][1]
    for label, rate, flipped, reached, first, floor in rows:
        lines.append(
            f"| {label} | {rate:.0f} | {rate / reference:.2f} | {flipped} of {args.episodes}"
            f" | {reached} of {args.walks} | {first:.0f} | {floor} of 5 |"
        )
    publish("ant_physics", lines)


if __name__ == "__main__":
    main()
