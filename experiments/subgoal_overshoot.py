"""How often the level below ends an attempt further than the subgoal offsets allow:
``python experiments/subgoal_overshoot.py <run dir> [--episodes 4]``.

Loads the run's checkpoint and collects exploring training episodes (the framework's own rollout, noise and
subgoal testing included, nothing stored). For the upper level's attempts and its hindsight windows, prints
the share of subgoals whose reached point lies beyond ``hierarchy.subgoal_offset`` from where the subgoal was
set (per coordinate and in any), and the median factor by which those overshoot. A missed subgoal's hindsight
action is clipped to the offsets (:meth:`ideas.level.LevelSpace.subgoal_action`), so this is the share of
hindsight transitions that name a nearer subgoal than the one reached.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from ideas.her import Episode
from ideas.runner import trained_run


def reach_factors(episodes: list[Episode], offset: np.ndarray) -> np.ndarray:
    """(N, goal_dim) |reached - start| / offset of every subgoal of ``episodes`` (1 = exactly at the offset)."""
    return np.concatenate([np.abs(np.diff(e.achieved_goals, axis=0)) / offset for e in episodes])


def main() -> None:
    """Print one line for the attempts and one for the windows (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a run directory of a hierarchy with subgoal offsets")
    parser.add_argument("--episodes", type=int, default=4)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, _ = trained_run(args.run_dir)
    top = trainer.agent.levels[-1]
    offset = top.space.subgoal_offset
    if top.space.index == 0 or offset is None:
        raise SystemExit(f"error: {args.run_dir} is not a hierarchy with hierarchy.subgoal_offset set")
    records = [trainer.collect_episode() for _ in range(args.episodes)]
    for name, episodes in (("attempts", [e for r in records for e in r.attempts[-1]]),
                           ("windows", [e for r in records for e in r.windows[-1]])):
        if not episodes:
            continue
        factors = reach_factors(episodes, offset)
        worst = factors.max(1)  # the coordinate furthest past its offset, per subgoal
        beyond = worst > 1.0
        median = float(np.median(worst[beyond])) if beyond.any() else 1.0
        print(f"{name}: {len(factors)} subgoals, beyond the offsets {beyond.mean():.3f} "
              f"(per coordinate {np.round((factors > 1.0).mean(0), 3).tolist()}), median factor {median:.2f}")


if __name__ == "__main__":
    main()
