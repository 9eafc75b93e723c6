"""Hierarchy cost: training env steps per second of a two-level agent against the flat agent on the same env.

    python benchmarks/hierarchy_speed.py [--env AntReach] [--time-scale 25] [--episodes 2] [--repetitions 3]

The agents run the framework's own training step (an exploring episode through every level, then each
level's owed updates), interleaved in one process, with a warm buffer, one torch thread; the table gives the
medians and the ratios. The two-level agents differ in the upper level's ``updates_per_step`` (per
subgoal, its own transition: the bottom level's rate, then the env's setting) and in its hindsight windows
(none, then the env's setting). A level above the bottom acts once per H env steps, so at the bottom's rate it
trains on about 1/H as many transitions and the ratio stays near 1; AntReach's and AntFourRooms' configs give
the upper level more updates than that and hindsight windows, since it learned too slowly without them
(docs/tuning.md, "Agents of two levels"). Prints a markdown table and writes it to
``benchmarks/results/hierarchy_speed.md``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import time

import torch
from result_tables import publish

from ideas.config import spec_from_overrides
from ideas.runner import trainer_for
from ideas.trainer import Trainer

WARM_EPISODES = 4


def trainer_with_replay(env: str, overrides: list[str]) -> Trainer:
    """The trainer of an agent on ``env`` whose replay already holds a few exploring episodes."""
    trainer = trainer_for(spec_from_overrides([f"env={env}", "precision=fp32", *overrides]))
    for _ in range(WARM_EPISODES):
        trainer.agent.remember(trainer.collect_episode())
    return trainer


def steps_per_second(trainer: Trainer, episodes: int) -> float:
    """Env steps per second of ``episodes`` training episodes, updates included."""
    start = time.perf_counter()
    for _ in range(episodes):
        trainer.agent.learn_from(trainer.collect_episode(), trainer.loop)
    return episodes * trainer.envs.episode_steps / (time.perf_counter() - start)


def two_level_name(trainer: Trainer, time_scale: int) -> str:
    """A table row's name: the time scale, both levels' update rates and the upper level's hindsight windows."""
    bottom, top = (level.hp.updates_per_step for level in trainer.agent.levels)
    windows = trainer.agent.episodes.settings.hindsight_windows
    return (
        f"two levels (time_scales=[{time_scale}]): {bottom} updates per env step, {top} per subgoal, "
        f"{windows} hindsight windows"
    )


def cpu_name() -> str:
    """The CPU model ``lscpu`` reports."""
    out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
    return next((line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")), "?")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="AntReach")
    parser.add_argument("--time-scale", type=int, default=25)
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--repetitions", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    flat = trainer_with_replay(args.env, [])
    levels = ["hierarchy.levels=2", f"hierarchy.time_scales=[{args.time_scale}]"]
    no_windows = "hierarchy.hindsight_windows=0"
    bottom_rate = f"++hierarchy.algorithm.level1.updates_per_step={flat.agent.levels[0].hp.updates_per_step}"
    trainers = {"flat (hierarchy.levels=1)": flat}
    for overrides in ([*levels, no_windows, bottom_rate], [*levels, no_windows], levels):
        trainer = trainer_with_replay(args.env, overrides)
        trainers[two_level_name(trainer, args.time_scale)] = trainer
    rates: dict[str, list[float]] = {name: [] for name in trainers}
    for _ in range(args.repetitions):
        for name, trainer in trainers.items():
            rates[name].append(steps_per_second(trainer, args.episodes))
    medians = {name: statistics.median(values) for name, values in rates.items()}
    reference = medians["flat (hierarchy.levels=1)"]
    lines = [
        f"## Hierarchy cost on {args.env} (`python benchmarks/hierarchy_speed.py --env {args.env}`)",
        "",
        f"Training episodes (rollout through every level, then each level's updates), interleaved, medians of "
        f"{args.repetitions} × {args.episodes} episodes, fp32, one torch thread; {cpu_name()}.",
        "",
        "| agent | env steps/s | ratio to flat |",
        "|---|---|---|",
        *(f"| {name} | {value:.1f} | {value / reference:.2f} |" for name, value in medians.items()),
    ]
    publish("hierarchy_speed", lines)


if __name__ == "__main__":
    main()
