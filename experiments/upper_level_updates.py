"""Whether the upper level of a trained two-level agent is short of updates or of data:
``python experiments/upper_level_updates.py <run dir> [--updates 5000 10000 15000] [--episodes 10]``.

Loads the run's checkpoint and gives its upper level extra updates on the data it already holds (its replay as
the checkpoint left it, nothing new collected), and before and after each block of updates measures, as
``experiments/subgoal_direction.py`` does, how well its subgoals point at the goal. If the cosines climb toward
1 the level was short of updates; if they stay low, of data.
"""

from __future__ import annotations

import argparse
import itertools

import torch
from subgoal_direction import check_measurable, judged  # its sibling script: experiments/ is on sys.path

from ideas.framework import Framework
from ideas.inspection import inspected_run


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
    trainer, _, args = inspected_run(parser, levels=2)
    top = trainer.agent.levels[1]
    check_measurable(parser, top)
    totals = [0, *args.updates]
    if any(later <= earlier for earlier, later in itertools.pairwise(totals)):
        parser.error(f"--updates {' '.join(map(str, args.updates))}: expected increasing totals above 0")
    if top.replay.buffer.n_episodes == 0:
        parser.error(f"{args.run_dir}'s checkpoint holds no replay (checkpoint.buffer=false): nothing to update on")
    done = 0
    for total in totals:
        extra_updates(top, total - done)
        done = total
        policy, critic, value, spread = judged(trainer, args.episodes).mean(0)
        print(f"{total:6d} extra updates: cos(policy, goal) {policy:.2f}, cos(critic argmax, goal) {critic:.2f}, "
              f"critic's value of the proposal {value:.1f}, value spread over the grid {spread:.1f}", flush=True)


if __name__ == "__main__":
    main()
