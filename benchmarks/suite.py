"""The performance suite: this project against Stable-Baselines3, side by side on this machine.

    pip install -e '.[bench]'
    python benchmarks/suite.py            # all rows, writes BENCHMARKS.md
    python benchmarks/suite.py --quick    # fewer repetitions and seeds

Rows (each a ratio to SB3 measured in the same run, medians of repetitions): gradient updates per second
for N = 2, 4, 10 critics; wall-clock time to 0.9 test success on FetchReach; env steps per second against
the bare physics ceiling; replay memory per transition; variance_sac's cost over sac. One torch thread.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import torch
from written_sections import written_sections

from ideas.config import spec_from_overrides
from ideas.envs.registry import entry, make_env
from ideas.framework import Framework
from ideas.runner import trainer_for

ROOT = Path(__file__).resolve().parent.parent
HIDDEN = "[256,256,256]"
THRESHOLD = 0.9
EVAL_EPISODES = 10
CHECK_EVERY = 500


def median_rate(fn: Callable[[], None], count: int, repetitions: int) -> float:
    """Median over ``repetitions`` of ``count`` calls of ``fn`` per second (after one warm-up block)."""
    fn_block(fn, max(5, count // 10))
    rates = []
    for _ in range(repetitions):
        start = time.perf_counter()
        fn_block(fn, count)
        rates.append(count / (time.perf_counter() - start))
    return statistics.median(rates)


def fn_block(fn: Callable[[], None], count: int) -> None:
    for _ in range(count):
        fn()


# ---------------------------------------------------------------- row 1 and 5: updates per second
def ideas_level(algorithm: str, n_critics: int, seed: int = 0) -> Framework:
    """A flat agent's level at SB3's sizes (3×256, whatever FetchReach's default width), its replay filled."""
    overrides = [f"algorithm={algorithm}", f"algorithm.n_critics={n_critics}", f"algorithm.hidden={HIDDEN}"]
    spec = spec_from_overrides([*overrides, f"seed={seed}"])
    trainer = trainer_for(spec)
    for _ in range(20):
        trainer.agent.remember(trainer.collect_episode())
    return trainer.agent.levels[0]


def ideas_update_rate(algorithm: str, n_critics: int, count: int, repetitions: int) -> float:
    """Updates per second of this project's plugin, sampling included, exactly as its training loop runs them."""
    agent = ideas_level(algorithm, n_critics)

    def update() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=agent.bf16):
            agent.train(agent.sample_batch())

    return median_rate(update, count, repetitions)


def sb3_model(
    n_critics: int, seed: int, learning_starts: int = 100, env: Any = None, sac: type | None = None, **settings: Any
):
    """SB3 SAC + HerReplayBuffer with the published FetchReach settings (future k=4, 3x256, γ 0.95, lr 1e-3);
    ``settings`` override SAC's other arguments (e.g. ``tau``, ``ent_coef``), ``env`` the plain FetchReach-v4,
    ``sac`` SB3's SAC class (default) or one with its API, such as SBX's."""
    from stable_baselines3 import SAC, HerReplayBuffer

    entry("FetchReach").register()
    env = env if env is not None else gym.make("FetchReach-v4")
    return (sac or SAC)(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        policy_kwargs={"net_arch": [256, 256, 256], "n_critics": n_critics},
        learning_rate=1e-3,
        gamma=0.95,
        batch_size=256,
        buffer_size=1_000_000,
        learning_starts=learning_starts,
        seed=seed,
        device="cpu",
        verbose=0,
        **settings,
    )


def sb3_update_rate(n_critics: int, count: int, repetitions: int) -> float:
    """Updates per second of SB3's ``SAC.train`` (HER sampling included)."""
    model = sb3_model(n_critics, seed=0, learning_starts=10_000)
    model.learn(total_timesteps=1000)
    return median_rate(lambda: model.train(gradient_steps=1, batch_size=256), count, repetitions)


