"""The framework base class: one level of an agent, and, at the top level, the agent's environment loop.

An algorithm plugin subclasses :class:`Framework` and defines only what makes it that algorithm: its
``Hyperparameters`` (a dataclass extending :class:`ActorCriticHyperparameters`, which also says how its values
widen the reward's range), the ``Networks`` it needs (:class:`~ideas.actor_critic.ActorCriticNetworks`), any
``Estimators`` of its own (running state with ``state_dict``), and :meth:`Framework.train`, one update; a
plugin of another family may also define :meth:`Framework.act`. The framework builds the declared networks and
optimisers, holds, checkpoints and synchronises them, and a plugin that redefines anything else it owns is
refused when its class is defined. The same plugin class learns every level of an agent (``hierarchy.levels``):
each instance is one level, with its own HER replay and normalisers; the top level owns the envs and runs the
loop. Everything else happens in the parts the framework composes, so a plugin never touches it:
``ideas/replay.py`` (HER buffer, normalisers, subgoal penalties), ``ideas/hierarchy.py`` (episodes through the
levels), ``ideas/rollouts.py`` (the envs), ``ideas/training_state.py`` (checkpoint state) and MPI (gradients
averaged in :meth:`Framework.optimize`, values reduced by :meth:`Framework.min_over_workers` and
:meth:`Framework.max_over_workers`).
"""

from __future__ import annotations

import abc
import math
import time
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from ideas import actor_critic, mpi
from ideas.actor_critic import ActorCriticNetworks
from ideas.algorithms.declarations import ActorCriticHyperparameters, FrameworkHyperparameters
from ideas.failures import TrainingDiverged
from ideas.hierarchy import EpisodeRecord, EpisodeRunner
from ideas.level import Level
from ideas.loop import LoopObserver, LoopState
from ideas.machine import cpu_has_native_bf16
from ideas.replay import Batch, LevelReplay
from ideas.settings import RunSettings
from ideas.training_state import declared_parts, level_state, load_level_state, parameter_digest

__all__ = ["ActorCriticHyperparameters", "Batch", "Framework", "FrameworkHyperparameters", "TrainingDiverged"]

# What a plugin class may define among the names the framework's class has: everything else is the framework's.
PLUGIN_DEFINES = frozenset({"Hyperparameters", "Networks", "Estimators", "train", "act"})
SPARSE_REWARD_BOUNDS = (-1.0, 0.0)  # every goal env here: -1 while the goal is missed, 0 once it is reached


def uses_bf16(precision: str, device: torch.device) -> bool:
    """Whether updates run under bf16 autocast: asked for, or ``auto`` on a GPU or a CPU with native bf16."""
    if precision != "auto":
        return precision == "bf16"
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return cpu_has_native_bf16()


