"""The framework base class: environment loop, HER buffer, normalisation, epochs, evaluation and logging.

An algorithm plugin subclasses :class:`Framework`, builds its networks in ``__init__``, and implements
:meth:`Framework.act` and :meth:`Framework.train`. Everything else (rollouts, relabelling, normalisation,
MPI synchronisation, MLflow) happens here, so a plugin never touches it.
"""

from __future__ import annotations

import abc
import hashlib
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from ideas import mpi
from ideas.her import Episode, HerReplayBuffer
from ideas.hyperparameters import hyper
from ideas.loop import LoopObserver, LoopState
from ideas.normalizer import RunningNormalizer
from ideas.settings import RunSettings

RANK_SEED_OFFSET = 1_000
EVAL_SEED_OFFSET = 100_000
SPARSE_REWARD_BOUNDS = (-1.0, 0.0)  # every goal env here: -1 while the goal is missed, 0 once it is reached


@dataclass(frozen=True)
class FrameworkHyperparameters:
    """Hyperparameters every plugin inherits: discount, network width, replay, relabelling, normalisation,
    exploration and update schedule. An environment's config may set any of these (``ideas/conf/env/*.yaml``), so
    every plugin accepts the settings an environment brings."""

    gamma: float = hyper(0.95, "discount factor γ", low=0.0, high=1.0, low_open=True, high_open=True)
    hidden: tuple[int, ...] = hyper((256, 256, 256), "hidden layer sizes of the networks", low=1)

    batch_size: int = hyper(256, "transitions per gradient step", low=1)
    buffer_size: int = hyper(1_000_000, "replay capacity in transitions (per worker)", low=1)
    her_k: int = hyper(4, "HER 'future' goals per real goal; relabel probability k/(k+1)", low=0)
    her_priority: str = hyper(
        "uniform",
        "episode replay: uniform, or energy (episodes whose achieved goals gained energy, Zhao & Tresp 2018)",
        choices=("uniform", "energy"),
    )
    n_step: int = hyper(1, "reward steps a replayed transition sums before it bootstraps (n-step returns)", low=1)
    updates_per_step: float = hyper(1.0, "gradient steps per env step (per worker)", low=0.0, low_open=True)
    norm_clip: float = hyper(5.0, "normalised observations and goals are clipped to ±norm_clip", low=0.0, low_open=True)
    random_eps: float = hyper(
        0.0, "probability of a uniformly random rollout action instead of the policy's", low=0.0, high=1.0
    )
    clip_target: bool = hyper(
        False, "clip TD targets to the discounted return's range [r_min/(1-γ), r_max/(1-γ)] (baselines' HER)"
    )


class Batch(NamedTuple):
    """A training batch as tensors on the training device.

    Attributes:
        inputs: (B, obs_dim + goal_dim), normalised observation and goal at t.
        actions: (B, act_dim) in [-1, 1].
        rewards: (B,) for the (possibly relabelled) goal: r_t, or Σ_{i<m} γ^i·r_{t+i} with ``n_step`` = n > 1.
        next_inputs: (B, obs_dim + goal_dim) at t + m (m = 1, or min(n, T - t)), same goal.
        discounts: (B,) γ^m, the weight of the bootstrap from ``next_inputs``: γ for one-step returns.
    """

    inputs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_inputs: torch.Tensor
    discounts: torch.Tensor


EnvFactory = Callable[[], gym.Env]


class TrainingDiverged(RuntimeError):
    """A loss or a parameter became NaN or infinite."""


def uses_bf16(precision: str, device: torch.device) -> bool:
    """Whether updates run under bf16 autocast: asked for, or ``auto`` on a GPU or a CPU with native bf16."""
    if precision != "auto":
        return precision == "bf16"
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    native = getattr(torch.cpu, "_is_avx512_bf16_supported", None)
    return bool(native and native())


