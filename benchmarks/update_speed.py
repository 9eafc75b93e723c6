"""The update's speed on a trained state: denormals, fused Adam, foreach Polyak, against bare PyTorch.

    python benchmarks/update_speed.py <run dir or checkpoint.pt> [--count 100] [--repetitions 5]

Long runs slow down when trained weights and Adam moments drift into subnormal floats, so the update is
measured on the checkpoint of a long run, not only on fresh weights. Every variant runs in this one process,
interleaved over the repetitions (medians), on the checkpoint's config and replay buffer, sampling included:

* trained state, subnormals kept (``torch.set_flush_denormal(False)``) and flushed (the framework's setting);
* fresh weights with the same config and buffer;
* ``torch.optim.Adam(fused=True)`` and ``torch._foreach_lerp_`` for the Polyak step, each against the above;
* bare PyTorch: the same SAC math and shapes written by hand (one ``nn.Sequential`` per critic, the same
  autocast), on random tensors of the batch's shapes, without sampling.

Prints a markdown table and writes it to ``benchmarks/results/update_speed.md``.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch
from result_tables import publish
from torch import nn

from ideas.checkpoint import FILENAME, TrainingCheckpoint
from ideas.config import load_spec
from ideas.framework import Framework
from ideas.runner import trainer_for


def trained_level(checkpoint: Path) -> Framework:
    """The flat agent's one level, in the checkpoint's trained state."""
    state = TrainingCheckpoint.load(checkpoint)
    trainer = trainer_for(load_spec(state.config))
    trainer.load_training_state(state.training)
    return trainer.agent.levels[0]


def fresh_agent(like: Framework, checkpoint: Path) -> Framework:
    state = TrainingCheckpoint.load(checkpoint)
    agent = trainer_for(load_spec(state.config)).agent.levels[0]
    agent.replay.buffer.load_state_dict(state.training["levels"][0]["replay"]["buffer"])
    agent.replay.obs_norm, agent.replay.goal_norm = like.replay.obs_norm, like.replay.goal_norm
    return agent


def framework_update(agent: Framework) -> Callable[[], None]:
    def update() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=agent.bf16):
            agent.train(agent.sample_batch())

    return update


def with_fused_adam(agent: Framework) -> Framework:
    for name in ("actor_optimizer", "critic_optimizer", "alpha_optimizer"):
        old = getattr(agent, name)
        new = torch.optim.Adam(old.param_groups[0]["params"], lr=old.param_groups[0]["lr"], fused=True)
        new.load_state_dict(old.state_dict())
        setattr(agent, name, new)
    return agent


def with_foreach_polyak(agent: Framework) -> Framework:
    targets, online = list(agent.target_critics.parameters()), list(agent.critics.parameters())

    @torch.no_grad()
    def polyak() -> None:
        torch._foreach_lerp_(targets, online, agent.hp.tau)

    agent.update_target_critics = polyak
    return agent


def bare_update(agent: Framework) -> Callable[[], None]:
    """SAC's update as one would write it by hand in eager PyTorch, with the agent's shapes and settings."""
    hp, n_in, n_act, batch = agent.hp, agent.input_dim, agent.act_dim, agent.hp.batch_size

    def mlp(sizes: list[int]) -> nn.Sequential:
        layers: list[nn.Module] = []
        for a, b in itertools.pairwise(sizes):
            layers += [nn.Linear(a, b), nn.ReLU()]
        return nn.Sequential(*layers[:-1])

    actor = mlp([n_in, *hp.hidden, 2 * n_act])
    critics = nn.ModuleList(mlp([n_in + n_act, *hp.hidden, 1]) for _ in range(hp.n_critics))
    targets = copy.deepcopy(critics).requires_grad_(False)
    log_alpha = torch.zeros((), requires_grad=True)
    actor_opt, critic_opt = torch.optim.Adam(actor.parameters(), 1e-3), torch.optim.Adam(critics.parameters(), 1e-3)
    alpha_opt = torch.optim.Adam([log_alpha], 1e-3)
    s, s2 = torch.randn(batch, n_in), torch.randn(batch, n_in)
    a, r = torch.rand(batch, n_act) * 2 - 1, -torch.rand(batch)

    def policy(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = actor(x).float().chunk(2, -1)
        std = log_std.clamp(-20, 2).exp()
        u = mean + std * torch.randn_like(mean)
        log_prob = (-0.5 * ((u - mean) / std).pow(2) - std.log() - 0.919).sum(-1)
        return torch.tanh(u), log_prob - torch.log(1 - torch.tanh(u).pow(2) + 1e-6).sum(-1)

    def update() -> None:
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=agent.bf16):
            alpha = log_alpha.exp().detach()
            with torch.no_grad():
                a2, lp2 = policy(s2)
                q2 = torch.stack([t(torch.cat([s2, a2], -1)).float().squeeze(-1) for t in targets]).min(0).values
                y = r + hp.gamma * (q2 - alpha * lp2)
            q = torch.stack([c(torch.cat([s, a], -1)).float().squeeze(-1) for c in critics])
            critic_opt.zero_grad()
            (0.5 * (q - y).pow(2).mean(1).sum()).backward()
            critic_opt.step()
            new_a, lp = policy(s)
            critics.requires_grad_(False)
            q_new = torch.stack([c(torch.cat([s, new_a], -1)).float().squeeze(-1) for c in critics]).min(0).values
            critics.requires_grad_(True)
            actor_opt.zero_grad()
            (alpha * lp - q_new).mean().backward()
            actor_opt.step()
            alpha_opt.zero_grad()
            (-(log_alpha * (lp.detach() - n_act))).mean().backward()
            alpha_opt.step()
            with torch.no_grad():
                for t, c in zip(targets.parameters(), critics.parameters(), strict=True):
                    t.lerp_(c, hp.tau)

    return update


def rate(fn: Callable[[], None], count: int, flush: bool) -> float:
    torch.set_flush_denormal(flush)
    start = time.perf_counter()
    for _ in range(count):
        fn()
    return count / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run directory or its checkpoint.pt (with the replay buffer)")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--repetitions", type=int, default=5)
    args = parser.parse_args()
    checkpoint = args.run / FILENAME if args.run.is_dir() else args.run
    torch.set_num_threads(1)
    trained = trained_level(checkpoint)
    fresh = fresh_agent(trained, checkpoint)
    variants: dict[str, tuple[Callable[[], None], bool]] = {
        "trained state, subnormals kept": (framework_update(trained_level(checkpoint)), False),
        "trained state, subnormals flushed (framework default)": (framework_update(trained), True),
        "fresh weights, same buffer, flushed": (framework_update(fresh), True),
        "trained, flushed, fused Adam": (framework_update(with_fused_adam(trained_level(checkpoint))), True),
        "trained, flushed, foreach Polyak": (framework_update(with_foreach_polyak(trained_level(checkpoint))), True),
        "bare PyTorch, same shapes, flushed (no sampling)": (bare_update(trained), True),
    }
    rates: dict[str, list[float]] = {name: [] for name in variants}
    for fn, flush in variants.values():
        rate(fn, max(5, args.count // 10), flush)  # warm-up
    for _ in range(args.repetitions):
        for name, (fn, flush) in variants.items():
            rates[name].append(rate(fn, args.count, flush))
    torch.set_flush_denormal(True)
    base = statistics.median(rates["trained state, subnormals flushed (framework default)"])
    hp = trained.hp
    lines = [
        "## Update speed on a trained state (`python benchmarks/update_speed.py <run>`)",
        "",
        f"Checkpoint: {trained.run.n_epochs} epochs planned, {trained.loop.env_steps:,} env steps trained; "
        f"{getattr(hp, 'n_critics', '?')} critics, hidden {list(hp.hidden)}, batch {hp.batch_size}, "
        f"{'bf16 autocast' if trained.bf16 else 'fp32'}; one thread; "
        f"medians of {args.repetitions} × {args.count} updates.",
        "",
        "| variant | updates/s | against the framework default |",
        "|---|---|---|",
    ]
    for name, values in rates.items():
        value = statistics.median(values)
        lines.append(f"| {name} | {value:.1f} | {value / base:.2f}× |")
    publish("update_speed", lines)


if __name__ == "__main__":
    main()
