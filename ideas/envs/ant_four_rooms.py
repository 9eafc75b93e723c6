"""AntFourRooms: AntReach's ant walks its torso from one room of a walled arena into another.

The arena is AntReach's (walls at ±7.5 m), split into four rooms by two crossing inner walls (0.2 m thick)
along x = 0 and y = 0; every wall here is ``WALL_HEIGHT`` = 1.5 m tall (AntReach's are 1 m: an ant walking
into a 1 m wall lifts its torso to 1.2 m). Each of the four half-walls has a doorway of ``door_width`` (2 m
by default, as in HAC's Ant Four Rooms; the ant's feet span 1.1-1.6 m) centred ``ARENA / 2`` = 3.75 m from
the middle, so the rooms form a ring: a neighbouring room is one doorway away, the opposite room two. Rooms
are numbered 0-3 counter-clockwise from x < 0, y < 0 (``ROOMS``). The inner walls and a camera looking down on
the whole arena (``overview``, the one rendered) are added to AntReach's model with MuJoCo's spec API.

Observation (29), goal (torso xyz), reward (0 within ``distance_threshold``, else -1) and control
(``frame_skip`` physics steps of ``timestep`` s per env step, ``integrator``, ``motor_gear``) are AntReach's
(ideas/envs/ant_reach.py).
The start x, y are uniform in a uniformly chosen room, the goal x, y uniform in one of the other three, both
at least ``WALL_MARGIN`` from every wall; the goal z is uniform in [0.45, 0.55]. The episode never terminates
early (the time limit is the factory's).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ideas.envs.ant_reach import ARENA, GOAL_Z, MODEL, AntGoalEnv
from ideas.envs.registry import AntFourRoomsParameters
from ideas.hyperparameters import parse

WALL_HALF = 0.1  # half the inner walls' thickness, as the outer walls'
WALL_HEIGHT = 1.5
OUTER_WALLS = ("wall_north", "wall_south", "wall_east", "wall_west")  # AntReach's, raised to WALL_HEIGHT here
WALL_MARGIN = 1.0  # starts and goals keep this far from every wall face: the ant's legs reach ~0.8 m
DOOR_CENTRE = ARENA / 2
ROOMS = ((-1, -1), (1, -1), (1, 1), (-1, 1))  # the signs of x and y in rooms 0-3, counter-clockwise


def room_of(xy: np.ndarray) -> int:
    """The room (0-3) that contains point ``xy`` (a point on an inner wall's axis counts to the positive side)."""
    return ROOMS.index((1 if xy[0] >= 0 else -1, 1 if xy[1] >= 0 else -1))


def doorway(room: int, other: int) -> np.ndarray:
    """The x, y centre of the doorway between neighbouring rooms ``room`` and ``other``."""
    (ax, ay), (bx, by) = ROOMS[room], ROOMS[other]
    if ax != bx and ay == by:
        return np.array([0.0, ay * DOOR_CENTRE])
    if ay != by and ax == bx:
        return np.array([ax * DOOR_CENTRE, 0.0])
    raise ValueError(f"rooms {room} and {other} are not neighbours")


def free_area(room: int) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) x, y of the part of ``room`` at least ``WALL_MARGIN`` from every wall."""
    near, far = WALL_HALF + WALL_MARGIN, ARENA - WALL_MARGIN
    corners = np.array([[near, near], [far, far]]) * np.array(ROOMS[room])
    return corners.min(0), corners.max(0)


def wall_segments(door_width: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centre x, y, half-size x, y) of the inner walls' pieces between the arena's walls and the doorways.

    Each inner wall spans the arena and is cut by two doorways, leaving three pieces: two from the outer walls
    to the doorways and one between the doorways (through the middle, where the two walls cross).
    """
    half_door = door_width / 2
    pieces = [(-ARENA, -DOOR_CENTRE - half_door), (-DOOR_CENTRE + half_door, DOOR_CENTRE - half_door)]
    pieces.append((DOOR_CENTRE + half_door, ARENA))
    segments = []
    for low, high in pieces:
        centre, half = (low + high) / 2, (high - low) / 2
        segments.append((np.array([0.0, centre]), np.array([WALL_HALF, half])))  # along y, at x = 0
        segments.append((np.array([centre, 0.0]), np.array([half, WALL_HALF])))  # along x, at y = 0
    return segments


def four_rooms_spec(door_width: float) -> mujoco.MjSpec:
    """AntReach's model with its walls raised, the inner walls added (geoms ``inner_wall_<i>``) and the
    ``overview`` camera above the middle, looking straight down on the whole arena."""
    spec = mujoco.MjSpec.from_file(str(MODEL))
    spec.modelname = "ant_four_rooms"
    for name in OUTER_WALLS:
        wall = spec.geom(name)
        wall.size[2] = wall.pos[2] = WALL_HEIGHT / 2
    spec.worldbody.add_camera(name="overview", pos=[0.0, 0.0, 3.0 * ARENA], fovy=40.0)
    for i, (centre, half) in enumerate(wall_segments(door_width)):
        spec.worldbody.add_geom(
            name=f"inner_wall_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[*centre, WALL_HEIGHT / 2],
            size=[*half, WALL_HEIGHT / 2],
            material="wall",
            conaffinity=1,
        )
    return spec


class AntFourRoomsEnv(AntGoalEnv):
    """Walk the ant's torso to a goal in another room (layout in the module docstring)."""

    def __init__(
        self,
        door_width: float = 2.0,
        distance_threshold: float = 0.4,
        frame_skip: int = 40,
        motor_gear: float = 30.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        timestep: float = 0.01,
        integrator: str = "RK4",
    ) -> None:
        settings = {"door_width": door_width, "distance_threshold": distance_threshold}
        physics = {"timestep": timestep, "integrator": integrator}
        parse(AntFourRoomsParameters, settings | {"frame_skip": frame_skip, "motor_gear": motor_gear} | physics, "")
        self.door_width = door_width
        view = {"camera_name": "overview"}
        super().__init__(distance_threshold, frame_skip, motor_gear, render_mode, width, height, **view, **physics)

    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        model = four_rooms_spec(self.door_width).compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def reset_model(self) -> dict[str, np.ndarray]:
        """A start room and a start in it, a goal room among the other three and a goal in it, joint noise."""
        rng = self.np_random
        start_room = int(rng.integers(len(ROOMS)))
        goal_room = (start_room + 1 + int(rng.integers(len(ROOMS) - 1))) % len(ROOMS)
        start = rng.uniform(*free_area(start_room))
        self.goal = np.array([*rng.uniform(*free_area(goal_room)), rng.uniform(*GOAL_Z)])
        return self._start_at(start)
