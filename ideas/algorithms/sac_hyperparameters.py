"""SAC's hyperparameters (``ideas/algorithms/sac.py``), beside its plugin in a module without torch, so that a bad
``algorithm.*`` value is refused before torch is imported; the ``algorithm=sac`` config is generated from them
(``ideas/algorithm_configs.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ideas.framework_hyperparameters import ActorCriticHyperparameters
from ideas.hyperparameters import hyper


@dataclass(frozen=True)
class SACHyperparameters(ActorCriticHyperparameters):
    """SAC's hyperparameters (plus the framework's replay, schedule and network settings)."""

    alpha_lr: float = hyper(1e-3, "Adam learning rate of log α", low=0.0, low_open=True)
    alpha: float = hyper(0.1, "initial temperature α (fixed if learn_alpha=false)", low=0.0, low_open=True)
    learn_alpha: bool = hyper(True, "learn α towards the target entropy -dim(A)")