# ---------------------------------------------------------------- row 2: time to 0.9 success
def ideas_time_to_threshold(seed: int, max_steps: int, overrides: tuple[str, ...] = ()) -> tuple[float, int]:
    """Training seconds (evaluation excluded) and env steps until the test success rate reaches 0.9."""
    trainer = trainer_for(spec_from_overrides([f"seed={seed}", f"eval_episodes={EVAL_EPISODES}", *overrides]))
    trained = 0.0
    while trainer.loop.env_steps < max_steps:
        start = time.perf_counter()
        for _ in range(CHECK_EVERY // trainer.envs.episode_steps):
            trainer.agent.learn_from(trainer.collect_episode(), trainer.loop)
        trained += time.perf_counter() - start
        if trainer.evaluate()["test/success_rate"] >= THRESHOLD:
            return trained, trainer.loop.env_steps
    return float("inf"), trainer.loop.env_steps


def sb3_time_to_threshold(seed: int, max_steps: int, model: Any = None) -> tuple[float, int]:
    """The same measurement for SB3 (``model``, default: its published settings with 2 critics): learn in
    blocks of 500 steps, evaluate deterministically between them."""
    model = model if model is not None else sb3_model(2, seed)
    eval_env = gym.make("FetchReach-v4")
    eval_env.reset(seed=seed + 100_000)
    trained, steps = 0.0, 0
    while steps < max_steps:
        start = time.perf_counter()
        model.learn(total_timesteps=CHECK_EVERY, reset_num_timesteps=False)
        trained += time.perf_counter() - start
        steps += CHECK_EVERY
        if sb3_success(model, eval_env) >= THRESHOLD:
            return trained, steps
    return float("inf"), steps


def time_to_threshold_rows(
    seeds: tuple[int, ...],
    ours: Callable[[int], tuple[float, int]],
    theirs: Callable[[int], tuple[float, int]],
) -> list[str]:
    """Per-seed table rows of (seconds, env steps) to 0.9 for both sides, their medians and the ratio."""
    lines, times = [], {"ours": [], "theirs": []}
    for seed in seeds:
        t_ours, s_ours = ours(seed)
        t_theirs, s_theirs = theirs(seed)
        times["ours"].append(t_ours)
        times["theirs"].append(t_theirs)
        lines.append(f"| {seed} | {t_ours:.1f} s | {s_ours} | {t_theirs:.1f} s | {s_theirs} |")
        print(lines[-1], flush=True)
    m_ours, m_theirs = statistics.median(times["ours"]), statistics.median(times["theirs"])
    medians = f"| median | {m_ours:.1f} s | | {m_theirs:.1f} s | |"
    return [*lines, medians, "", f"Ratio ideas / SB3: {m_ours / m_theirs:.2f}×"]


def sb3_success(model, env: gym.Env) -> float:
    """Deterministic test success; observations pass through the model's VecNormalize statistics if it has one."""
    normalizer = model.get_vec_normalize_env()
    successes = 0.0
    for _ in range(EVAL_EPISODES):
        obs, _ = env.reset()
        info: dict = {}
        for _ in range(env.spec.max_episode_steps):
            seen = obs if normalizer is None else normalizer.normalize_obs(obs)
            action, _ = model.predict(seen, deterministic=True)
            obs, _, _, _, info = env.step(action)
        successes += float(info["is_success"])
    return successes / EVAL_EPISODES


# ---------------------------------------------------------------- rows 3 and 4: env speed, buffer memory
def env_rates(name: str, steps: int) -> tuple[float, float]:
    """Env steps per second through the factory (random actions) and the bare physics ceiling: the same
    rollout's time spent inside ``mujoco.mj_step`` (× substeps) alone."""
    spec = spec_from_overrides([f"env={name}"])
    env = make_env(spec.env_name, spec.env_params)
    horizon = entry(name).horizon(spec.env_params)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=0)
    physics = 0.0
    original = mujoco.mj_step

    def timed_mj_step(*args: object, **kwargs: object) -> None:
        nonlocal physics
        start = time.perf_counter()
        original(*args, **kwargs)
        physics += time.perf_counter() - start

    mujoco.mj_step = timed_mj_step
    try:
        start = time.perf_counter()
        for i, action in enumerate(actions):
            env.step(action)
            if (i + 1) % horizon == 0:
                env.reset()
        total = time.perf_counter() - start
    finally:
        mujoco.mj_step = original
    return steps / total, steps / physics


