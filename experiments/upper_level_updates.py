"""Whether the upper level of a trained two-level agent is short of updates or of data:
``python experiments/upper_level_updates.py <run dir> [--updates 5000 10000 15000] [--episodes 10]``.

Loads the run's checkpoint and gives its upper level extra updates on the data it already holds (its replay as
the checkpoint left it, nothing new collected), and before and after each block of updates measures, as
``experiments/subgoal_direction.py`` does, how well its subgoals point at the goal. If the cosines climb toward
1 the level was short of updates; if they stay low, of data.
"""

from __future__ import annotations

import argparse
import importlib.util
import itertools
from pathlib import Path
from types import ModuleType

import numpy as np
import torch

from ideas.framework import Framework
from ideas.runner import inspected_agent


def load_subgoal_direction() -> ModuleType:
    """experiments/subgoal_direction.py as a module (experiments/ is a folder of scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("subgoal_direction", Path(__file__).with_name("subgoal_direction.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def direction(agent: Framework, episodes: int, measure: ModuleType) -> np.ndarray:
    """(cos policy, cos critic argmax, value of the proposal, value spread) averaged over the subgoal proposals
    of ``episodes`` test episodes, as ``measure`` (the subgoal_direction module) judges them."""
    return np.array([row for i in range(episodes) for row in measure.episode(agent, 5000 + i)]).mean(0)


def extra_updates(top: Framework, n: int) -> None:
    """``n`` updates of ``top`` on batches of its replay, in the precision its training used."""
    for _ in range(n):
        with torch.autocast(top.device.type, dtype=torch.bfloat16, enabled=top.bf16):
            top.train(top.sample_batch())


def main() -> None:
    """Print one line per block of updates (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, nargs="+", default=[5000, 10000, 15000], help="cumulative")
    parser.add_argument("--episodes", type=int, default=10)
    agent, _, args = inspected_agent(parser, levels=2)
    measure, top = load_subgoal_direction(), agent.levels[1]
    measure.check_measurable(parser, top)
    totals = [0, *args.updates]
    if any(later <= earlier for earlier, later in itertools.pairwise(totals)):
        parser.error(f"--updates {' '.join(map(str, args.updates))}: expected increasing totals above 0")
    if top.replay.buffer.n_episodes == 0:
        parser.error(f"{args.run_dir}'s checkpoint holds no replay (checkpoint.buffer=false): nothing to update on")
    done = 0
    for total in totals:
        extra_updates(top, total - done)
        done = total
        policy, critic, value, spread = direction(agent, args.episodes, measure)
        print(f"{total:6d} extra updates: cos(policy, goal) {policy:.2f}, cos(critic argmax, goal) {critic:.2f}, "
              f"critic's value of the proposal {value:.1f}, value spread over the grid {spread:.1f}", flush=True)


if __name__ == "__main__":
    main()
