"""Rollout speed: env steps per second of the framework's exploration episodes, policy call included.

    python benchmarks/rollout_speed.py [--env BlockStack] [--episodes 40] [--repetitions 5]

A/B of the grad mode around the per-step policy call (``torch.no_grad`` against ``torch.inference_mode``),
interleaved in one process (medians), with the bare env stepped by random actions as the ceiling. No updates:
this isolates what the policy call costs per env step. Prints a markdown table and writes it to
``benchmarks/results/rollout_speed.md``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch
from result_tables import publish

from ideas.config import spec_from_overrides
from ideas.runner import trainer_for
from ideas.trainer import Trainer


def with_grad_mode(trainer: Trainer, mode: type) -> Callable[[], None]:
    """One exploration episode whose policy calls run under ``mode`` (the framework's ``rollout_grad_mode``)."""

    def episode() -> None:
        trainer.agent.levels[0].rollout_grad_mode = mode
        trainer.collect_episode()

    return episode


def random_episode(trainer: Trainer) -> Callable[[], None]:
    env, rng = trainer.envs.train, np.random.default_rng(0)

    def episode() -> None:
        env.reset()
        for _ in range(trainer.envs.episode_steps):
            env.step(rng.uniform(-1.0, 1.0, env.action_space.shape))

    return episode


def steps_per_second(trainer: Trainer, episode: Callable[[], None], episodes: int) -> float:
    start = time.perf_counter()
    for _ in range(episodes):
        episode()
    return episodes * trainer.envs.episode_steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="BlockStack")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer = trainer_for(spec_from_overrides([f"env={args.env}", "algorithm.random_eps=0.0"]))
    variants = {
        "policy under torch.no_grad": with_grad_mode(trainer, torch.no_grad),
        "policy under torch.inference_mode (the framework's)": with_grad_mode(trainer, torch.inference_mode),
        "random actions, no policy (ceiling)": random_episode(trainer),
    }
    rates: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(args.repetitions):
        for name, episode in variants.items():
            rates[name].append(steps_per_second(trainer, episode, args.episodes))
    lines = [
        f"## Rollout speed on {args.env} (`python benchmarks/rollout_speed.py`)",
        "",
        f"Exploration episodes of the {trainer.agent.levels[0].hp.hidden} policy, one thread, medians of "
        f"{args.repetitions} × {args.episodes} episodes, no updates.",
        "",
        "| variant | env steps/s |",
        "|---|---|",
    ]
    lines += [f"| {name} | {statistics.median(values):.0f} |" for name, values in rates.items()]
    publish("rollout_speed", lines)


if __name__ == "__main__":
    main()
