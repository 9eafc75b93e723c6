"""Where the upper level of a trained two-level agent sends the lower one:
``python experiments/plot_subgoals.py <run dir> [--episodes 3] [--out subgoals.png]``.

Loads the run's checkpoint and plays test episodes as the test policy does (upper level deterministic; test env
reset from seeds 5000, 5001, …). One panel per episode, seen from above (the goal's first two coordinates, x
and y, of its first point: the gripper, the torso, the first block): the path of the achieved goal, every
subgoal the upper level proposed (numbered, with a line from where it was proposed), the start and the goal
with the env's success threshold around it (a disc seen from above: a 3-D goal also needs its height), and
the walls of a MuJoCo env's arena (its box geoms named ``*wall*``: AntFourRooms' rooms and doorways). The
panel's title gives the episode's final-step success.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import pyplot as plt
from matplotlib.figure import Figure

from ideas.inspection import inspected_run
from ideas.trainer import Trainer

matplotlib.use("Agg")


@dataclass
class Trace:
    """One test episode seen from above: achieved-goal path (steps + 1, 2), and per proposed subgoal the
    point it was proposed from and the subgoal itself (each (2,))."""

    path: list[np.ndarray] = field(default_factory=list)
    proposals: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    goal: np.ndarray = field(default_factory=lambda: np.zeros(2))
    success: float = 0.0


@dataclass(frozen=True)
class Wall:
    """A wall seen from above: the centre (2,) and half-sizes (2,) of an axis-aligned box."""

    centre: np.ndarray
    half: np.ndarray


def walls(env: object) -> list[Wall]:
    """The box geoms named ``*wall*`` of a MuJoCo env's model, seen from above; none for other envs."""
    model = getattr(getattr(env, "unwrapped", env), "model", None)
    if model is None:
        return []
    import mujoco

    boxes = []
    for i in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or ""
        if "wall" in name and model.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX:
            boxes.append(Wall(model.geom_pos[i][:2].copy(), model.geom_size[i][:2].copy()))
    return boxes


PANELS_PER_ROW = 4


def top_view(goal: np.ndarray) -> np.ndarray:
    """The x, y of a goal's first point; ``goal`` is (3 k,)."""
    return np.asarray(goal, np.float64)[:2]


def play(trainer: Trainer, seed: int) -> Trace:
    """One deterministic test episode with the subgoals of the level above the bottom recorded."""
    env = trainer.envs.test
    policy = trainer.test_policy()
    obs, _ = env.reset(seed=seed)
    trace = Trace(path=[top_view(obs["achieved_goal"])], goal=top_view(obs["desired_goal"]))
    horizon = trainer.agent.levels[1].space.steps_per_action
    info: dict = {}
    for step in range(env.spec.max_episode_steps):
        action = policy(obs)
        if step % horizon == 0:  # the upper level has just proposed
            trace.proposals.append((trace.path[-1], top_view(policy.subgoals[0])))
        obs, _, _, _, info = env.step(action)
        trace.path.append(top_view(obs["achieved_goal"]))
    trace.success = float(info.get("is_success", 0.0))
    return trace


def figure(traces: list[Trace], threshold: float, title: str, arena: Sequence[Wall] = ()) -> Figure:
    """One panel per trace, ``PANELS_PER_ROW`` to a row, with the walls of ``arena`` (module docstring)."""
    columns, rows = min(len(traces), PANELS_PER_ROW), -(-len(traces) // PANELS_PER_ROW)
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 4.4 * rows), dpi=100, squeeze=False)
    for ax in axes.flat[len(traces):]:
        ax.set_axis_off()
    for i, (ax, trace) in enumerate(zip(axes.flat[: len(traces)], traces, strict=True)):
        for wall in arena:
            corner = wall.centre - wall.half
            ax.add_patch(plt.Rectangle(corner, *(2 * wall.half), color="dimgray", alpha=0.8, lw=0))
        path = np.asarray(trace.path)
        ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=1.2, label="achieved goal")
        for n, (origin, subgoal) in enumerate(trace.proposals, start=1):
            ax.plot(*zip(origin, subgoal, strict=True), color="tab:red", lw=0.6, alpha=0.5)
            ax.scatter(*subgoal, color="tab:red", s=18, zorder=3, label="subgoal" if n == 1 else None)
            ax.annotate(str(n), subgoal, fontsize=6, xytext=(2, 2), textcoords="offset points")
        ax.scatter(*path[0], marker="s", color="black", zorder=4, label="start")
        ax.add_patch(plt.Circle(trace.goal, threshold, color="tab:green", alpha=0.3, label="goal"))
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"test episode {i + 1}: success {trace.success:.0f}", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def draw(traces: list[Trace], threshold: float, title: str, out: Path, arena: Sequence[Wall] = ()) -> Path:
    """The figure of ``traces`` (and the walls of ``arena``) written as a PNG at ``out``."""
    fig = figure(traces, threshold, title, arena)
    fig.savefig(out)
    plt.close(fig)
    return out


def main() -> None:
    """Write the figure (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("subgoals.png"))
    trainer, state, args = inspected_run(parser, levels=2)
    traces = [play(trainer, 5000 + i) for i in range(args.episodes)]
    config = state.config
    title = (f"{config['env']['name']}, {config['algorithm']['name']}, two levels "
             f"(H {trainer.agent.levels[1].space.steps_per_action}), seed {config['seed']}, "
             f"after {trainer.loop.env_steps:,} env steps")
    env = trainer.envs.test
    print(draw(traces, env.unwrapped.distance_threshold, title, args.out, walls(env)))


if __name__ == "__main__":
    main()
