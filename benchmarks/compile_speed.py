"""Does ``torch.compile`` pay for the framework's SAC update on this CPU?

    python benchmarks/compile_speed.py [--count 100] [--repetitions 5]

For each network size, two agents of the same config (AntReach, flat ``sac``, a replay of two random-policy
episodes) update side by side in this one process, interleaved over the repetitions (medians): one eager, as
the framework runs, and one whose actor, critics and target critics are compiled with ``nn.Module.compile``
(TorchInductor, forward and backward) and whose Adam steps are compiled too. Sampling is included in both, the
compilation itself (the first updates) is not; its seconds are reported beside. Prints a markdown table and
writes it to ``benchmarks/results/compile_speed.md``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch
from result_tables import publish
from update_speed import framework_update

from ideas.config import spec_from_overrides
from ideas.framework import Framework
from ideas.machine import describe
from ideas.runner import trainer_for

SIZES = (("[64,64,64]", 256), ("[128,128,128]", 256), ("[256,256,256]", 512))
PHYSICS = ("env=AntReach", "env.integrator=Euler", "env.timestep=0.005", "env.frame_skip=80")


def filled_agent(hidden: str, batch: int, precision: str) -> Framework:
    """A fresh agent of the size with two random-policy episodes in its replay."""
    spec = spec_from_overrides(
        [*PHYSICS, f"algorithm.hidden={hidden}", f"algorithm.batch_size={batch}", f"precision={precision}"]
    )
    trainer = trainer_for(spec)
    for _ in range(2):
        trainer.agent.remember(trainer.collect_episode())
    return trainer.agent.levels[0]


def compiled(agent: Framework) -> float:
    """Compile the agent's networks and Adam steps in place, then run the first updates; their seconds."""
    for module in agent.modules().values():
        module.compile()
    for optimizer in agent.optimizers().values():
        optimizer.step = torch.compile(optimizer.step)
    start = time.perf_counter()
    for _ in range(3):
        framework_update(agent)()
    return time.perf_counter() - start


def rate(update: Callable[[], None], count: int) -> float:
    """Updates per second over ``count`` updates."""
    start = time.perf_counter()
    for _ in range(count):
        update()
    return count / (time.perf_counter() - start)


def measure(hidden: str, batch: int, precision: str, count: int, repetitions: int) -> tuple[float, float, float]:
    """Eager and compiled updates/s (medians) and the compilation's seconds."""
    eager, fast = filled_agent(hidden, batch, precision), filled_agent(hidden, batch, precision)
    compile_seconds = compiled(fast)
    updates = {"eager": framework_update(eager), "compiled": framework_update(fast)}
    rates: dict[str, list[float]] = {name: [] for name in updates}
    for update in updates.values():
        rate(update, max(5, count // 10))  # warm-up
    for _ in range(repetitions):
        for name, update in updates.items():
            rates[name].append(rate(update, count))
    return statistics.median(rates["eager"]), statistics.median(rates["compiled"]), compile_seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--repetitions", type=int, default=5)
    parser.add_argument("--precisions", nargs="+", default=["fp32", "bf16"], choices=["fp32", "bf16"])
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = [
        "## torch.compile and the SAC update (`python benchmarks/compile_speed.py`)",
        "",
        f"Machine: {describe(torch.device('cpu'))}. AntReach, flat `sac`, 2 critics; eager and compiled agents "
        f"interleaved in one process, medians of {args.repetitions} × {args.count} updates, sampling included. "
        "Compiling: the seconds of the compiled agent's first three updates (0 where this process had compiled "
        "the same graphs before).",
        "",
        "| hidden | batch | precision | eager updates/s | compiled updates/s | compiled / eager | compiling (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for precision in args.precisions:
        for hidden, batch in SIZES:
            eager, fast, seconds = measure(hidden, batch, precision, args.count, args.repetitions)
            lines.append(
                f"| {hidden} | {batch} | {precision} | {eager:.1f} | {fast:.1f} | {fast / eager:.2f}× | {seconds:.0f} |"
            )
            print(lines[-1], flush=True)
    publish("compile_speed", lines)


if __name__ == "__main__":
    main()
