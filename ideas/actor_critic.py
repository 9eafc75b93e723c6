"""What an actor-critic plugin declares as its ``Networks``, and the framework's building of it.

A plugin names the networks it needs (:class:`ActorCriticNetworks`); the framework builds them with the
level's sizes and the plugin's hyperparameters, puts each on the plugin under its name (``self.actor``,
``self.critics``, ``self.target_critics``, ...), and checkpoints, broadcasts and compares them across MPI
workers. The plugin's own code is then only its update, ``train()``.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch
from torch import nn

from ideas.framework_hyperparameters import ActorCriticHyperparameters
from ideas.networks import CriticEnsemble, SquashedGaussianActor, Temperature

ActorFactory = Callable[[int, int, Sequence[int]], nn.Module]  # (input_dim, act_dim, hidden) -> actor


@dataclass(frozen=True)
class ActorCriticNetworks:
    """The networks of an actor-critic plugin, built by the framework.

    Always an ``actor`` and an ensemble of ``hp.n_critics`` critics (``critics``, (N, B) Q-values), each with
    its Adam (``actor_optimizer`` at ``hp.actor_lr``, ``critic_optimizer`` at ``hp.critic_lr``).

    Attributes:
        actor: builds the actor from (input_dim, act_dim, hidden); the framework acts with
            ``actor(inputs, deterministic)[0]`` unless the plugin defines its own ``act``.
        target_critics: a frozen copy of the critics (``target_critics``) for the TD target.
        target_actor: a frozen copy of the actor (``target_actor``), as DDPG and TD3 bootstrap with.
        temperature: SAC's learned entropy temperature (``temperature``, with ``alpha_optimizer``), from the
            hyperparameters ``alpha``, ``learn_alpha`` and ``alpha_lr``.
    """

    actor: ActorFactory = SquashedGaussianActor
    target_critics: bool = True
    target_actor: bool = False
    temperature: bool = False


@dataclass
class BuiltNetworks:
    """The modules and optimisers of :func:`build`, by the attribute names the plugin reads them under."""

    modules: dict[str, nn.Module]
    optimizers: dict[str, torch.optim.Optimizer]


def build(
    declared: ActorCriticNetworks, input_dim: int, act_dim: int, hp: ActorCriticHyperparameters, device: torch.device
) -> BuiltNetworks:
    """Build the declared networks on ``device``: actor, critics, then the target copies and the temperature.

    Raises:
        TypeError: a temperature is declared but the hyperparameters have no ``alpha``, ``learn_alpha`` and
            ``alpha_lr`` (extend ``SACHyperparameters``).
    """
    actor = declared.actor(input_dim, act_dim, hp.hidden).to(device)
    critics = CriticEnsemble(hp.n_critics, input_dim, act_dim, hp.hidden).to(device)
    modules: dict[str, nn.Module] = {"actor": actor, "critics": critics}
    if declared.target_critics:
        modules["target_critics"] = copy.deepcopy(critics).requires_grad_(False)
    if declared.target_actor:
        modules["target_actor"] = copy.deepcopy(actor).requires_grad_(False)
    optimizers = {
        "actor_optimizer": torch.optim.Adam(actor.parameters(), lr=hp.actor_lr),
        "critic_optimizer": torch.optim.Adam(critics.parameters(), lr=hp.critic_lr),
    }
    if declared.temperature:
        missing = [key for key in ("alpha", "learn_alpha", "alpha_lr") if not hasattr(hp, key)]
        if missing:
            raise TypeError(f"a temperature needs the hyperparameters {', '.join(missing)}: extend SACHyperparameters")
        temperature = Temperature(hp.alpha, hp.learn_alpha).to(device)
        modules["temperature"] = temperature
        optimizers["alpha_optimizer"] = torch.optim.Adam(temperature.parameters(), lr=hp.alpha_lr)
    return BuiltNetworks(modules, optimizers)


def training_floats(
    declared: ActorCriticNetworks, input_dim: int, act_dim: int, hp: ActorCriticHyperparameters, batch_size: int
) -> int:
    """The floats the declared networks hold while training, counted on networks built on PyTorch's meta device
    (shapes without memory, so a layer too large for the machine is counted, not allocated): every parameter
    once, each optimised one three more times (its gradient and Adam's two moments), and one batch's
    activations in every layer of the optimised networks (``batch_size`` times each layer's output size).

    Raises:
        TypeError: as :func:`build`.
    """
    with torch.device("meta"):
        built = build(declared, input_dim, act_dim, hp, torch.device("meta"))
    optimised = {id(p) for opt in built.optimizers.values() for group in opt.param_groups for p in group["params"]}
    stored = trained = outputs = 0
    for module in built.modules.values():
        for name, parameter in module.named_parameters():
            stored += parameter.numel()
            if id(parameter) in optimised:
                trained += parameter.numel()
                outputs += parameter.numel() if name.endswith("bias") else 0  # one bias entry per output
    return stored + 3 * trained + batch_size * outputs
