"""Hierarchy cost: training env steps per second of a two-level agent against the flat agent on the same env.

    python benchmarks/hierarchy_speed.py [--env AntReach] [--time-scale 25] [--episodes 2] [--repetitions 5]

Both agents run the framework's own training step (an exploring episode through every level, then each
level's owed updates at the env's ``updates_per_step``), interleaved in one process, with a warm buffer, one
torch thread; the table gives the medians and the ratio. A level above the bottom acts once per H env steps and
trains on about 1/H as many transitions, so the ratio should stay near 1. Prints a markdown table and writes it
to ``benchmarks/results/hierarchy_speed.md``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import time

import torch
from result_tables import publish

from ideas.config import spec_from_overrides
from ideas.framework import Framework
from ideas.runner import build_agent

WARM_EPISODES = 4


def agent_for(env: str, overrides: list[str]) -> Framework:
    """An agent on ``env`` whose replay already holds a few exploring episodes."""
    agent = build_agent(spec_from_overrides([f"env={env}", "precision=fp32", *overrides]))
    for _ in range(WARM_EPISODES):
        agent.remember(agent.collect_episode())
    return agent


def steps_per_second(agent: Framework, episodes: int) -> float:
    """Env steps per second of ``episodes`` training episodes, updates included."""
    start = time.perf_counter()
    for _ in range(episodes):
        agent._learn_from(agent.collect_episode())
    return episodes * agent.envs.episode_steps / (time.perf_counter() - start)


def cpu_name() -> str:
    """The CPU model ``lscpu`` reports."""
    out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    return next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")), "?")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="AntReach")
    parser.add_argument("--time-scale", type=int, default=25)
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    agents = {
        "flat (hierarchy.levels=1)": agent_for(args.env, []),
        f"two levels (hierarchy.levels=2, time_scales=[{args.time_scale}])": agent_for(
            args.env, ["hierarchy.levels=2", f"hierarchy.time_scales=[{args.time_scale}]"]
        ),
    }
    rates: dict[str, list[float]] = {name: [] for name in agents}
    for _ in range(args.repetitions):
        for name, agent in agents.items():
            rates[name].append(steps_per_second(agent, args.episodes))
    medians = {name: statistics.median(values) for name, values in rates.items()}
    flat, levels = medians.values()
    lines = [
        f"## Hierarchy cost on {args.env} (`python benchmarks/hierarchy_speed.py --env {args.env}`)",
        "",
        f"Training episodes (rollout through every level, then each level's updates), interleaved, medians of "
        f"{args.repetitions} × {args.episodes} episodes, fp32, one torch thread; {cpu_name()}.",
        "",
        "| agent | env steps/s |",
        "|---|---|",
        *(f"| {name} | {value:.1f} |" for name, value in medians.items()),
        f"| ratio two levels / flat | {levels / flat:.2f} |",
    ]
    publish("hierarchy_speed", lines)


if __name__ == "__main__":
    main()
