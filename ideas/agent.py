"""The agent: one plugin instance per level, acting through them, storing their episodes and updating each.

A flat agent has one level; an agent of several levels (``hierarchy.levels``) has one plugin instance per
level, bottom-up, and runs its episodes through them (``ideas/hierarchy.py``). A level is never the agent: each
level is a :class:`~ideas.framework.Framework` with its own replay, networks and space; the agent holds the
list, and the trainer (``ideas/trainer.py``) holds the agent, the envs and the loop.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import torch

from ideas.framework import Framework
from ideas.hierarchy import EpisodeRecord, EpisodeRunner
from ideas.hierarchy_settings import HierarchySettings
from ideas.loop import LoopState
from ideas.rollouts import TrainingEnvs
from ideas.training_state import level_state, load_level_state, parameter_digest


class Agent:
    """The levels of an agent (bottom-up), with what acts through them, stores into them and updates them."""

    def __init__(self, levels: Sequence[Framework], settings: HierarchySettings, rng: np.random.Generator) -> None:
        self.levels = list(levels)
        self.episodes = EpisodeRunner(self.levels, settings, rng)

    @property
    def in_hierarchy(self) -> bool:
        """Whether the agent has more than one level."""
        return len(self.levels) > 1

    # ----------------------------------------------------------------- acting
    def train_episode(self, envs: TrainingEnvs) -> EpisodeRecord:
        """One exploring episode through the levels in the training env of ``envs``."""
        return self.episodes.train_episode(envs)

    def test_episode(self, envs: TrainingEnvs) -> tuple[float, float]:
        """One deterministic episode in the test env of ``envs``: (success at its final step, sum of rewards)."""
        return self.episodes.test_episode(envs)

    def policy(self, deterministic: bool = True) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
        """A per-step policy for one episode (env observation dict -> env action), deterministic as the test
        episodes act unless asked otherwise; in a hierarchy it keeps each level's current subgoal (its
        ``subgoals``)."""
        return self.episodes.policy(deterministic)

    # ----------------------------------------------------------------- storing and updating
    def remember(self, record: EpisodeRecord) -> None:
        """Store every level's attempts and hindsight windows of an episode in its replay."""
        for level, attempts, windows in zip(self.levels, record.attempts, record.windows, strict=True):
            for attempt in attempts:
                level.replay.store(attempt)
            level.replay.store_windows(windows)

    def learn_from(self, record: EpisodeRecord, loop: LoopState) -> None:
        """Store an episode, count its subgoals into ``loop``, then give each level the updates its new
        transitions are owed (``updates_per_step`` per transition, the fractions carried in ``loop``)."""
        self.remember(record)
        loop.add_subgoal_counts(record.subgoal_counts)
        for level, attempts in zip(self.levels, record.attempts, strict=True):
            transitions = len(attempts) * level.space.horizon
            for _ in range(loop.owed_updates(level.space.index, level.hp.updates_per_step * transitions)):
                self.update(level, loop)

    def update(self, level: Framework, loop: LoopState) -> None:
        """One update of ``level`` on a fresh batch (under bf16 autocast where the level runs in bf16); its
        metrics are summed into the epoch's in ``loop``."""
        with torch.autocast(level.device.type, dtype=torch.bfloat16, enabled=level.bf16):
            metrics = level.train(level.sample_batch())
        loop.add_update(self.metric_prefix(level), metrics)

    def metric_prefix(self, level: Framework) -> str:
        """``train/`` for a flat agent's metrics, ``level<i>/`` for each level's in a hierarchy."""
        return f"{level.space.name}/" if self.in_hierarchy else "train/"

    # ----------------------------------------------------------------- state
    def synced_tensors(self) -> Iterable[torch.Tensor]:
        """Every level's declared parameters and buffers, bottom-up (broadcast, digested, checked)."""
        for level in self.levels:
            yield from level.synced_tensors()

    def parameters_finite(self) -> bool:
        """Whether every floating-point parameter and buffer of every level is finite."""
        return all(bool(torch.isfinite(t).all()) for t in self.synced_tensors() if t.is_floating_point())

    def parameter_digest(self) -> str:
        """SHA-256 of every trained tensor's bytes: equal on all workers when they are in sync."""
        return parameter_digest(self.synced_tensors())

    def deployment_state(self) -> dict[str, Any]:
        """What a deployed policy needs: each level's policy weights and normalisers (bottom-up); for a flat
        agent the one level's ``policy`` and ``normalizers``."""
        states = [{"policy": lvl.policy_state(), "normalizers": lvl.replay.normalizer_state()} for lvl in self.levels]
        return states[0] if len(states) == 1 else {"levels": states}

    def state(self, include_buffer: bool) -> list[dict[str, Any]]:
        """Every level's declared parts and replay (with its HER buffer if ``include_buffer``), bottom-up."""
        return [level_state(level, include_buffer) for level in self.levels]

    def load_state(self, states: list[dict[str, Any]], worker_state: bool) -> None:
        """Restore :meth:`state`; without ``worker_state`` the replays keep their own buffers and penalties.

        Raises:
            ValueError: the state has another number of levels.
        """
        if len(states) != len(self.levels):
            raise ValueError(f"the checkpoint has {len(states)} level(s), this agent {len(self.levels)}")
        for level, saved in zip(self.levels, states, strict=True):
            load_level_state(level, saved, worker_state)