def buffer_bytes_per_transition(name: str) -> float:
    spec = spec_from_overrides([f"env={name}", "algorithm.buffer_size=100000"])
    buffer = trainer_for(spec).agent.levels[0].replay.buffer
    return buffer.nbytes / (buffer.max_episodes * buffer.horizon)


# ---------------------------------------------------------------- the report
def main() -> None:
    parser = argparse.ArgumentParser(description="ideas vs Stable-Baselines3 on this machine")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and seeds")
    parser.add_argument("--out", type=Path, default=ROOT / "BENCHMARKS.md")
    parser.add_argument("--envs", nargs="+", default=["FetchReach"])
    args = parser.parse_args()
    torch.set_num_threads(1)
    reps, count = (3, 60) if args.quick else (5, 150)
    seeds = (1,) if args.quick else (1, 2, 3)
    lines = header()

    lines += ["## 1. Gradient updates per second (batch 256, 3×256, FetchReach sizes; sampling included)", ""]
    lines += ["| critics N | ideas sac | ideas variance_sac | SB3 SAC | sac / SB3 | variance_sac / SB3 |"]
    lines += ["|---|---|---|---|---|---|"]
    overhead = {}
    for n in (2, 4, 10):
        sb3 = sb3_update_rate(n, count, reps)
        sac = ideas_update_rate("sac", n, count, reps)
        vsac = ideas_update_rate("variance_sac", n, count, reps)
        overhead[n] = sac / vsac
        lines.append(f"| {n} | {sac:.1f} | {vsac:.1f} | {sb3:.1f} | {sac / sb3:.2f}× | {vsac / sb3:.2f}× |")
        print(lines[-1], flush=True)

    lines += ["", "## 2. Wall-clock training time to 0.9 test success on FetchReach (evaluation excluded)", ""]
    lines += ["Defaults against defaults: each library's own settings, which differ (see above); the"]
    lines += ["same measurement with SB3 set as close as it allows to this project is `benchmarks/sb3_matched.py`.", ""]
    lines += ["| seed | ideas (defaults) | env steps | SB3 | env steps |", "|---|---|---|---|---|"]
    lines += time_to_threshold_rows(
        seeds, lambda seed: ideas_time_to_threshold(seed, 10_000), lambda seed: sb3_time_to_threshold(seed, 10_000)
    )

    lines += ["", "## 3. Env steps per second (random actions) against the bare physics ceiling", ""]
    lines += ["| env | through the factory | mj_step × substeps | fraction of ceiling |", "|---|---|---|---|"]
    for name in args.envs:
        rate, ceiling = env_rates(name, 2000 if args.quick else 5000)
        lines.append(f"| {name} | {rate:.0f} | {ceiling:.0f} | {rate / ceiling:.2f} |")

    lines += ["", "## 4. Replay buffer memory per stored transition", ""]
    lines += ["| env | bytes per transition |", "|---|---|"]
    for name in args.envs:
        lines.append(f"| {name} | {buffer_bytes_per_transition(name):.0f} |")

    lines += ["", "## 5. variance_sac's cost per update over sac (same N)", ""]
    lines += ["| critics N | time per update, variance_sac / sac |", "|---|---|"]
    lines += [f"| {n} | {ratio:.2f}× |" for n, ratio in overhead.items()]
    lines += written_sections()
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


def header() -> list[str]:
    import stable_baselines3

    cpu = (
        next(
            (
                line.split(":", 1)[1].strip()
                for line in Path("/proc/cpuinfo").read_text().splitlines()
                if "model name" in line
            ),
            platform.machine(),
        )
        if Path("/proc/cpuinfo").exists()
        else platform.machine()
    )
    return [
        "# Benchmarks",
        "",
        "Written by `python benchmarks/suite.py`; every ratio compares numbers measured in that same run.",
        "",
        f"- machine: {cpu}, {os.cpu_count()} cores, {torch.get_num_threads()} torch thread, "
        f"Python {platform.python_version()}",
        f"- torch {torch.__version__}, mujoco {mujoco.__version__}, gymnasium {gym.__version__}, "
        f"stable-baselines3 {stable_baselines3.__version__}, numpy {np.__version__}",
        "",
    ]


if __name__ == "__main__":
    main()