class Framework(abc.ABC):
    """Base class of every algorithm plugin: one level of an agent.

    A plugin declares ``Hyperparameters``, ``Networks`` and ``Estimators`` and implements :meth:`train`
    (and, for a policy that is not ``actor(inputs, deterministic)[0]``, :meth:`act`); it defines nothing
    else of this class (:data:`PLUGIN_DEFINES`) and no ``__init__``. The framework puts each declared network,
    optimiser and estimator on the instance under its name (``self.actor``, ``self.critics``,
    ``self.target_critics``, ``self.critic_optimizer``, ...; see :class:`~ideas.actor_critic.ActorCriticNetworks`).

    Attributes a plugin uses: ``hp``, ``run``, ``device``, ``input_dim`` (observation + goal), ``act_dim`` (the
    env's action at the bottom level, a subgoal above it), ``space`` (:class:`~ideas.level.LevelSpace`), ``loop``
    (:class:`~ideas.loop.LoopState`) and ``rank``.
    """

    Hyperparameters: ClassVar[type] = ActorCriticHyperparameters
    Networks: ClassVar[ActorCriticNetworks] = ActorCriticNetworks()
    # name -> factory(hp) of state with state_dict / load_state_dict (a running estimate), put on the instance
    Estimators: ClassVar[dict[str, Callable[[Any], Any]]] = {}
    # Grad mode of the per-step policy call in the rollouts (A/B: benchmarks/rollout_speed.py).
    rollout_grad_mode: ClassVar[type] = torch.inference_mode

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Refuse a plugin class that redefines what the framework owns (a method or attribute of this class
        other than :data:`PLUGIN_DEFINES`), so that nothing is overwritten by accident."""
        super().__init_subclass__(**kwargs)
        owned = {name for name in vars(Framework) if not name.startswith("__")} | {"__init__"}
        clashes = sorted((owned - PLUGIN_DEFINES) & set(vars(cls)))
        if clashes:
            raise TypeError(
                f"{cls.__name__} redefines {', '.join(clashes)}, which the framework owns: a plugin defines only "
                f"{', '.join(sorted(PLUGIN_DEFINES))} (docs/adding_an_algorithm.md)"
            )

    def __init__(self, level: Level, hp: ActorCriticHyperparameters, run: RunSettings) -> None:
        self.hp = hp
        self.run = run
        self.space = level.space
        self.device = torch.device(run.device)
        self.bf16 = uses_bf16(run.precision, self.device)
        self.rank = mpi.rank()
        self.world_size = mpi.world_size()
        self.rng = level.rng
        self.obs_dim, self.goal_dim, self.act_dim = self.space.obs_dim, self.space.goal_dim, self.space.act_dim
        self.input_dim = self.obs_dim + self.goal_dim
        windows = level.hierarchy.hindsight_windows if self.space.index > 0 else 0
        self.replay = LevelReplay(self.space, hp, level.rng, self.device, windows)
        # The levels bottom-up (this one last); only the top level runs episodes and the loop.
        self.levels: list[Framework] = [*(level.below.levels if level.below else []), self]
        self.envs = level.envs
        self.episodes = EpisodeRunner(self.levels, level.envs, level.hierarchy, level.rng) if level.envs else None
        # One loop position for all levels, so a plugin reads the epoch (self.loop.epoch) at any level.
        self.loop = level.below.loop if level.below else LoopState()
        self.stop_requested = False
        networks = actor_critic.build(self.Networks, self.input_dim, self.act_dim, hp, self.device)
        self._networks, self._optimizers = networks.modules, networks.optimizers
        self._estimators = {name: make(hp) for name, make in self.Estimators.items()}
        for name, part in (self._networks | self._optimizers | self._estimators).items():
            setattr(self, name, part)

    # ----------------------------------------------------------------- plugin interface
    @abc.abstractmethod
    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One update on ``batch``; returns scalar tensors to average over the epoch and log as ``train/<key>``."""

    def act(self, inputs: torch.Tensor, deterministic: bool) -> torch.Tensor:
        """Actions (B, act_dim) in [-1, 1] for normalised inputs (B, input_dim): the actor's (a sample, or its
        deterministic action)."""
        return self.actor(inputs, deterministic)[0]

    # ----------------------------------------------------------------- what the framework holds
    def modules(self) -> dict[str, nn.Module]:
        """Every declared network (target networks and temperature included), by name: checkpointed, broadcast
        from rank 0 at the start and compared across workers at the end."""
        return dict(self._networks)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Every optimiser of the declared networks, by name (checkpointed)."""
        return dict(self._optimizers)

    def estimators(self) -> dict[str, Any]:
        """The plugin's declared ``Estimators``, built, by name (checkpointed)."""
        return dict(self._estimators)

    def policy_state(self) -> dict[str, torch.Tensor]:
        """The actor's weights, what a deployed policy needs besides the normalisers the framework adds."""
        return {f"actor.{k}": v for k, v in self.actor.state_dict().items()}

    # ----------------------------------------------------------------- services for plugins
    def reward_bounds(self) -> tuple[float, float]:
        """The range [r_min, r_max] of one step's reward in the plugin's TD target: the env's sparse reward,
        widened as the plugin's hyperparameters declare (``Hyperparameters.reward_bounds``)."""
        return self.hp.reward_bounds(*SPARSE_REWARD_BOUNDS)

    def return_range(self) -> tuple[float, float]:
        """The range of the level's values: [r_min/(1-γ), r_max/(1-γ)] for a flat agent; in a hierarchy
        HAC's bound over the level's horizon H, [H·r_min, H·r_max] (with the sparse reward [-H, 0], which
        also holds the subgoal-test penalty -H)."""
        low, high = self.reward_bounds()
        if self.space.in_hierarchy:
            return low * self.space.horizon, high * self.space.horizon
        return low / (1.0 - self.hp.gamma), high / (1.0 - self.hp.gamma)

    def clip_to_return_range(self, target: torch.Tensor) -> torch.Tensor:
        """A TD target (B,) clipped to :meth:`return_range` if ``clip_target`` or in a hierarchy, else unchanged.

        No discounted sum of rewards in [r_min, r_max] leaves that range, so a critic that bootstraps from
        values outside it over- or underestimates without bound; the clip stops that feedback. A soft value's
        entropy term can leave the range by α·|log π|/(1-γ); the clip gives that up.
        """
        if not (self.hp.clip_target or self.space.in_hierarchy):
            return target
        low, high = self.return_range()
        return target.clamp(low, high)

    def optimize(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        """Backpropagate ``loss``, average the gradients over all workers, and take one optimiser step."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.world_size > 1:
            mpi.average_gradients(p for group in optimizer.param_groups for p in group["params"])
        optimizer.step()

    def min_over_workers(self, value: float) -> float:
        """The smallest of every MPI worker's ``value`` (``value`` itself with one worker)."""
        return float(mpi.allreduce_min(np.array([value]))[0])

    def max_over_workers(self, value: float) -> float:
        """The largest of every MPI worker's ``value`` (``value`` itself with one worker)."""
        return float(mpi.allreduce_max(np.array([value]))[0])

    # ----------------------------------------------------------------- acting
    def policy_action(self, observation: np.ndarray, goal: np.ndarray, deterministic: bool) -> np.ndarray:
        """The level's action in [-1, 1] for one env observation vector and (sub)goal."""
        inputs = self.replay.inputs(observation, goal)
        with self.rollout_grad_mode():
            action = self.act(torch.from_numpy(inputs).to(self.device).unsqueeze(0), deterministic)
        return action.squeeze(0).cpu().numpy()

    def exploration_action(self, observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """A rollout action: uniform in [-1, 1] with probability ``hp.random_eps``, else the policy's sample."""
        if self.hp.random_eps > 0.0 and self.rng.random() < self.hp.random_eps:
            return self.rng.uniform(-1.0, 1.0, self.act_dim).astype(np.float32)
        return self.policy_action(observation, goal, deterministic=False)

    def test_policy(self) -> Callable[[dict[str, np.ndarray]], np.ndarray]:
        """A deterministic per-step policy for one test episode (env observation dict -> env action), as the
        test episodes act; in a hierarchy it keeps each level's current subgoal (its ``subgoals``)."""
        return self.episodes.policy()

    # ----------------------------------------------------------------- the loop (top level)
    def learn(self, observer: LoopObserver | None = None) -> list[dict[str, float]]:
        """Train until ``run.n_epochs`` epochs (or early stopping); returns the per-epoch metrics.

        Continues from :attr:`loop` (as :meth:`load_training_state` left it, if a checkpoint was loaded) and
        reports every event to ``observer``. A stop requested through :attr:`stop_requested` (checked between
        episodes, on all workers together) calls ``observer.stopping`` and raises :class:`KeyboardInterrupt`.
        """
        observer = observer or LoopObserver()
        loop = self.loop
        mpi.broadcast_tensors(self.synced_tensors())
        episodes_per_epoch = self.run.epoch_steps // self.envs.episode_steps
        observer.started(loop)
        while loop.epoch < self.run.n_epochs and not self._stopped_early():
            start = time.perf_counter()
            while loop.episode_in_epoch < episodes_per_epoch:
                if self._stop_now():
                    loop.epoch_seconds += time.perf_counter() - start
                    observer.stopping(loop)
                    raise KeyboardInterrupt
                self._learn_from(self.collect_episode())
                loop.episode_in_epoch += 1
                observer.episode_done(loop, self.envs.episode_steps * self.world_size)
            loop.epoch_seconds += time.perf_counter() - start
            metrics = self._finish_epoch(episodes_per_epoch)
            observer.epoch_done(loop, metrics)
        return loop.history

    def collect_episode(self) -> EpisodeRecord:
        """Run one exploring episode through the levels in this worker's training env."""
        record = self.episodes.train_episode()
        self.loop.env_steps += self.envs.episode_steps * self.world_size
        return record

    def _learn_from(self, record: EpisodeRecord) -> None:
        """Store every level's attempts, then give each level the updates its new transitions are owed."""
        self.remember(record)
        for level, attempts in zip(self.levels, record.attempts, strict=True):
            transitions = len(attempts) * level.space.horizon
            for _ in range(self.loop.owed_updates(level.space.index, level.hp.updates_per_step * transitions)):
                self._update(level)

    def remember(self, record: EpisodeRecord) -> None:
        """Store every level's attempts and hindsight windows of an episode in its replay, and count its subgoals
        for the epoch."""
        for level, attempts, windows in zip(self.levels, record.attempts, record.windows, strict=True):
            for attempt in attempts:
                level.replay.store(attempt)
            level.replay.store_windows(windows)
        for name, count in record.subgoal_counts.items():
            self.loop.subgoal_counts[name] = self.loop.subgoal_counts.get(name, 0.0) + count

    def _update(self, level: Framework) -> None:
        """One update of ``level`` on a fresh batch; its metrics are summed into the epoch's."""
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            metrics = level.train(level.sample_batch())
        self.loop.add_update(self._metric_prefix(level), metrics)

    def sample_batch(self) -> Batch:
        """A relabelled, normalised batch of ``hp.batch_size`` transitions of this level as tensors."""
        return self.replay.sample(self.hp.batch_size)

    def _metric_prefix(self, level: Framework) -> str:
        return f"{level.space.name}/" if self.space.in_hierarchy else "train/"

    def _finish_epoch(self, n_episodes: int) -> dict[str, float]:
        """Average the epoch's train metrics, evaluate, check for divergence, reset the epoch counters."""
        loop = self.loop
        loop.epoch += 1
        metrics = loop.train_metrics() | self._subgoal_metrics()
        bad = [k for k, v in metrics.items() if not math.isfinite(v)]
        if bad or not self._parameters_finite():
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
        reached, the share tested, and the share of tested subgoals missed (each penalised)."""
        if not self.space.in_hierarchy:
            return {}
        names = [f"level{i}/{what}" for i in range(1, len(self.levels)) for what in COUNTED]
        totals = mpi.allreduce_sum(np.array([self.loop.subgoal_counts.get(n, 0.0) for n in names], np.float64))
        counts = dict(zip(names, totals, strict=True))
        metrics = {}
        for i in range(1, len(self.levels)):
            proposed, tested = counts[f"level{i}/subgoals"], counts[f"level{i}/tested"]
            metrics[f"level{i}/subgoal_success_rate"] = counts[f"level{i}/reached"] / max(proposed, 1.0)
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

    def _parameters_finite(self) -> bool:
        return all(bool(torch.isfinite(t).all()) for t in self.synced_tensors() if t.is_floating_point())

    def _reached_goal(self, metrics: dict[str, float]) -> bool:
        threshold = self.run.early_stop.success_rate
        return threshold is not None and metrics["test/success_rate"] >= threshold

    def evaluate(self) -> dict[str, float]:
        """Deterministic test episodes on every worker; success is ``info['is_success']`` at the final step.

        Returns the mean success rate and the mean episode return (sum of rewards) over all workers' episodes.
        """
        successes, returns = 0.0, 0.0
        for _ in range(self.run.eval_episodes):
            success, total = self.episodes.test_episode()
            successes += success
            returns += total
        sums = mpi.allreduce_sum(np.array([successes, returns, self.run.eval_episodes], np.float64))
        return {"test/success_rate": sums[0] / sums[2], "test/mean_return": sums[1] / sums[2]}

    @property
    def test_seed(self) -> int:
        """The reset seed of this worker's first test episode."""
        return self.envs.first_test_seed

    def deployment_state(self) -> dict[str, Any]:
        """What a deployed policy needs: each level's :meth:`policy_state` and normalisers (bottom-up); for a
        flat agent the one level's ``policy`` and ``normalizers``."""
        states = [{"policy": lvl.policy_state(), "normalizers": lvl.replay.normalizer_state()} for lvl in self.levels]
        return states[0] if len(states) == 1 else {"levels": states}

    # ----------------------------------------------------------------- checkpoint state
    def synced_tensors(self) -> Iterable[torch.Tensor]:
        """Every declared module's parameters and buffers, of every level (broadcast, digested, checked)."""
        for level in self.levels:
            for module in level.modules().values():
                yield from module.parameters()
                yield from module.buffers()

    def training_state(self, include_buffer: bool) -> dict[str, Any]:
        """The whole state needed to continue training exactly: every level's declared parts and replay,
        the random streams, the loop position."""
        return {
            "levels": [level_state(level, include_buffer) for level in self.levels],
            "rng": {"torch": torch.get_rng_state(), "numpy": self.rng.bit_generator.state, **self.envs.state_dict()},
            "loop": self.loop.state_dict(),
        }

    def load_training_state(self, state: dict[str, Any], worker_state: bool = True) -> None:
        """Restore :meth:`training_state`; without ``worker_state`` only the shared parts and the loop
        position (other MPI ranks: their own buffers and random streams start afresh)."""
        if len(state["levels"]) != len(self.levels):
            raise ValueError(f"the checkpoint has {len(state['levels'])} level(s), this agent {len(self.levels)}")
        for level, saved in zip(self.levels, state["levels"], strict=True):
            load_level_state(level, saved, worker_state)
        self.loop.load_state_dict(state["loop"])
        if not worker_state:
            return
        rng = state["rng"]
        torch.set_rng_state(rng["torch"])
        self.rng.bit_generator.state = rng["numpy"]
        self.envs.load_state_dict(rng)

    def parameter_digest(self) -> str:
        """SHA-256 of every trained tensor's bytes: equal on all workers when they are in sync."""
        return parameter_digest(self.synced_tensors())

    def declared_parts(self) -> dict[str, Any]:
        """This level's declared state: modules, optimisers and estimators, by name."""
        return declared_parts(self)


COUNTED = ("subgoals", "reached", "tested", "penalties")
