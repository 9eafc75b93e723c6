"""Variance-driven curious SAC: the critics' disagreement as a bonus in the TD target.

Section 3 of *Curious Learning with Multiple Soft Actor-Critics* (the paper this project's study reproduces;
equation numbers are the paper's). With N target critics Q̄_i and a' ~ π(·|s'):

* eq. (9)  S = (Var_i Q̄_i(s', a') - Var_min) / (Var_max - Var_min), clipped to [0, 1]
* eq. (10) y = (1 - λ)·r + γ·(min_i Q̄_i(s', a') - α·log π(a'|s')) + λ·S
* eq. (11) y = r + γ·min_i Q̄_i(s', a') + (1 - λ)·γ·α·H + λ·S,  H ≈ -log π(a'|s')

What differs from SAC: :meth:`VarianceSAC.train` (the target), the hyperparameters it adds (with the reward
bounds the bonus widens, ``VarianceSACHyperparameters.reward_bounds``) and the Var_min / Var_max estimates it
keeps (declared in ``Estimators``, so they are checkpointed). SAC's update sequence is inherited.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import torch

from ideas.algorithms.sac import SAC
from ideas.algorithms.variance_sac_hyperparameters import VarianceSACHyperparameters
from ideas.framework import Batch

EPS = 1e-8


class VarianceRange:
    """Running estimates Var_min and Var_max of the critics' variance, and the normalisation of eq. (9).

    Choice: an exponential moving average of each batch's minimum and maximum variance, with momentum
    ``var_momentum`` (initialised by the first batch). Running extremes would freeze on the large
    variances of the first updates, when the critics are random, and make S ≈ 0 for the rest of training;
    the EMA follows the scale of the variance as the critics learn, while a momentum near 1 keeps S
    comparable between consecutive batches. With several workers, the batch minimum and maximum are
    combined (min / max) over all workers first, so every worker normalises S the same way.
    """

    def __init__(self, momentum: float) -> None:
        self.momentum = momentum
        self.low = 0.0
        self.high = 0.0
        self.initialised = False

    @classmethod
    def of(cls, hp: VarianceSACHyperparameters) -> VarianceRange:
        """The estimates at the hyperparameters' momentum ``var_momentum``."""
        return cls(hp.var_momentum)

    def update(self, low: float, high: float) -> None:
        """Fold a batch's smallest and largest variance (over all workers) into the estimates."""
        if not self.initialised:
            self.low, self.high, self.initialised = float(low), float(high), True
            return
        m = self.momentum
        self.low = m * self.low + (1.0 - m) * float(low)
        self.high = m * self.high + (1.0 - m) * float(high)

    def state_dict(self) -> dict[str, float | bool]:
        """The estimates, for checkpoints."""
        return {"low": self.low, "high": self.high, "initialised": self.initialised}

    def load_state_dict(self, state: dict[str, float | bool]) -> None:
        """Restore :meth:`state_dict`."""
        self.low, self.high, self.initialised = float(state["low"]), float(state["high"]), bool(state["initialised"])

    def normalise(self, variance: torch.Tensor) -> torch.Tensor:
        """eq. (9): S = (Var - Var_min) / (Var_max - Var_min) in [0, 1]; 0 when Var ≤ Var_min = Var_max.

        Before the first :meth:`update` the range is [0, 0]: S is 0 for zero variance and 1 otherwise.
        """
        span = max(self.high - self.low, EPS)
        return ((variance - self.low) / span).clamp(0.0, 1.0)


class VarianceSAC(SAC):
    """SAC whose TD target carries the normalised variance of its N target critics as a curiosity bonus."""

    Hyperparameters = VarianceSACHyperparameters
    Estimators: ClassVar[dict[str, Callable[..., Any]]] = {"variance_range": VarianceRange.of}  # eq. (9)'s range
    hp: VarianceSACHyperparameters
    variance_range: VarianceRange

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One update with the curious TD target of eq. (10) or eq. (11)."""
        next_q, next_log_prob = self.next_action_values(batch.next_inputs)
        variance = next_q.var(0, correction=0)
        low, high = self.min_over_workers(variance.min().item()), self.max_over_workers(variance.max().item())
        self.variance_range.update(low, high)
        curiosity = self.variance_range.normalise(variance)
        target = self.curious_target(batch.rewards, batch.discounts, next_q, next_log_prob, curiosity)
        return self.update(batch, target) | {
            "q_variance": variance.mean(),
            "curiosity_S": curiosity.mean(),
            "var_min": torch.tensor(self.variance_range.low),
            "var_max": torch.tensor(self.variance_range.high),
        }

    def curious_target(
        self,
        rewards: torch.Tensor,
        discounts: torch.Tensor,
        next_q: torch.Tensor,
        next_log_prob: torch.Tensor,
        curiosity: torch.Tensor,
    ) -> torch.Tensor:
        """The TD target y (B,) from rewards r (B,), discounts γ (B,), Q̄_i(s', a') (N, B), log π(a'|s') (B,)
        and S (B,); with n-step returns r and γ are the n-step reward and γ^m (:class:`~ideas.framework.Batch`)."""
        lam, gamma = self.hp.lam, discounts
        bonus = self.hp.bonus_weight * curiosity
        alpha = self.temperature.alpha.detach()
        min_q = next_q.min(0).values
        if self.hp.target == "eq10":
            # eq. (10): y = (1 - λ)·r + γ·(min_i Q̄_i - α·log π(a'|s')) + λ·S
            return (1.0 - lam) * rewards + gamma * (min_q - alpha * next_log_prob) + bonus
        # eq. (11): y = r + γ·min_i Q̄_i + (1 - λ)·γ·α·H + λ·S,  H = -log π(a'|s')
        entropy = -next_log_prob
        return rewards + gamma * min_q + (1.0 - lam) * gamma * alpha * entropy + bonus
