"""The framework base class: one level of an agent, and the services the framework offers its plugin.

An algorithm plugin subclasses :class:`Framework` and defines only what makes it that algorithm: its
``Hyperparameters`` (a dataclass extending :class:`ActorCriticHyperparameters`, which also says how its values
widen the reward's range), the ``Networks`` it needs (:class:`~ideas.actor_critic.ActorCriticNetworks`), any
``Estimators`` of its own (running state with ``state_dict``), and :meth:`Framework.train`, one update; a
plugin of another family may also define :meth:`Framework.act`. The framework builds the declared networks and
optimisers, holds, checkpoints and synchronises them, and a plugin that redefines anything else it owns is
refused when its class is defined. Each instance is one level (``hierarchy.levels``), with its own HER replay
and normalisers. It is never the agent: the agent (``ideas/agent.py``) holds one instance per level, runs
episodes through them (``ideas/hierarchy.py``), stores them and updates each level; the trainer
(``ideas/trainer.py``) owns the envs, the loop, evaluation, early stopping and the checkpoint state. A plugin
touches none of that, nor MPI: gradients are averaged in :meth:`Framework.optimize`, values reduced by
:meth:`Framework.min_over_workers` and :meth:`Framework.max_over_workers`.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from ideas import actor_critic, mpi
from ideas.actor_critic import ActorCriticNetworks
from ideas.framework_hyperparameters import ActorCriticHyperparameters, FrameworkHyperparameters
from ideas.level import Level
from ideas.machine import cpu_has_native_bf16
from ideas.replay import Batch, LevelReplay
from ideas.settings import RunSettings

__all__ = ["ActorCriticHyperparameters", "Batch", "Framework", "FrameworkHyperparameters"]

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
        self.replay = LevelReplay(self.space, hp, level.rng, self.device, level.hindsight_windows)
        # The trainer's loop position, one object for all levels: a plugin reads the epoch (self.loop.epoch).
        self.loop = level.loop
        networks = actor_critic.build(self.Networks, self.input_dim, self.act_dim, hp, self.device)
        self._networks, self._optimizers = networks.modules, networks.optimizers
        self._estimators = {name: make(hp) for name, make in self.Estimators.items()}
        for name, part in (self._networks | self._optimizers | self._estimators).items():
            setattr(self, name, part)

    @classmethod
    def training_floats(cls, input_dim: int, act_dim: int, hp: ActorCriticHyperparameters, batch_size: int) -> int:
        """The floats the plugin's declared ``Networks`` hold while training a level of these sizes, without
        building them (:func:`~ideas.actor_critic.training_floats`): what the memory check counts."""
        return actor_critic.training_floats(cls.Networks, input_dim, act_dim, hp, batch_size)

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

    def sample_batch(self) -> Batch:
        """A relabelled, normalised batch of ``hp.batch_size`` transitions of this level as tensors."""
        return self.replay.sample(self.hp.batch_size)

    # ----------------------------------------------------------------- state
    def synced_tensors(self) -> Iterable[torch.Tensor]:
        """Every declared module's parameters and buffers (broadcast, digested and compared across workers)."""
        for module in self._networks.values():
            yield from module.parameters()
            yield from module.buffers()

    def declared_parts(self) -> dict[str, Any]:
        """This level's declared state, by name: its modules, optimisers and estimators.

        Raises:
            TypeError: two declarations share a name.
        """
        parts: dict[str, Any] = {}
        for group in (self.modules(), self.optimizers(), self.estimators()):
            clash = parts.keys() & group.keys()
            if clash:
                raise TypeError(f"{type(self).__name__} declares {', '.join(sorted(clash))} twice")
            parts |= group
        return parts
