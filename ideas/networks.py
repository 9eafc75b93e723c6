"""Neural networks of the actor-critic: a squashed-Gaussian actor, a batched critic ensemble, SAC's temperature."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import torch
from torch import nn
from torch.nn import functional as F

LOG_STD_MIN = -20.0
LOG_STD_MAX = 2.0


def mlp(sizes: Sequence[int]) -> nn.Sequential:
    """A ReLU multilayer perceptron with the given layer sizes (input first, output last)."""
    layers: list[nn.Module] = []
    for i, (fan_in, fan_out) in enumerate(itertools.pairwise(sizes)):
        layers.append(nn.Linear(fan_in, fan_out))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def fp32_layer(layer: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Apply ``layer`` in float32 even under autocast: output layers keep full precision for Q and log π."""
    with torch.autocast(x.device.type, enabled=False):
        return layer(x.float())


class SquashedGaussianActor(nn.Module):
    """π(a|s) = tanh(μ(s) + σ(s)·ε), ε ~ N(0, I), sampled with the reparameterisation trick."""

    def __init__(self, in_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        self.trunk = mlp([in_dim, *hidden])
        self.trunk.append(nn.ReLU())
        self.head = nn.Linear(hidden[-1], 2 * act_dim)

    def forward(self, inputs: torch.Tensor, deterministic: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """Sample actions and their log-probabilities.

        Args:
            inputs: (B, in_dim) normalised observation and goal.
            deterministic: return tanh(μ) instead of a sample.

        Returns:
            actions (B, act_dim) in [-1, 1] and log π(a|s) (B,) of the squashed distribution.
        """
        mean, log_std = fp32_layer(self.head, self.trunk(inputs)).chunk(2, dim=-1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        noise = torch.zeros_like(mean) if deterministic else torch.randn_like(mean)
        pre_tanh = mean + log_std.exp() * noise
        action = torch.tanh(pre_tanh)
        # log N(u; μ, σ) - Σ log(1 - tanh(u)²), the latter written stably as 2(log 2 - u - softplus(-2u)).
        gaussian = -0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        squash = 2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))
        return action, (gaussian - squash).sum(-1)


class EnsembleLinear(nn.Module):
    """N independent linear layers with stacked weights (N, in, out), applied with one batched matmul."""

    def __init__(self, n: int, in_dim: int, out_dim: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(n, 1, out_dim))
        bound = 1.0 / math.sqrt(in_dim)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, in) shared by all members, or (N, B, in) one per member -> (N, B, out)."""
        if x.dim() == 2:
            x = x.expand(self.weight.shape[0], *x.shape)
        return torch.baddbmm(self.bias, x, self.weight)


class CriticEnsemble(nn.Module):
    """N soft Q-functions Q_i(s, a) as one module; every layer is one batched matmul over the critics."""

    def __init__(self, n_critics: int, in_dim: int, act_dim: int, hidden: Sequence[int]) -> None:
        super().__init__()
        sizes = [in_dim + act_dim, *hidden, 1]
        self.layers = nn.ModuleList(EnsembleLinear(n_critics, a, b) for a, b in itertools.pairwise(sizes))

    def forward(self, inputs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q-values of every critic.

        Args:
            inputs: (B, in_dim) normalised observation and goal.
            actions: (B, act_dim).

        Returns:
            (N, B) Q-values, row i from critic i.
        """
        x = torch.cat([inputs, actions], dim=-1)
        for layer in self.layers[:-1]:
            x = F.relu(layer(x))
        return fp32_layer(self.layers[-1], x).squeeze(-1)


class Temperature(nn.Module):
    """The entropy temperature α = exp(log α), learned or fixed."""

    def __init__(self, initial: float, learnable: bool) -> None:
        super().__init__()
        self.log_alpha = nn.Parameter(torch.tensor(math.log(initial)), requires_grad=learnable)

    @property
    def alpha(self) -> torch.Tensor:
        """α as a 0-d tensor."""
        return self.log_alpha.exp()
