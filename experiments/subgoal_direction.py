"""Whether the upper level of a trained two-level agent points its subgoals at the goal, and whether its critic
would: ``python experiments/subgoal_direction.py <run dir> [--episodes 10]``.

Loads the run's checkpoint and plays test episodes as the test policy does (test env reset from seeds 5000,
5001, …). At every subgoal proposal it takes the direction from the achieved goal to the desired goal (x, y of
the first point) and reports, averaged over all proposals, the cosine between it and

* the offset the deterministic upper level proposes (``policy``), and
* the x-y offset of a 9 × 9 grid over the action box (other coordinates 0) that the upper level's critic values
  most, its ensemble's minimum (``critic argmax``),

with the critic's value of the proposed subgoal and the spread (max - min) of its values over the grid. A cosine
near 1 is a level that heads for the goal; near 0, one that does not know where the goal is. Meaningful for
relative subgoals (``hierarchy.subgoal_offset``), whose actions are offsets, and plugins of the SAC family (an
ensemble ``critics``).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from ideas.framework import Framework
from ideas.inspection import inspected_run
from ideas.trainer import Trainer

GRID = np.linspace(-1.0, 1.0, 9)


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    """cos of the angle between two 2-vectors (0 if either is 0)."""
    norm = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b) / norm if norm > 0.0 else 0.0


def grid_actions(act_dim: int) -> torch.Tensor:
    """(81, act_dim) actions: every x-y pair of GRID, the other coordinates 0."""
    actions = np.zeros((GRID.size**2, act_dim), np.float32)
    actions[:, :2] = np.array([(x, y) for x in GRID for y in GRID], np.float32)
    return torch.from_numpy(actions)


def judge(top: Framework, obs: dict[str, np.ndarray]) -> tuple[float, float, float, float]:
    """(cos policy, cos critic argmax, critic's value of the proposal, value spread over the grid) at ``obs``;
    the cosines are of offsets in metres (actions times ``subgoal_offset``)."""
    inputs = torch.from_numpy(top.replay.inputs(obs["observation"], obs["desired_goal"])).unsqueeze(0).to(top.device)
    proposal = top.policy_action(obs["observation"], obs["desired_goal"], deterministic=True)
    actions = grid_actions(proposal.size).to(top.device)
    with torch.no_grad():
        values = top.critics(inputs.expand(len(actions), -1), actions).min(0).values.reshape(-1).cpu().numpy()
        value = float(top.critics(inputs, torch.from_numpy(proposal).unsqueeze(0).to(top.device)).min(0).values)
    metres = np.asarray(top.space.subgoal_offset[:2], np.float32)
    to_goal = (obs["desired_goal"] - obs["achieved_goal"])[:2]
    best = actions[int(values.argmax())].cpu().numpy()
    return (cosine(proposal[:2] * metres, to_goal), cosine(best[:2] * metres, to_goal), value,
            float(values.max() - values.min()))


def episode(trainer: Trainer, seed: int) -> list[tuple[float, float, float, float]]:
    """``judge`` at every subgoal proposal of one test episode of the test policy."""
    env = trainer.envs.test
    policy = trainer.test_policy()
    horizon = trainer.agent.levels[1].space.steps_per_action
    obs, _ = env.reset(seed=seed)
    judged = []
    for step in range(env.spec.max_episode_steps):
        if step % horizon == 0:  # the upper level proposes at this step
            judged.append(judge(trainer.agent.levels[1], obs))
        obs, *_ = env.step(policy(obs))
    return judged


def judged(trainer: Trainer, episodes: int) -> np.ndarray:
    """(proposals, 4): ``judge`` at every subgoal proposal of ``episodes`` test episodes (test env seeds 5000,
    5001, …)."""
    return np.array([row for i in range(episodes) for row in episode(trainer, 5000 + i)])


def check_measurable(parser: argparse.ArgumentParser, top: Framework) -> None:
    """A parser error unless ``top`` proposes relative subgoals and has a critic ensemble (module docstring)."""
    if top.space.subgoal_offset is None:
        parser.error("the run's subgoals are absolute (no hierarchy.subgoal_offset): their actions are no offsets")
    if not hasattr(top, "critics"):
        parser.error(f"{type(top).__name__} has no critic ensemble `critics` to read values from")


def main() -> None:
    """Print the averages (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10)
    trainer, _, args = inspected_run(parser, levels=2)
    check_measurable(parser, trainer.agent.levels[1])
    rows = judged(trainer, args.episodes)
    policy, critic, value, spread = rows.mean(0)
    print(f"{len(rows)} proposals after {trainer.loop.env_steps:,} env steps: cos(policy, goal) {policy:.2f}, "
          f"cos(critic argmax, goal) {critic:.2f}, critic's value of the proposal {value:.1f}, "
          f"value spread over the grid {spread:.1f}")


if __name__ == "__main__":
    main()