class Framework(abc.ABC):
    """Base class of every algorithm plugin.

    Subclasses declare ``Hyperparameters`` (a dataclass extending :class:`FrameworkHyperparameters`),
    build their networks in ``__init__`` after calling ``super().__init__``, and implement :meth:`act`,
    :meth:`train` and :meth:`modules`.
    """

    Hyperparameters: ClassVar[type] = FrameworkHyperparameters
    # Grad mode of the per-step policy call in the rollouts (A/B: benchmarks/rollout_speed.py).
    rollout_grad_mode: ClassVar[type] = torch.inference_mode

    def __init__(self, make_env: EnvFactory, hp: FrameworkHyperparameters, run: RunSettings) -> None:
        self.hp = hp
        self.run = run
        self.device = torch.device(run.device)
        self.bf16 = uses_bf16(run.precision, self.device)
        self.rank = mpi.rank()
        self.world_size = mpi.world_size()
        # Every worker draws its own exploration noise; the weights are broadcast from rank 0 in learn().
        torch.manual_seed(run.seed + RANK_SEED_OFFSET * self.rank)
        self.rng = np.random.default_rng(run.seed + RANK_SEED_OFFSET * self.rank)
        self.env = make_env()
        self.eval_env = make_env()
        self._env_seed: int | None = run.seed + RANK_SEED_OFFSET * self.rank
        self._eval_seed: int | None = self._env_seed + EVAL_SEED_OFFSET
        self.env.action_space.seed(self._env_seed)
        spaces = self.env.observation_space
        self.obs_dim = spaces["observation"].shape[0]
        self.goal_dim = spaces["desired_goal"].shape[0]
        self.act_dim = self.env.action_space.shape[0]
        self.input_dim = self.obs_dim + self.goal_dim
        self.horizon = self.env.spec.max_episode_steps
        self.obs_norm = RunningNormalizer(self.obs_dim, clip=hp.norm_clip)
        self.goal_norm = RunningNormalizer(self.goal_dim, clip=hp.norm_clip)
        reward_fn = self.env.unwrapped.compute_reward
        self.buffer = HerReplayBuffer(
            capacity=hp.buffer_size,
            horizon=self.horizon,
            obs_dim=self.obs_dim,
            goal_dim=self.goal_dim,
            act_dim=self.act_dim,
            her_k=hp.her_k,
            reward_fn=lambda achieved, desired: reward_fn(achieved, desired, None),
            rng=self.rng,
            priority=hp.her_priority,
            dt=float(getattr(self.env.unwrapped, "dt", 1.0)),
            n_step=hp.n_step,
            gamma=hp.gamma,
        )
        self.loop = LoopState()
        self.stop_requested = False

    # ----------------------------------------------------------------- plugin interface
    @abc.abstractmethod
    def act(self, inputs: torch.Tensor, deterministic: bool) -> torch.Tensor:
        """Actions (B, act_dim) in [-1, 1] for normalised inputs (B, input_dim)."""

    @abc.abstractmethod
    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One update on ``batch``; returns scalar tensors to average over the epoch and log as ``train/<key>``."""

    @abc.abstractmethod
    def modules(self) -> dict[str, nn.Module]:
        """Every module holding trained state (networks, target networks, temperature), by name."""

    def policy_state(self) -> dict[str, torch.Tensor]:
        """The plugin's weights a deployed policy needs (the framework adds the normalisers)."""
        return {}

    # ----------------------------------------------------------------- services for plugins
    def reward_bounds(self) -> tuple[float, float]:
        """The range [r_min, r_max] of one step's reward in the plugin's TD target (the env's sparse reward);
        a plugin that adds a bonus to the reward widens it."""
        return SPARSE_REWARD_BOUNDS

    def clip_to_return_range(self, target: torch.Tensor) -> torch.Tensor:
        """A TD target (B,) clipped to [r_min/(1-γ), r_max/(1-γ)] if ``clip_target``, else unchanged.

        No discounted sum of rewards in [r_min, r_max] leaves that range, so a critic that bootstraps from
        values outside it over- or underestimates without bound; the clip stops that feedback. A soft value's
        entropy term can leave the range by α·|log π|/(1-γ); the clip gives that up.
        """
        if not self.hp.clip_target:
            return target
        low, high = (bound / (1.0 - self.hp.gamma) for bound in self.reward_bounds())
        return target.clamp(low, high)

    def optimize(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor) -> None:
        """Backpropagate ``loss``, average the gradients over all workers, and take one optimiser step."""
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.world_size > 1:
            mpi.average_gradients(p for group in optimizer.param_groups for p in group["params"])
        optimizer.step()

    # ----------------------------------------------------------------- the loop
    def learn(self, observer: LoopObserver | None = None) -> list[dict[str, float]]:
        """Train until ``run.n_epochs`` epochs (or early stopping); returns the per-epoch metrics.

        Continues from :attr:`loop` (as :meth:`load_training_state` left it, if a checkpoint was loaded) and
        reports every event to ``observer``. A stop requested through :attr:`stop_requested` (checked between
        episodes, on all workers together) calls ``observer.stopping`` and raises :class:`KeyboardInterrupt`.
        """
        observer = observer or LoopObserver()
        loop = self.loop
        mpi.broadcast_tensors(self._all_tensors())
        episodes_per_epoch = self.run.epoch_steps // self.horizon
        updates_per_episode = max(1, round(self.hp.updates_per_step * self.horizon))
        observer.started(loop)
        while loop.epoch < self.run.n_epochs and not self._stopped_early():
            start = time.perf_counter()
            while loop.episode_in_epoch < episodes_per_epoch:
                if self._stop_now():
                    loop.epoch_seconds += time.perf_counter() - start
                    observer.stopping(loop)
                    raise KeyboardInterrupt
                self._store(self.collect_episode())
                for _ in range(updates_per_episode):
                    self._update()
                loop.episode_in_epoch += 1
                observer.episode_done(loop, self.horizon * self.world_size)
            loop.epoch_seconds += time.perf_counter() - start
            metrics = self._finish_epoch(episodes_per_epoch * updates_per_episode, episodes_per_epoch)
            observer.epoch_done(loop, metrics)
        return loop.history

    def _update(self) -> None:
        """One plugin update on a fresh batch; its metrics are summed into the epoch's."""
        with torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            metrics = self.train(self.sample_batch())
        sums = self.loop.sums
        for key, value in metrics.items():
            sums[key] = sums.get(key, 0.0) + value.detach().float()

    def _finish_epoch(self, n_updates: int, n_episodes: int) -> dict[str, float]:
        """Average the epoch's train metrics, evaluate, check for divergence, reset the epoch counters."""
        loop = self.loop
        loop.epoch += 1
        metrics = {f"train/{k}": float(v) / n_updates for k, v in loop.sums.items()}
        bad = [k for k, v in metrics.items() if not math.isfinite(v)]
        if bad or not self._parameters_finite():
            what = ", ".join(bad) if bad else "a network parameter"
            raise TrainingDiverged(f"training diverged in epoch {loop.epoch}: {what} is not finite")
        start = time.perf_counter()
        metrics |= self.evaluate()
        metrics["time/eval_seconds"] = time.perf_counter() - start
        metrics["time/env_steps"] = float(loop.env_steps)
        # Training throughput: env steps of all workers per second of rollouts and updates (evaluation excluded).
        metrics["time/steps_per_s"] = n_episodes * self.horizon * self.world_size / loop.epoch_seconds
        metrics["time/epoch"] = float(loop.epoch)
        loop.history.append(metrics)
        loop.streak = loop.streak + 1 if self._reached_goal(metrics) else 0
        loop.start_epoch()
        return metrics

    def _stopped_early(self) -> bool:
        return self.loop.streak >= self.run.early_stop.patience

    def _stop_now(self) -> bool:
        """Whether any worker was asked to stop (decided together, so all ranks stop at the same episode)."""
        if self.world_size == 1:
            return self.stop_requested
        return bool(mpi.allreduce_max(np.array([float(self.stop_requested)]))[0])

    def _parameters_finite(self) -> bool:
        return all(bool(torch.isfinite(t).all()) for t in self._all_tensors() if t.is_floating_point())

    def _reached_goal(self, metrics: dict[str, float]) -> bool:
        threshold = self.run.early_stop.success_rate
        return threshold is not None and metrics["test/success_rate"] >= threshold

    def collect_episode(self) -> Episode:
        """Run one stochastic episode of T steps in this worker's training env."""
        obs, _ = self.env.reset(seed=self._env_seed)
        self._env_seed = None
        observations, achieved, desired, actions = [obs["observation"]], [obs["achieved_goal"]], [], []
        for _ in range(self.horizon):
            action = self.exploration_action(obs)
            desired.append(obs["desired_goal"])
            actions.append(action)
            obs, _, terminated, _, _ = self.env.step(self.to_env_action(action))
            observations.append(obs["observation"])
            achieved.append(obs["achieved_goal"])
            if terminated:
                raise RuntimeError("goal-conditioned envs must run to their time limit; this one terminated early")
        self.loop.env_steps += self.horizon * self.world_size
        return Episode(
            observations=np.asarray(observations, np.float32),
            achieved_goals=np.asarray(achieved, np.float32),
            desired_goals=np.asarray(desired, np.float32),
            actions=np.asarray(actions, np.float32),
        )

    def evaluate(self) -> dict[str, float]:
        """Deterministic test episodes on every worker; success is ``info['is_success']`` at the final step.

        Returns the mean success rate and the mean episode return (sum of rewards) over all workers' episodes.
        """
        successes, returns = 0.0, 0.0
        for _ in range(self.run.eval_episodes):
            obs, _ = self.eval_env.reset(seed=self._eval_seed)
            self._eval_seed = None
            total, info = 0.0, {}
            for _ in range(self.horizon):
                action = self.policy_action(obs, deterministic=True)
                obs, reward, _, _, info = self.eval_env.step(self.to_env_action(action))
                total += float(reward)
            successes += float(info.get("is_success", 0.0))
            returns += total
        sums = mpi.allreduce_sum(np.array([successes, returns, self.run.eval_episodes], np.float64))
        return {"test/success_rate": sums[0] / sums[2], "test/mean_return": sums[1] / sums[2]}

    def sample_batch(self) -> Batch:
        """A relabelled, normalised batch of ``hp.batch_size`` transitions as tensors."""
        t = self.buffer.sample(self.hp.batch_size)
        goals = self.goal_norm(t.goals)
        inputs = np.concatenate([self.obs_norm(t.observations), goals], axis=1)
        next_inputs = np.concatenate([self.obs_norm(t.next_observations), goals], axis=1)
        arrays = (inputs, t.actions, t.rewards, next_inputs, t.discounts)
        return Batch(*(torch.from_numpy(a).to(self.device) for a in arrays))

    # ----------------------------------------------------------------- helpers
    def _store(self, episode: Episode) -> None:
        self.buffer.store(episode)
        self.obs_norm.update(episode.observations)
        self.goal_norm.update(np.concatenate([episode.desired_goals, episode.achieved_goals]))

    def policy_action(self, obs: dict[str, np.ndarray], deterministic: bool) -> np.ndarray:
        """The policy's action in [-1, 1] for one env observation dict."""
        inputs = np.concatenate([self.obs_norm(obs["observation"]), self.goal_norm(obs["desired_goal"])])
        with self.rollout_grad_mode():
            action = self.act(torch.from_numpy(inputs).to(self.device).unsqueeze(0), deterministic)
        return action.squeeze(0).cpu().numpy()

    def exploration_action(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """A rollout action: uniform in [-1, 1] with probability ``hp.random_eps``, else the policy's sample."""
        if self.hp.random_eps > 0.0 and self.rng.random() < self.hp.random_eps:
            return self.rng.uniform(-1.0, 1.0, self.act_dim).astype(np.float32)
        return self.policy_action(obs, deterministic=False)

    def test_action(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The deterministic policy's action in the env's action box, as in the test episodes."""
        return self.to_env_action(self.policy_action(obs, deterministic=True))

    @property
    def test_seed(self) -> int:
        """The reset seed of this worker's first test episode."""
        return self.run.seed + RANK_SEED_OFFSET * self.rank + EVAL_SEED_OFFSET

    def deployment_state(self) -> dict[str, dict[str, torch.Tensor]]:
        """What a deployed policy needs: :meth:`policy_state` and the observation and goal normalisers."""
        norms = {
            f"{name}.{key}": torch.as_tensor(value)
            for name, norm in (("obs_norm", self.obs_norm), ("goal_norm", self.goal_norm))
            for key, value in norm.state_dict().items()
        }
        return {"policy": self.policy_state(), "normalizers": norms}

    def to_env_action(self, action: np.ndarray) -> np.ndarray:
        """Map a policy action in [-1, 1] to the env's action box."""
        space = self.env.action_space
        return np.clip(space.low + (action + 1.0) * 0.5 * (space.high - space.low), space.low, space.high)

    # ----------------------------------------------------------------- checkpoint state
    def stateful_parts(self) -> dict[str, Any]:
        """Every attribute with ``state_dict``/``load_state_dict`` (networks, optimisers, normalisers, a
        plugin's own estimators), by attribute name; the replay buffer is handled on its own."""
        return {
            name: value
            for name, value in vars(self).items()
            if name not in ("buffer", "loop") and hasattr(value, "state_dict") and hasattr(value, "load_state_dict")
        }

    def training_state(self, include_buffer: bool) -> dict[str, Any]:
        """The whole state needed to continue training exactly: parts, RNGs, loop position, buffer."""
        state = {
            "parts": {name: part.state_dict() for name, part in self.stateful_parts().items()},
            "rng": {
                "torch": torch.get_rng_state(),
                "numpy": self.rng.bit_generator.state,
                "env": self.env.unwrapped.np_random.bit_generator.state,
                "eval_env": self.eval_env.unwrapped.np_random.bit_generator.state,
                "env_seed": self._env_seed,
                "eval_seed": self._eval_seed,
            },
            "loop": self.loop.state_dict(),
        }
        if include_buffer:
            state["buffer"] = self.buffer.state_dict()
        return state

    def load_training_state(self, state: dict[str, Any], worker_state: bool = True) -> None:
        """Restore :meth:`training_state`; without ``worker_state`` only the shared parts and the loop
        position (other MPI ranks: their own buffers and random streams start afresh)."""
        for name, part in self.stateful_parts().items():
            part.load_state_dict(state["parts"][name])
        self.loop = LoopState.from_state_dict(state["loop"])
        if not worker_state:
            return
        rng = state["rng"]
        torch.set_rng_state(rng["torch"])
        self.rng.bit_generator.state = rng["numpy"]
        self.env.unwrapped.np_random.bit_generator.state = rng["env"]
        self.eval_env.unwrapped.np_random.bit_generator.state = rng["eval_env"]
        self._env_seed, self._eval_seed = rng["env_seed"], rng["eval_seed"]
        if "buffer" in state:
            self.buffer.load_state_dict(state["buffer"])

    def parameter_digest(self) -> str:
        """SHA-256 of every trained tensor's bytes: equal on all workers when they are in sync."""
        digest = hashlib.sha256()
        for tensor in self._all_tensors():
            digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
        return digest.hexdigest()

    def _all_tensors(self) -> Iterable[torch.Tensor]:
        for module in self.modules().values():
            yield from module.parameters()
            yield from module.buffers()
