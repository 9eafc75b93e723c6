"""Time to 0.9 on FetchReach with SB3 configured as close as it allows to this project's defaults.

    python benchmarks/sb3_matched.py [--seeds 1 2 3]

The suite's row 2 compares each library's defaults, which differ in τ, the initial α and normalisation, so
it measures settings as much as code. Here both sides run the same hyperparameters: 4 critics, τ = 0.05,
initial α = 0.1 (learned), γ 0.95, lr 1e-3, batch 256, 3×256, HER future k = 4, one update per env step, and
observation normalisation clipped at ±5 (SB3 through ``VecNormalize`` on every dict key, rewards left
alone; this project normalises observation and goal). Left different: SB3 feeds ``achieved_goal`` to its
networks too, and starts updating after 100 steps (this project after its first 50-step episode). Same seeds,
same protocol (10 deterministic test episodes every 500 env steps, evaluation excluded from the time).
Writes ``benchmarks/results/sb3_matched.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import torch

from ideas.envs.registry import entry

sys.path.insert(0, str(Path(__file__).resolve().parent))
from result_tables import publish
from suite import ideas_time_to_threshold, sb3_model, sb3_time_to_threshold, time_to_threshold_rows

N_CRITICS = 4
OURS = (f"algorithm.n_critics={N_CRITICS}", "algorithm.hidden=[256,256,256]")  # SB3's width, not FetchReach's 3×64


def matched_sb3(seed: int):
    """SB3 SAC with this project's τ, initial α, critics and normalisation."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    entry("FetchReach").register()
    env = VecNormalize(DummyVecEnv([lambda: gym.make("FetchReach-v4")]), norm_reward=False, clip_obs=5.0)
    return sb3_model(N_CRITICS, seed, env=env, tau=0.05, ent_coef="auto_0.1")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = [
        "## 2b. Time to 0.9 on FetchReach, SB3 matched to this project's settings (`python benchmarks/sb3_matched.py`)",
        "",
        f"Both: {N_CRITICS} critics, τ 0.05, initial α 0.1 (learned), observation normalisation; the rest as row 2.",
        "",
        "| seed | ideas | env steps | SB3 matched | env steps |",
        "|---|---|---|---|---|",
    ]
    lines += time_to_threshold_rows(
        tuple(args.seeds),
        lambda seed: ideas_time_to_threshold(seed, 10_000, OURS),
        lambda seed: sb3_time_to_threshold(seed, 10_000, matched_sb3(seed)),
    )
    publish("sb3_matched", lines)


if __name__ == "__main__":
    main()
