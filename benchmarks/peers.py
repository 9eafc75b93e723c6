"""Time to 0.9 test success on FetchReach: this project against Stable-Baselines3 and SBX, side by side.

    pip install -e '.[bench]'
    python benchmarks/peers.py [--seeds 1 2 3 4 5]

Each library trains at its own settings for FetchReach: this project its defaults (`algorithm=sac env=FetchReach`:
3×64, batch 256, one update per env step, observation and goal normalisation, bf16 autocast where the CPU has
it); SB3 and SBX (SB3's API on JAX) SAC + ``HerReplayBuffer`` with SB3's published FetchReach settings (future
k = 4, 3×256, γ 0.95, lr 1e-3, batch 256, ``learning_starts=100``, one update per env step). Per seed the three
train one after another in this process on one thread each (torch: one thread; JAX: XLA's CPU client on one
thread, set before JAX is imported). All three are evaluated with 10 deterministic test episodes every 500 env
steps, evaluation excluded from the time, up to 10,000 env steps. SBX's time includes its JIT compilation,
which its user waits for too. Writes ``benchmarks/results/peers_fetch_reach.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from result_tables import publish
from suite import header, ideas_time_to_threshold, sb3_model, sb3_time_to_threshold

MAX_STEPS = 10_000
Measure = Callable[[int], tuple[float, int]]


def sbx_time_to_threshold(seed: int) -> tuple[float, int]:
    """Training seconds and env steps to 0.9 for SBX's SAC at SB3's published settings (two critics)."""
    from sbx import SAC

    return sb3_time_to_threshold(seed, MAX_STEPS, sb3_model(2, seed, sac=SAC))


LIBRARIES: dict[str, Measure] = {
    "ideas": lambda seed: ideas_time_to_threshold(seed, MAX_STEPS),
    "SB3": lambda seed: sb3_time_to_threshold(seed, MAX_STEPS),
    "SBX": sbx_time_to_threshold,
}


def rows(seeds: list[int]) -> list[str]:
    """One row per seed (seconds and env steps of each library), the medians and the ratios to this project."""
    seconds: dict[str, list[float]] = {name: [] for name in LIBRARIES}
    lines = ["| seed | " + " | ".join(f"{name} | env steps" for name in LIBRARIES) + " |"]
    lines.append("|---" * (1 + 2 * len(LIBRARIES)) + "|")
    for seed in seeds:
        cells = []
        for name, measure in LIBRARIES.items():
            time, steps = measure(seed)
            seconds[name].append(time)
            cells.append(f"{time:.1f} s | {steps}")
        lines.append(f"| {seed} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    medians = {name: statistics.median(times) for name, times in seconds.items()}
    lines.append("| median | " + " | ".join(f"{medians[name]:.1f} s |" for name in LIBRARIES) + " |")
    peers = [name for name in LIBRARIES if name != "ideas"]
    ratios = ", ".join(f"ideas / {name} {medians['ideas'] / medians[name]:.2f}×" for name in peers)
    return [*lines, "", f"Ratio of the medians: {ratios} (below 1: this project reaches 0.9 sooner)."]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    args = parser.parse_args()
    torch.set_num_threads(1)
    import jax
    import sbx

    machine = [line for line in header() if line.startswith("- ")]
    lines = [
        "## Time to 0.9 on FetchReach against SB3 and SBX (`python benchmarks/peers.py`)",
        "",
        "Each library at its own FetchReach settings (this project's defaults, 3×64; SB3's published settings,",
        "3×256, for SB3 and SBX); one thread each, one after another per seed, 10 deterministic test episodes",
        "every 500 env steps, evaluation excluded, SBX's JIT compilation included.",
        "",
        *machine,
        f"- sbx {sbx.__version__}, jax {jax.__version__}",
        "",
        *rows(args.seeds),
    ]
    publish("peers_fetch_reach", lines)


if __name__ == "__main__":
    main()
