"""Variance-driven curious SAC's hyperparameters (``ideas/algorithms/variance_sac.py``): SAC's plus the curiosity
bonus, with the reward bounds the bonus widens; beside its plugin in a module without torch, so that a bad
``algorithm.*`` value is refused before torch is imported.
"""

from __future__ import annotations

from dataclasses import dataclass

from ideas.algorithms.sac_hyperparameters import SACHyperparameters
from ideas.hyperparameters import hyper


@dataclass(frozen=True)
class VarianceSACHyperparameters(SACHyperparameters):
    """SAC's hyperparameters plus the curiosity bonus.

    The defaults are the configuration that learned BlockStack on five seeds: two critics, eq. (11), λ 0.2.
    The paper's settings are ``n_critics=4 target=eq10 lam=0.1``; four target critics' minimum
    learned neither BlockStack nor AntReach in their budgets (docs/tuning.md).
    """

    n_critics: int = hyper(2, "critics in the ensemble; their variance is the curiosity signal", low=2)
    lam: float = hyper(0.2, "λ, weight of the curiosity bonus S against the reward", low=0.0, high=1.0)
    target: str = hyper("eq11", "TD target with the bonus: eq10 or eq11 of the paper", choices=("eq10", "eq11"))
    bonus: bool = hyper(
        True, "add λ·S to the TD target (false: the ablation, eq. 10/11's reweighting by λ without the bonus)"
    )
    var_momentum: float = hyper(
        0.99, "EMA momentum of the Var_min / Var_max estimates (0: last batch only)", low=0.0, high=1.0, high_open=True
    )

    def reward_bounds(self, env_low: float, env_high: float) -> tuple[float, float]:
        """With the bonus S in [0, 1]: (1-λ)·r + λ·S (eq. 10) or r + λ·S (eq. 11); without the bonus
        (``bonus=false``) the λ·S term is 0."""
        reward_weight = 1.0 - self.lam if self.target == "eq10" else 1.0
        return reward_weight * env_low, reward_weight * env_high + self.bonus_weight

    @property
    def bonus_weight(self) -> float:
        """The weight of S in the TD target: λ, or 0 in the ablation without the bonus (``bonus=false``)."""
        return self.lam if self.bonus else 0.0
