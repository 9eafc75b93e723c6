"""The hyperparameters every plugin inherits (``FrameworkHyperparameters``) and those the framework needs to build
an actor-critic's networks (``ActorCriticHyperparameters``), in a module without torch, so that a bad
``algorithm.*`` value is refused before torch is imported. A declaration also says what its values do to the range
of one step's reward in the TD target (:meth:`FrameworkHyperparameters.reward_bounds`), which bounds the values.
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
