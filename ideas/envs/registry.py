"""The environments a run can name with ``env=<name>``, their parameters, and the factory that builds them."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import gymnasium as gym

from ideas.hyperparameters import ConfigError, dotted, hyper
from ideas.rendering import use_headless_backend


@dataclass(frozen=True)
class FetchReachParameters:
    """Settings of gymnasium-robotics' FetchReach-v4."""

    max_episode_steps: int = hyper(50, "steps per episode (time limit, not a terminal state)", low=1)


@dataclass(frozen=True)
class FetchPushParameters:
    """Settings of gymnasium-robotics' FetchPush-v4 (a reference task for BlockStack's pushing)."""

    max_episode_steps: int = hyper(50, "steps per episode (time limit, not a terminal state)", low=1)


@dataclass(frozen=True)
class BlockStackParameters:
    """Settings of BlockStack (ideas/envs/block_stack.py)."""

    n_blocks: int = hyper(1, "cubes to stack", low=1, high=4)
    gripper_goal: str = hyper(
        "above", "above: the gripper must also end above the tower; none: blocks only", choices=("above", "none")
    )
    gripper_height: float = hyper(0.1, "height of the gripper goal above the top block (m)", low=0.0)
    distance_threshold: float = hyper(0.05, "success radius of every goal component (m)", low=0.0, low_open=True)
    max_episode_steps: int | None = hyper(None, "steps per episode (null: max(50, 50·n_blocks))", low=1)


@dataclass(frozen=True)
class AntReachParameters:
    """Settings of AntReach (ideas/envs/ant_reach.py)."""

    goal_range: float = hyper(6.5, "goal x, y uniform in ±goal_range (m)", low=0.0, high=7.0)
    start_range: float = hyper(6.0, "start x, y uniform in ±start_range (m)", low=0.0, high=7.0)
    min_start_distance: float = hyper(8.0, "the start is resampled until farther than this from the goal (m)", low=0.0)
    distance_threshold: float = hyper(0.4, "success radius around the goal (m)", low=0.0, low_open=True)
    frame_skip: int = hyper(40, "physics steps per env step: the control period is frame_skip·timestep", low=1)
    timestep: float = hyper(0.01, "one physics step (s)", low=0.0, low_open=True, high=0.05)
    integrator: str = hyper("RK4", "MuJoCo's integrator of the physics step", choices=("RK4", "Euler"))
    motor_gear: float = hyper(30.0, "torque of each leg motor at |action| = 1 (MJCF gear)", low=0.0, low_open=True)
    max_episode_steps: int = hyper(500, "steps per episode", low=1)

    def check_together(self, prefix: str) -> None:
        """The start is resampled until far enough from the goal: that must be possible for every goal.

        The farthest start from a goal at the centre is a corner of the start square, √2·start_range away.
        """
        limit = math.sqrt(2.0) * self.start_range
        if self.min_start_distance >= limit:
            key = dotted(prefix, "min_start_distance")
            raise ConfigError(
                f"{key}={self.min_start_distance:g} cannot be met: it must be below √2·start_range = {limit:.2f} "
                f"(the farthest a start can be from a goal at the centre); lower it or raise "
                f"{dotted(prefix, 'start_range')}"
            )


@dataclass(frozen=True)
class AntFourRoomsParameters:
    """Settings of AntFourRooms (ideas/envs/ant_four_rooms.py)."""

    door_width: float = hyper(2.0, "width of each doorway (m); the ant's feet span 1.1-1.6 m", low=1.0, high=7.0)
    distance_threshold: float = hyper(0.4, "success radius around the goal (m)", low=0.0, low_open=True)
    frame_skip: int = hyper(40, "physics steps per env step: the control period is frame_skip·timestep", low=1)
    timestep: float = hyper(0.01, "one physics step (s)", low=0.0, low_open=True, high=0.05)
    integrator: str = hyper("RK4", "MuJoCo's integrator of the physics step", choices=("RK4", "Euler"))
    motor_gear: float = hyper(30.0, "torque of each leg motor at |action| = 1 (MJCF gear)", low=0.0, low_open=True)
    max_episode_steps: int = hyper(500, "steps per episode", low=1)


class SpaceSizes(NamedTuple):
    """The lengths of an env's observation, goal (desired and achieved) and action vectors."""

    observation: int
    goal: int
    action: int


