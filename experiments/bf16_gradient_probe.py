"""Does bf16 autocast change an update? ``python experiments/bf16_gradient_probe.py <run dir> [--pairs 8]``.

Loads the run's ``checkpoint.pt`` (trained weights and replay buffer) and compares, on the same sampled batch,
the critic's and the actor's loss gradients under bf16 autocast with those in fp32. The yardstick is the
noise SGD already has: the similarity of the fp32 gradients of two different batches. If bf16 moves the
gradient much less than the next batch does, its rounding cannot be what separates a bf16 run from an fp32 one.
Works for plugins with SAC's pieces (``next_action_values``, ``soft_target``, ``critics``, ``actor``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch.nn.functional import cosine_similarity

from ideas.algorithms.sac import SAC
from ideas.framework import Batch
from ideas.runner import trained_run


def flat_grad(params: list[torch.nn.Parameter]) -> torch.Tensor:
    """The parameters' gradients as one 1-D tensor."""
    return torch.cat([p.grad.reshape(-1) for p in params])


def critic_gradient(agent: SAC, batch: Batch, bf16: bool) -> torch.Tensor:
    """Gradient of the critics' TD loss (eq. 5) on ``batch``; the target is computed in fp32 either way."""
    with torch.no_grad():
        next_q, next_log_prob = agent.next_action_values(batch.next_inputs)
        target = agent.clip_to_return_range(agent.soft_target(batch.rewards, batch.discounts, next_q, next_log_prob))
    params = list(agent.critics.parameters())
    agent.critics.zero_grad()
    with torch.autocast(agent.device.type, dtype=torch.bfloat16, enabled=bf16):
        q = agent.critics(batch.inputs, batch.actions)
    (q.float() - target).pow(2).mean().backward()
    return flat_grad(params)


def actor_gradient(agent: SAC, batch: Batch, bf16: bool) -> torch.Tensor:
    """Gradient of the actor's loss α·log π(a|s) - min_i Q_i(s, a) (eq. 6) on ``batch``, same noise for both."""
    params = list(agent.actor.parameters())
    agent.actor.zero_grad()
    torch.manual_seed(0)
    with torch.autocast(agent.device.type, dtype=torch.bfloat16, enabled=bf16):
        actions, log_prob = agent.actor(batch.inputs)
        q = agent.critics(batch.inputs, actions).min(0).values
    (agent.temperature.alpha.detach() * log_prob.float() - q.float()).mean().backward()
    return flat_grad(params)


Gradient = Callable[[SAC, Batch, bool], torch.Tensor]


def similarities(agent: SAC, gradient: Gradient, pairs: int) -> tuple[np.ndarray, np.ndarray]:
    """Cosine of bf16 against fp32 on one batch, and of fp32 on one batch against fp32 on the next, per pair."""
    precision, noise = [], []
    for _ in range(pairs):
        first, second = agent.sample_batch(), agent.sample_batch()
        fp32 = gradient(agent, first, False)
        precision.append(float(cosine_similarity(gradient(agent, first, True), fp32, dim=0)))
        noise.append(float(cosine_similarity(gradient(agent, second, False), fp32, dim=0)))
    return np.array(precision), np.array(noise)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--pairs", type=int, default=8, help="batch pairs to compare")
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, state = trained_run(args.run_dir)
    agent = trainer.agent.levels[0]
    print(f"{args.run_dir} after {state.training['loop']['env_steps']:,} env steps, {args.pairs} batch pairs")
    print("  gradient   cos(bf16, fp32) same batch   cos(fp32, fp32) next batch")
    for name, gradient in (("critic", critic_gradient), ("actor", actor_gradient)):
        precision, noise = similarities(agent, gradient, args.pairs)
        same = f"{precision.mean():.3f} (min {precision.min():.3f})"
        print(f"  {name:8s}   {same:29s}{noise.mean():.3f} (max {noise.max():.3f})")


if __name__ == "__main__":
    main()
