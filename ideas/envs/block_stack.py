"""BlockStack: the Fetch arm stacks ``n_blocks`` cubes into a tower, optionally with its gripper above it.

The robot, table and materials are gymnasium-robotics' Fetch model files, included from that package; the
scene around them (the blocks, the goal markers) is generated here. Control and episode mechanics come from
gymnasium-robotics' ``MujocoRobotEnv``; MuJoCo ids and qpos/qvel addresses are cached once at construction.

Observation, size 10 + 16·n:
    gripper position (3), finger joint positions (2), gripper linear velocity·dt (3), finger velocities·dt (2),
    then per block i: position (3), position relative to the gripper (3), orientation quaternion w, x, y, z (4),
    linear velocity·dt (3), angular velocity·dt (3).
Goal (desired and achieved), size 3·n (+ 3 with ``gripper_goal="above"``, first):
    [gripper xyz,] block_1 xyz, …, block_n xyz. Block i of the tower sits at height table + (i + ½)·edge; the
    gripper goal is ``gripper_height`` above the top block.
Reward: 0 when every goal component is within ``distance_threshold`` of its target, else -1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium_robotics
import mujoco
import numpy as np
from gymnasium_robotics.envs.robot_env import MujocoRobotEnv

from ideas.envs.registry import BlockStackParameters
from ideas.hyperparameters import parse

FETCH_ASSETS = Path(gymnasium_robotics.__file__).resolve().parent / "envs" / "assets"
TEMPLATE = Path(__file__).resolve().parent / "assets" / "block_stack.xml"
EDGE = 0.05
TABLE_TOP = 0.4
SPREAD = 0.15
MIN_SEPARATION = 0.08
GRIPPER_START_OFFSET = np.array([-0.498, 0.005, -0.431 + 0.2])
GRIPPER_QUAT = np.array([1.0, 0.0, 1.0, 0.0])
ROBOT_QPOS = {"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0}
MAX_ACTION_DELTA = 0.05
LIFT = 0.1  # the goal space reaches this far above the highest goal: room to carry a block over the tower


def scene_xml(n_blocks: int) -> str:
    """The MJCF of the scene with ``n_blocks`` blocks and their goal markers, Fetch files included by path."""
    blocks, targets = [], []
    for i in range(n_blocks):
        half = EDGE / 2
        blocks.append(
            f'<body name="block{i}" pos="{1.2 + 0.1 * i} 0.6 {TABLE_TOP + half}">'
            f'<joint name="block{i}:joint" type="free" damping="0.01"/>'
            f'<geom size="{half} {half} {half}" type="box" condim="3" name="block{i}" material="block_mat" mass="2"/>'
            f"</body>"
        )
        targets.append(f'<site name="target{i}" pos="0 0 0.5" size="0.02" rgba="1 0 0 0.5" type="sphere"/>')
    template = TEMPLATE.read_text()
    return (
        template.replace("{FETCH}", str(FETCH_ASSETS))
        .replace("<!--BLOCKS-->", "".join(blocks))
        .replace("<!--TARGETS-->", "".join(targets))
    )


class BlockStackEnv(MujocoRobotEnv):
    """Stack ``n_blocks`` cubes at a random table position (goal layout in the module docstring)."""

    def __init__(
        self,
        n_blocks: int = 1,
        gripper_goal: str = "above",
        gripper_height: float = 0.1,
        distance_threshold: float = 0.05,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        settings = {"n_blocks": n_blocks, "gripper_goal": gripper_goal, "gripper_height": gripper_height}
        parse(BlockStackParameters, settings | {"distance_threshold": distance_threshold}, "")
        self.n_blocks = n_blocks
        self.gripper_goal = gripper_goal
        self.gripper_height = gripper_height
        self.distance_threshold = distance_threshold
        super().__init__(
            model_path=str(TEMPLATE),
            initial_qpos=ROBOT_QPOS,
            n_actions=4,
            n_substeps=20,
            render_mode=render_mode,
            width=width,
            height=height,
            default_camera_config={"distance": 1.8, "azimuth": 132.0, "elevation": -14.0, "lookat": [1.3, 0.75, 0.55]},
        )

    # ------------------------------------------------------------------ model and ids
    def _initialize_simulation(self) -> None:
        self.model = mujoco.MjModel.from_xml_string(scene_xml(self.n_blocks))
        self.data = mujoco.MjData(self.model)
        self.model.vis.global_.offwidth = self.width
        self.model.vis.global_.offheight = self.height
        self._cache_ids()
        self._env_setup(initial_qpos=self.initial_qpos)
        self.initial_time = self.data.time
        self.initial_qpos = np.copy(self.data.qpos)
        self.initial_qvel = np.copy(self.data.qvel)

    def _cache_ids(self) -> None:
        m = self.model

        def jid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        self._grip_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
        self._grip_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot0:gripper_link")
        fingers = [jid("robot0:l_gripper_finger_joint"), jid("robot0:r_gripper_finger_joint")]
        self._finger_qpos = m.jnt_qposadr[fingers]
        self._finger_qvel = m.jnt_dofadr[fingers]
        joints = [jid(f"block{i}:joint") for i in range(self.n_blocks)]
        self._block_qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._block_qvel = np.array([m.jnt_dofadr[j] for j in joints])
        self._target_sites = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"target{i}") for i in range(self.n_blocks)
        ]
        self._gripper_target_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "gripper_target")
        self._robot_qpos = {name: m.jnt_qposadr[jid(name)] for name in ROBOT_QPOS}
        self._grip_vel = np.zeros(6)

    def _env_setup(self, initial_qpos: dict[str, float]) -> None:
        for name, value in initial_qpos.items():
            self.data.qpos[self._robot_qpos[name]] = value
        self.model.eq_data[:, :7] = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        mujoco.mj_forward(self.model, self.data)
        self.data.mocap_pos[0] = GRIPPER_START_OFFSET + self.data.site_xpos[self._grip_site]
        self.data.mocap_quat[0] = GRIPPER_QUAT
        for _ in range(10):
            mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        self.initial_gripper_xpos = self.data.site_xpos[self._grip_site].copy()

    # ------------------------------------------------------------------ dynamics
    def _set_action(self, action: np.ndarray) -> None:
        """dx, dy, dz of the gripper (×5 cm) and the finger opening; the gripper keeps pointing down."""
        self.data.ctrl[:] = action[3]
        self.data.mocap_pos[0] = self.data.xpos[self._grip_body] + action[:3] * MAX_ACTION_DELTA
        self.data.mocap_quat[0] = GRIPPER_QUAT

    def _reset_sim(self) -> bool:
        mujoco.mj_resetData(self.model, self.data)
        self.data.time = self.initial_time
        self.data.qpos[:] = self.initial_qpos
        self.data.qvel[:] = self.initial_qvel
        for i, xy in enumerate(self._spread_positions()):
            adr = self._block_qpos[i]
            self.data.qpos[adr : adr + 7] = [*xy, TABLE_TOP + EDGE / 2, 1.0, 0.0, 0.0, 0.0]
        mujoco.mj_forward(self.model, self.data)
        return True

    def _spread_positions(self) -> list[np.ndarray]:
        """Random table positions within ±15 cm of the gripper, apart from each other and from below the gripper."""
        centre = self.initial_gripper_xpos[:2]
        placed: list[np.ndarray] = []
        while len(placed) < self.n_blocks:
            xy = centre + self.np_random.uniform(-SPREAD, SPREAD, size=2)
            if np.linalg.norm(xy - centre) >= 0.1 and all(np.linalg.norm(xy - p) >= MIN_SEPARATION for p in placed):
                placed.append(xy)
        return placed

    def _sample_goal(self) -> np.ndarray:
        base = self.initial_gripper_xpos[:2] + self.np_random.uniform(-SPREAD, SPREAD, size=2)
        tower = [np.array([*base, TABLE_TOP + (i + 0.5) * EDGE]) for i in range(self.n_blocks)]
        if self.gripper_goal == "above":
            tower.insert(0, tower[-1] + np.array([0.0, 0.0, self.gripper_height]))
        return np.concatenate(tower)

    # ------------------------------------------------------------------ observation, reward
    def _get_obs(self) -> dict[str, np.ndarray]:
        m, d = self.model, self.data
        dt = self.n_substeps * m.opt.timestep
        grip_pos = d.site_xpos[self._grip_site].copy()
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._grip_site, self._grip_vel, 0)
        grip_velp = self._grip_vel[3:] * dt
        parts = [grip_pos, d.qpos[self._finger_qpos], grip_velp, d.qvel[self._finger_qvel] * dt]
        positions = []
        for qadr, vadr in zip(self._block_qpos, self._block_qvel, strict=True):
            pos = d.qpos[qadr : qadr + 3]
            positions.append(pos)
            parts += [pos, pos - grip_pos, d.qpos[qadr + 3 : qadr + 7], d.qvel[vadr : vadr + 3] * dt]
            parts.append(d.qvel[vadr + 3 : vadr + 6] * dt)
        if self.gripper_goal == "above":
            positions.insert(0, grip_pos)
        achieved = np.concatenate(positions)
        return {"observation": np.concatenate(parts), "achieved_goal": achieved, "desired_goal": self.goal.copy()}

    def goal_space_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of every goal component, repeated for each: x, y over the table top, z from the table's
        surface to ``LIFT`` above the highest goal (the gripper's with ``gripper_goal="above"``, else the top
        block's)."""
        table = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "table0")
        centre, half = self.model.body_pos[table][:2], self.model.geom_size[self.model.body_geomadr[table]][:2]
        highest = TABLE_TOP + (self.n_blocks - 0.5) * EDGE
        if self.gripper_goal == "above":
            highest += self.gripper_height
        components = self.n_blocks + (self.gripper_goal == "above")
        low, high = np.array([*(centre - half), TABLE_TOP]), np.array([*(centre + half), highest + LIFT])
        return np.tile(low, components), np.tile(high, components)

    def goal_distances(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Distance of every goal component: (..., 3·k) goals -> (..., k)."""
        diff = np.asarray(achieved_goal) - np.asarray(desired_goal)
        return np.linalg.norm(diff.reshape(*diff.shape[:-1], -1, 3), axis=-1)

    def _is_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return (self.goal_distances(achieved_goal, desired_goal) < self.distance_threshold).all(-1).astype(np.float32)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Vectorised sparse reward: 0 where every component is within the threshold, else -1."""
        return self._is_success(achieved_goal, desired_goal) - 1.0

    def _render_callback(self) -> None:
        """Show the goal: red markers for the blocks, blue for the gripper (target sites are in world frame)."""
        goals = self.goal.reshape(-1, 3)
        blocks = goals[1:] if self.gripper_goal == "above" else goals
        for site, goal in zip(self._target_sites, blocks, strict=True):
            self.model.site_pos[site] = goal
        gripper = goals[0] if self.gripper_goal == "above" else np.array([0.0, 0.0, -1.0])
        self.model.site_pos[self._gripper_target_site] = gripper
        mujoco.mj_forward(self.model, self.data)
