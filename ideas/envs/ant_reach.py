"""AntReach: a four-legged MuJoCo ant (this project's own MJCF, 8 motors) walks its torso to a goal position.

Observation, size 29: the joint positions qpos (15: torso xyz, torso quaternion w, x, y, z, the 8 leg joint
angles) and the joint velocities qvel (14: torso linear and angular velocity, the 8 leg joint speeds).
Goal (desired and achieved), size 3: torso xyz. Reward: 0 within ``distance_threshold`` of the goal, else -1.
The goal's x, y are uniform in ±``goal_range``, z in [0.45, 0.55]; the start x, y are uniform in
±``start_range``, resampled until they are more than ``min_start_distance`` from the goal. The arena's walls
stand at ±7.5 m. One env step holds the action for ``frame_skip`` physics steps of ``timestep`` s, integrated
with ``integrator``; a motor's torque at |action| = 1 is ``motor_gear``. The episode never terminates early
(the time limit is the factory's).

The ant is this project's own (``assets/ant_reach.xml``), not gymnasium's Ant-v5, and differs from it in
what an exploring policy meets. By default it is slowed to a 0.4 s control period
(``frame_skip`` 40 × 0.01 s; Ant-v5: 5 × 0.01 s = 0.05 s) with gear-30 motors (Ant-v5: gear 150). Its ankles
bend 45°-85° (Ant-v5: 30°-70°; the hips ±30° in both). Its hip joints sit where Ant-v5's do, 0.28 m from the
centre of the 0.25 m torso sphere, but no rigid torso-to-hip capsules fill the gap. An episode never ends
early (Ant-v5 ends one when the torso leaves z ∈ [0.2, 1.0]). Uniformly random actions (how an untrained
policy explores) put it on its back in 2 of 100 episodes of 500 steps (2 %, 95 % interval 0.2-7 %);
Ant-v5, played the same way without its early end, in 99 of 100 (median first flip at step 102)
(``python experiments/ant_random_actions.py --frame-skip 40 --gear 30 --episodes 100 --ant-v5``).

The physics step: by default RK4 at 0.01 s (40 per env step, four evaluations each). MuJoCo's semi-implicit
Euler at 0.005 s (``integrator=Euler timestep=0.005 frame_skip=80``, the same 0.4 s) steps 1.86× as fast
and keeps the task as far as scripted and random play tell: a scripted trot through AntFourRooms' doorways
reached 18 of 20 goals (RK4: 19), first after a median of 63 steps (RK4: 67), and random actions flipped the
ant in 0 of 40 episodes (RK4: 1). Euler at 0.01 s is faster still (3.75×) but not the same task (24 of 40
flipped, the trot 12 of 20) (``benchmarks/ant_physics.py``, BENCHMARKS.md). At sac's default update settings
the updates bound the speed and Euler trained at 1.01× RK4's env steps/s side by side (docs/tuning.md, "Time
to success"), so RK4 stays the default.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_env import MujocoEnv

from ideas.envs.registry import AntReachParameters
from ideas.hyperparameters import parse

MODEL = Path(__file__).resolve().parent / "assets" / "ant_reach.xml"
GOAL_Z = (0.45, 0.55)
ARENA = 7.5  # the inner faces of ant_reach.xml's walls stand at ±ARENA m
# Torso heights a subgoal may ask for: the goals' lowest (a standing ant rests at 0.5) up to the highest start (the
# torso is dropped from 0.6 ± 0.1). Lower asks the ant to crouch or lie, from where it may not get up.
TORSO_Z = (GOAL_Z[0], 0.7)
INTEGRATORS = {"Euler": mujoco.mjtIntegrator.mjINT_EULER, "RK4": mujoco.mjtIntegrator.mjINT_RK4}


def torso_up(observation: np.ndarray) -> float:
    """The z component of the torso's up axis, from an observation's quaternion (w, x, y, z) at [3:7]:
    1 upright, below 0 on its back (R·e_z has z = 1 - 2(x² + y²))."""
    _, x, y, _ = observation[3:7]
    return float(1.0 - 2.0 * (x * x + y * y))


class AntGoalEnv(MujocoEnv):
    """The ant and its goal mechanics, shared by AntReach and AntFourRooms: model, control settings,
    observation, sparse reward and the start pose; a subclass samples the start and the goal in ``reset_model``
    (and may build another scene around the ant by overriding ``_initialize_simulation``)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "depth_array", "human"]}

    def __init__(
        self,
        distance_threshold: float,
        frame_skip: int,
        motor_gear: float,
        render_mode: str | None,
        width: int,
        height: int,
        camera_name: str = "track",
        timestep: float = 0.01,
        integrator: str = "RK4",
    ) -> None:
        self.distance_threshold = distance_threshold
        self.goal = np.array([0.0, 0.0, 0.5])
        space = spaces.Box(-np.inf, np.inf, shape=(29,), dtype=np.float64)
        goal_space = spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float64)
        observation_space = spaces.Dict({"observation": space, "achieved_goal": goal_space, "desired_goal": goal_space})
        super().__init__(
            str(MODEL),
            frame_skip,
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_name=camera_name,
        )
        self.model.opt.timestep = timestep
        self.model.opt.integrator = INTEGRATORS[integrator]
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.dt)}
        self.model.actuator_gear[:, 0] = motor_gear
        self._goal_site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "goal")
        legs = np.flatnonzero(self.model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
        self._leg_qpos = self.model.jnt_qposadr[legs]
        self._leg_range = self.model.jnt_range[legs]
        # The standing pose: every leg joint at the middle of its range (qpos0 = 0 lies outside the ankles' ranges).
        self.init_qpos[self._leg_qpos] = self._leg_range.mean(1)

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Apply motor commands in [-1, 1] for ``frame_skip`` physics steps."""
        self.do_simulation(np.clip(action, -1.0, 1.0), self.frame_skip)
        obs = self._get_obs()
        success = self._is_success(obs["achieved_goal"], self.goal)
        reward = float(success) - 1.0
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, False, {"is_success": success}

    def goal_space_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the subgoal box: x, y inside the arena's walls, z the heights of a standing ant
        (``TORSO_Z``)."""
        return np.array([-ARENA, -ARENA, TORSO_Z[0]]), np.array([ARENA, ARENA, TORSO_Z[1]])

    def _start_at(self, start: np.ndarray) -> dict[str, np.ndarray]:
        """Stand the ant at x, y ``start`` with small joint noise (leg joints kept in range); show ``self.goal``."""
        rng = self.np_random
        qpos = self.init_qpos + rng.uniform(-0.1, 0.1, size=self.model.nq)
        qpos[:2] = start
        qpos[3:7] = self.init_qpos[3:7]
        low, high = self._leg_range.T
        qpos[self._leg_qpos] = np.clip(qpos[self._leg_qpos], low, high)
        qvel = self.init_qvel + 0.1 * rng.standard_normal(self.model.nv)
        self.set_state(qpos, qvel)
        self.model.site_pos[self._goal_site] = self.goal
        return self._get_obs()

    def _get_obs(self) -> dict[str, np.ndarray]:
        qpos, qvel = self.data.qpos, self.data.qvel
        return {
            "observation": np.concatenate([qpos, qvel]),
            "achieved_goal": qpos[:3].copy(),
            "desired_goal": self.goal.copy(),
        }

    def _is_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return (distance < self.distance_threshold).astype(np.float32)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Vectorised sparse reward: 0 within the threshold, else -1."""
        return self._is_success(achieved_goal, desired_goal) - 1.0


class AntReachEnv(AntGoalEnv):
    """Reach a goal position with the ant's torso (layout in the module docstring)."""

    def __init__(
        self,
        goal_range: float = 6.5,
        start_range: float = 6.0,
        min_start_distance: float = 8.0,
        distance_threshold: float = 0.4,
        frame_skip: int = 40,
        motor_gear: float = 30.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        timestep: float = 0.01,
        integrator: str = "RK4",
    ) -> None:
        settings = {"goal_range": goal_range, "start_range": start_range, "min_start_distance": min_start_distance}
        control = {"frame_skip": frame_skip, "motor_gear": motor_gear, "timestep": timestep, "integrator": integrator}
        parse(AntReachParameters, settings | {"distance_threshold": distance_threshold} | control, "")
        self.goal_range = goal_range
        self.start_range = start_range
        self.min_start_distance = min_start_distance
        physics = {"timestep": timestep, "integrator": integrator}
        super().__init__(distance_threshold, frame_skip, motor_gear, render_mode, width, height, **physics)

    def reset_model(self) -> dict[str, np.ndarray]:
        """New goal, new start at least ``min_start_distance`` away, small joint noise (leg joints kept in range)."""
        rng = self.np_random
        goal_xy = rng.uniform(-self.goal_range, self.goal_range, size=2)
        self.goal = np.array([*goal_xy, rng.uniform(*GOAL_Z)])
        start = rng.uniform(-self.start_range, self.start_range, size=2)
        while np.linalg.norm(start - goal_xy) <= self.min_start_distance:
            start = rng.uniform(-self.start_range, self.start_range, size=2)
        return self._start_at(start)
