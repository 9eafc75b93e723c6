"""Soft Actor-Critic (Haarnoja et al., 2018) with an ensemble of N critics and a learned temperature.

Equation numbers refer to *Curious Learning with Multiple Soft Actor-Critics*, Section 2 and eq. (5)-(8).
"""

from __future__ import annotations

import torch

from ideas.actor_critic import ActorCriticNetworks
from ideas.algorithms.sac_hyperparameters import SACHyperparameters
from ideas.framework import Batch, Framework
from ideas.networks import SquashedGaussianActor


class SAC(Framework):
    """SAC with ``n_critics`` target critics whose minimum is bootstrapped (eq. 8).

    The framework builds what ``Networks`` declares: ``actor``, ``critics``, ``target_critics`` and
    ``temperature``, with ``actor_optimizer``, ``critic_optimizer`` and ``alpha_optimizer``.
    """

    Hyperparameters = SACHyperparameters
    Networks = ActorCriticNetworks(actor=SquashedGaussianActor, target_critics=True, temperature=True)
    hp: SACHyperparameters

    @property
    def target_entropy(self) -> float:
        """The entropy α is tuned towards: -dim(A)."""
        return -float(self.act_dim)

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        """One SAC update on the soft TD target of eq. (8)."""
        next_q, next_log_prob = self.next_action_values(batch.next_inputs)
        return self.update(batch, self.soft_target(batch.rewards, batch.discounts, next_q, next_log_prob))

    def update(self, batch: Batch, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """SAC's update sequence for a TD target (B,): the critics towards it (clipped to the return range where
        :meth:`~ideas.framework.Framework.clip_to_return_range` clips), then actor and α, then the target
        critics. A plugin that changes only the target computes it and calls this."""
        metrics = self.update_critics(batch, self.clip_to_return_range(target))
        metrics |= self.update_actor_and_temperature(batch)
        self.update_target_critics()
        return metrics

    # --------------------------------------------------------------- the pieces of an update
    @torch.no_grad()
    def next_action_values(self, next_inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """a' ~ π(·|s') and the target critics' values of it.

        Args:
            next_inputs: (B, input_dim).

        Returns:
            Q̄_i(s', a') as (N, B) and log π(a'|s') as (B,).
        """
        next_actions, next_log_prob = self.actor(next_inputs)
        return self.target_critics(next_inputs, next_actions), next_log_prob

    def soft_target(
        self, rewards: torch.Tensor, discounts: torch.Tensor, next_q: torch.Tensor, next_log_prob: torch.Tensor
    ) -> torch.Tensor:
        """The soft TD target y (B,) from rewards r (B,), discounts γ (B,), Q̄_i(s', a') (N, B), log π(a'|s') (B,).

        With n-step returns r is the discounted n-step reward and γ is γ^m (:class:`~ideas.framework.Batch`).
        """
        alpha = self.temperature.alpha.detach()
        # eq. (8): y = r + γ·(min_i Q̄_i(s', a') - α·log π(a'|s')),  a' ~ π(·|s')
        return rewards + discounts * (next_q.min(0).values - alpha * next_log_prob)

    def update_critics(self, batch: Batch, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """Minimise eq. (5) of every critic towards ``target`` (B,); logs the loss averaged over the critics.

        The optimised loss is the sum over critics, so each critic gets the gradient of its own eq. (5).
        """
        q = self.critics(batch.inputs, batch.actions)
        # eq. (5): J_Q = E[(y - Q_i(s, a))²] for each critic i, shape (N,)
        per_critic = 0.5 * (q - target).pow(2).mean(1)
        self.optimize(self.critic_optimizer, per_critic.sum())
        return {"critic_loss": per_critic.detach().mean(), "q_mean": q.detach().mean()}

    def update_actor_and_temperature(self, batch: Batch) -> dict[str, torch.Tensor]:
        """Minimise eq. (6) for the actor, then move α so the entropy approaches -dim(A)."""
        actions, log_prob = self.actor(batch.inputs)
        self.critics.requires_grad_(False)
        q = self.critics(batch.inputs, actions).min(0).values
        self.critics.requires_grad_(True)
        alpha = self.temperature.alpha.detach()
        # eq. (6): J_π = E[α·log π(a|s) - min_i Q_i(s, a)],  a = tanh(μ + σ·ε)
        actor_loss = (alpha * log_prob - q).mean()
        self.optimize(self.actor_optimizer, actor_loss)
        if self.hp.learn_alpha:
            # J(α) = E[-log α·(log π(a|s) + H_target)]: α grows while the entropy is below the target
            alpha_loss = -(self.temperature.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
            self.optimize(self.alpha_optimizer, alpha_loss)
        return {"actor_loss": actor_loss.detach(), "alpha": alpha, "entropy": -log_prob.detach().mean()}

    @torch.no_grad()
    def update_target_critics(self) -> None:
        """Polyak averaging Q̄ <- (1 - τ)·Q̄ + τ·Q."""
        for target, online in zip(self.target_critics.parameters(), self.critics.parameters(), strict=True):
            target.lerp_(online, self.hp.tau)
