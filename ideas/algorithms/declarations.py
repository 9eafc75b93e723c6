"""The hyperparameter declarations of the framework and of the built-in plugins, in a module without torch, so
that a bad ``algorithm.*`` value is refused before torch is imported. Each plugin names its declaration as its
``Hyperparameters`` (``ideas/algorithms/sac.py``, ``ideas/algorithms/variance_sac.py``); a plugin of your own
declares its hyperparameters in its own module. A declaration also says what its values do to the range of
one step's reward in the TD target (:meth:`FrameworkHyperparameters.reward_bounds`), which bounds the values.
"""

from __future__ import annotations

from dataclasses import dataclass

from ideas.hyperparameters import hyper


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

    def reward_bounds(self, env_low: float, env_high: float) -> tuple[float, float]:
        """The range of one step's reward in the TD target, given the env's reward range: the env's own,
        unless a plugin's hyperparameters add to the reward."""
        return env_low, env_high


@dataclass(frozen=True)
class ActorCriticHyperparameters(FrameworkHyperparameters):
    """What the framework needs to build an actor-critic's networks (``ideas/actor_critic.py``)."""

    n_critics: int = hyper(2, "critics in the ensemble; their minimum forms the target", low=1)
    tau: float = hyper(0.05, "Polyak rate of the target critics", low=0.0, high=1.0, low_open=True)
    actor_lr: float = hyper(1e-3, "Adam learning rate of the actor", low=0.0, low_open=True)
    critic_lr: float = hyper(1e-3, "Adam learning rate of the critics", low=0.0, low_open=True)


@dataclass(frozen=True)
class SACHyperparameters(ActorCriticHyperparameters):
    """SAC's hyperparameters (plus the framework's replay, schedule and network settings)."""

    alpha_lr: float = hyper(1e-3, "Adam learning rate of log α", low=0.0, low_open=True)
    alpha: float = hyper(0.1, "initial temperature α (fixed if learn_alpha=false)", low=0.0, low_open=True)
    learn_alpha: bool = hyper(True, "learn α towards the target entropy -dim(A)")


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
