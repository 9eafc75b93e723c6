"""For scripts that inspect a trained agent (``experiments/plot_subgoals.py``, ``subgoal_direction.py``, ...):
the run directory argument, and the run's agent loaded in its trained state."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from ideas.checkpoint import FILENAME, TrainingCheckpoint
from ideas.hyperparameters import ConfigError
from ideas.runner import trained_run
from ideas.trainer import Trainer


def inspected_run(
    parser: argparse.ArgumentParser, levels: int
) -> tuple[Trainer, TrainingCheckpoint, argparse.Namespace]:
    """For a script that inspects a trained agent of ``levels`` levels: adds the ``run_dir`` argument to
    ``parser``, parses the command line and loads the run's trainer, its agent in its trained state (its torch RNG state
    restored, so the script's results repeat), on one torch thread. A directory without a readable checkpoint,
    or a run with another number of levels, is a one-line parser error (exit 2)."""
    parser.add_argument("run_dir", type=Path, help=f"a run directory of an agent of {levels} levels (checkpoint.pt)")
    args = parser.parse_args()
    if not (args.run_dir / FILENAME).is_file():
        parser.error(f"no {FILENAME} in {args.run_dir}; pass the directory of a run that wrote one")
    try:
        trainer, state = trained_run(args.run_dir)
    except ConfigError as error:
        parser.error(str(error).removeprefix("resume: "))
    torch.set_num_threads(1)
    if len(trainer.agent.levels) != levels:
        parser.error(f"{args.run_dir} holds an agent of {len(trainer.agent.levels)} level(s); this needs {levels}")
    return trainer, state, args