@dataclass(frozen=True)
class EnvEntry:
    """A registered environment: gymnasium id, parameter declaration, registration, kwargs, horizon, and the
    sizes of its spaces (known from the parameters, so a run's memory is estimated before an env is built)."""

    gym_id: str
    Parameters: type
    register: Callable[[], None]
    make_kwargs: Callable[[Any], dict[str, Any]]
    horizon: Callable[[Any], int]
    sizes: Callable[[Any], SpaceSizes]


def _register_robotics() -> None:
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)


def _register_own(gym_id: str, entry_point: str, max_episode_steps: int) -> Callable[[], None]:
    def register() -> None:
        if gym_id not in gym.registry:
            gym.register(id=gym_id, entry_point=entry_point, max_episode_steps=max_episode_steps)

    return register


def _env_kwargs(params: Any) -> dict[str, Any]:
    return {k: v for k, v in asdict(params).items() if k != "max_episode_steps"}


def _block_stack_sizes(params: BlockStackParameters) -> SpaceSizes:
    """Gripper (10) and 16 per block; a goal of 3 per block, 3 more for the gripper (ideas/envs/block_stack.py)."""
    gripper_goal = 3 if params.gripper_goal == "above" else 0
    return SpaceSizes(10 + 16 * params.n_blocks, 3 * params.n_blocks + gripper_goal, 4)


ENVS: dict[str, EnvEntry] = {
    "FetchReach": EnvEntry(
        "FetchReach-v4",
        FetchReachParameters,
        _register_robotics,
        lambda p: {},
        lambda p: p.max_episode_steps,
        lambda p: SpaceSizes(10, 3, 4),
    ),
    "FetchPush": EnvEntry(
        "FetchPush-v4",
        FetchPushParameters,
        _register_robotics,
        lambda p: {},
        lambda p: p.max_episode_steps,
        lambda p: SpaceSizes(25, 3, 4),
    ),
    "BlockStack": EnvEntry(
        "ideas/BlockStack-v0",
        BlockStackParameters,
        _register_own("ideas/BlockStack-v0", "ideas.envs.block_stack:BlockStackEnv", 50),
        _env_kwargs,
        lambda p: p.max_episode_steps or max(50, 50 * p.n_blocks),
        _block_stack_sizes,
    ),
    "AntReach": EnvEntry(
        "ideas/AntReach-v0",
        AntReachParameters,
        _register_own("ideas/AntReach-v0", "ideas.envs.ant_reach:AntReachEnv", 500),
        _env_kwargs,
        lambda p: p.max_episode_steps,
        lambda p: SpaceSizes(29, 3, 8),
    ),
    "AntFourRooms": EnvEntry(
        "ideas/AntFourRooms-v0",
        AntFourRoomsParameters,
        _register_own("ideas/AntFourRooms-v0", "ideas.envs.ant_four_rooms:AntFourRoomsEnv", 500),
        _env_kwargs,
        lambda p: p.max_episode_steps,
        lambda p: SpaceSizes(29, 3, 8),
    ),
}


def register_gymnasium_ids() -> None:
    """Register this project's envs with gymnasium (``ideas/BlockStack-v0``, 50 steps, ``ideas/AntReach-v0``,
    500 steps, and ``ideas/AntFourRooms-v0``, 500 steps), so ``gym.make`` builds them from any gymnasium code."""
    for name in ("BlockStack", "AntReach", "AntFourRooms"):
        ENVS[name].register()


def entry(name: str) -> EnvEntry:
    """The registry entry for ``name``.

    Raises:
        ConfigError: ``name`` is not registered.
    """
    if name not in ENVS:
        raise ConfigError(f"unknown environment '{name}'; available: {', '.join(sorted(ENVS))}")
    return ENVS[name]


def make_env(name: str, params: Any, render_mode: str | None = None) -> gym.Env:
    """Build env ``name`` with its validated ``params``, time limit, finiteness and stability checks."""
    from ideas.wrappers.finite_check import FiniteCheck  # imported here: validating a config needs no torch
    from ideas.wrappers.stable_simulation import StableSimulation

    spec = entry(name)
    spec.register()
    if render_mode is not None:
        use_headless_backend()
    env = gym.make(
        spec.gym_id,
        max_episode_steps=spec.horizon(params),
        render_mode=render_mode,
        **spec.make_kwargs(params),
    )
    return FiniteCheck(StableSimulation(env, name), name)
