"""The trainer: a worker's envs, the loop over epochs and episodes, evaluation, early stopping, checkpoint state.

It holds the :class:`~ideas.agent.Agent` (one plugin instance per level) and drives it: each training episode
runs through the agent's levels in the training env, is stored, and earns each level its updates; each epoch
ends with deterministic test episodes. Imports run one way: trainer -> agent -> {episode runner, replay, the
plugin}.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from ideas import mpi
from ideas.agent import Agent
from ideas.failures import TrainingDiverged
from ideas.framework import Framework
from ideas.hierarchy import EpisodeRecord, level_spaces
from ideas.hierarchy_settings import HierarchySettings
from ideas.level import Level
from ideas.loop import LoopObserver, LoopState
from ideas.rollouts import RANK_SEED_OFFSET, EnvFactory, TrainingEnvs
from ideas.settings import RunSettings
from ideas.training_state import check_declared

COUNTED = ("subgoals", "stalled", "reached", "tested", "penalties")


class Trainer:
    """Trains ``agent`` in ``envs`` for ``run.n_epochs`` epochs from the position ``loop`` (shared with every
    level, which may read it); ``rng`` is the worker's random stream, checkpointed here."""

    def __init__(self, agent: Agent, envs: TrainingEnvs, run: RunSettings, loop: LoopState,
                 rng: np.random.Generator) -> None:
        self.agent = agent
        self.envs = envs
        self.run = run
        self.loop = loop
        self.rng = rng
        self.world_size = mpi.world_size()
        self.stop_requested = False

    # ----------------------------------------------------------------- the loop
    def learn(self, observer: LoopObserver | None = None) -> list[dict[str, float]]:
        """Train until ``run.n_epochs`` epochs (or early stopping); returns the per-epoch metrics.

        Continues from :attr:`loop` (as :meth:`load_training_state` left it, if a checkpoint was loaded) and
        reports every event to ``observer``. A stop requested through :attr:`stop_requested` (checked between
        episodes, on all workers together) calls ``observer.stopping`` and raises :class:`KeyboardInterrupt`.
        """
        observer = observer or LoopObserver()
        loop = self.loop
        mpi.broadcast_tensors(self.agent.synced_tensors())
        episodes_per_epoch = self.run.epoch_steps // self.envs.episode_steps
        observer.started(loop)
        while loop.epoch < self.run.n_epochs and not self._stopped_early():
            start = time.perf_counter()
            while loop.episode_in_epoch < episodes_per_epoch:
                if self._stop_now():
                    loop.epoch_seconds += time.perf_counter() - start
                    observer.stopping(loop)
                    raise KeyboardInterrupt
                self.agent.learn_from(self.collect_episode(), loop)
                loop.episode_in_epoch += 1
                observer.episode_done(loop, self.envs.episode_steps * self.world_size)
            loop.epoch_seconds += time.perf_counter() - start
            metrics = self._finish_epoch(episodes_per_epoch)
            observer.epoch_done(loop, metrics)
        return loop.history

    def collect_episode(self) -> EpisodeRecord:
        """Run one exploring episode through the levels in this worker's training env."""
        record = self.agent.train_episode(self.envs)
        self.loop.env_steps += self.envs.episode_steps * self.world_size
        return record

    def evaluate(self) -> dict[str, float]:
        """Deterministic test episodes on every worker; success is ``info['is_success']`` at the final step.

        Returns the mean success rate and the mean episode return (sum of rewards) over all workers' episodes.
        """
        successes, returns = 0.0, 0.0
        for _ in range(self.run.eval_episodes):
            success, total = self.agent.test_episode(self.envs)
            successes += success
            returns += total
        sums = mpi.allreduce_sum(np.array([successes, returns, self.run.eval_episodes], np.float64))
        return {"test/success_rate": sums[0] / sums[2], "test/mean_return": sums[1] / sums[2]}

    def test_policy(self) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
        """The agent's deterministic per-step policy for one test episode (env observation dict -> env action)."""
        return self.agent.policy()

    @property
    def test_seed(self) -> int:
        """The reset seed of this worker's first test episode."""
        return self.envs.first_test_seed

    # ----------------------------------------------------------------- the end of an epoch
    def _finish_epoch(self, n_episodes: int) -> dict[str, float]:
        """Average the epoch's train metrics, evaluate, check for divergence, reset the epoch counters."""
        loop = self.loop
        loop.epoch += 1
        metrics = loop.train_metrics() | self._subgoal_metrics()
        bad = [k for k, v in metrics.items() if not math.isfinite(v)]
        if bad or not self.agent.parameters_finite():
            what = ", ".join(bad) if bad else "a network parameter"
            raise TrainingDiverged(f"training diverged in epoch {loop.epoch}: {what} is not finite")
        start = time.perf_counter()
        metrics |= self.evaluate()
        metrics["time/eval_seconds"] = time.perf_counter() - start
        metrics["time/env_steps"] = float(loop.env_steps)
        # Training throughput: env steps of all workers per second of rollouts and updates (evaluation excluded).
        metrics["time/steps_per_s"] = n_episodes * self.envs.episode_steps * self.world_size / loop.epoch_seconds
        metrics["time/train_seconds"] = self._train_seconds_before() + loop.epoch_seconds
        metrics["time/epoch"] = float(loop.epoch)
        loop.history.append(metrics)
        loop.streak = loop.streak + 1 if self._reached_goal(metrics) else 0
        loop.start_epoch()
        return metrics

    def _train_seconds_before(self) -> float:
        """Rollout and update seconds of the epochs already finished (0 for a checkpoint that predates the
        metric: its epochs' seconds are summed from their env steps and throughput)."""
        history = self.loop.history
        if not history:
            return 0.0
        if "time/train_seconds" in history[-1]:
            return history[-1]["time/train_seconds"]
        steps = [0.0] + [epoch["time/env_steps"] for epoch in history]
        return sum((b - a) / e["time/steps_per_s"] for a, b, e in zip(steps[:-1], steps[1:], history, strict=True))

    def _subgoal_metrics(self) -> dict[str, float]:
        """Per level above the bottom, over all workers' training episodes of the epoch: the share of subgoals
        reached, the share already reached where they were proposed (the attempt stalls), the share tested, and
        the share of tested subgoals missed (each penalised)."""
        if not self.agent.in_hierarchy:
            return {}
        n_levels = len(self.agent.levels)
        names = [f"level{i}/{what}" for i in range(1, n_levels) for what in COUNTED]
        totals = mpi.allreduce_sum(np.array([self.loop.subgoal_counts.get(n, 0.0) for n in names], np.float64))
        counts = dict(zip(names, totals, strict=True))
        metrics = {}
        for i in range(1, n_levels):
            proposed, tested = counts[f"level{i}/subgoals"], counts[f"level{i}/tested"]
            metrics[f"level{i}/subgoal_success_rate"] = counts[f"level{i}/reached"] / max(proposed, 1.0)
            metrics[f"level{i}/stalled_share"] = counts[f"level{i}/stalled"] / max(proposed, 1.0)
            metrics[f"level{i}/subgoal_test_share"] = tested / max(proposed, 1.0)
            metrics[f"level{i}/tested_missed_rate"] = counts[f"level{i}/penalties"] / max(tested, 1.0)
        return metrics

    def _stopped_early(self) -> bool:
        return self.loop.streak >= self.run.early_stop.patience

    def _stop_now(self) -> bool:
        """Whether any worker was asked to stop (decided together, so all ranks stop at the same episode)."""
        if self.world_size == 1:
            return self.stop_requested
        return bool(mpi.allreduce_max(np.array([float(self.stop_requested)]))[0])

    def _reached_goal(self, metrics: dict[str, float]) -> bool:
        threshold = self.run.early_stop.success_rate
        return threshold is not None and metrics["test/success_rate"] >= threshold

    # ----------------------------------------------------------------- checkpoint state
    def training_state(self, include_buffer: bool) -> dict[str, Any]:
        """The whole state needed to continue training exactly: every level's declared parts and replay,
        the random streams, the loop position."""
        return {
            "levels": self.agent.state(include_buffer),
            "rng": {"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state, **self.envs.state_dict()},
            "loop": self.loop.state_dict(),
        }

    def load_training_state(self, state: dict[str, Any], worker_state: bool = True) -> None:
        """Restore :meth:`training_state`; without ``worker_state`` only the shared parts and the loop
        position (other MPI ranks: their own buffers and random streams start afresh)."""
        self.agent.load_state(state["levels"], worker_state)
        self.loop.load_state_dict(state["loop"])
        if not worker_state:
            return
        rng = state["rng"]
        torch.set_rng_state(rng["torch"])
        self.rng.bit_generator.state = rng["numpy"]
        self.envs.load_state_dict(rng)


def build_trainer(plugin: type[Framework], make_env: EnvFactory, hps: Sequence[Any], run: RunSettings,
                  settings: HierarchySettings) -> Trainer:
    """A worker's trainer: its envs and an agent of one ``plugin`` instance per level, built bottom-up. Seeds
    torch and the worker's random stream first (seed + 1000·rank)."""
    rank = mpi.rank()
    torch.manual_seed(run.seed + RANK_SEED_OFFSET * rank)
    rng = np.random.default_rng(run.seed + RANK_SEED_OFFSET * rank)
    envs = TrainingEnvs(make_env, run.seed, rank)
    loop = LoopState()
    levels: list[Framework] = []
    for space, hp in zip(level_spaces(envs.train, settings), hps, strict=True):
        windows = settings.hindsight_windows if space.index > 0 else 0
        levels.append(plugin(Level(space, rng, windows, loop), hp, run))
        check_declared(levels[-1])
    return Trainer(Agent(levels, settings, rng), envs, run, loop, rng)
