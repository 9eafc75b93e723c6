"""AntFourRooms: rooms, walls, reward, bounds, and that a walking controller solves it where doing nothing does not."""

import inspect
import itertools
import math

import numpy as np
import pytest

from ideas.envs.ant_four_rooms import (
    ROOMS,
    WALL_HALF,
    AntFourRoomsEnv,
    doorway,
    free_area,
    room_of,
    wall_segments,
)
from ideas.envs.ant_reach import ARENA
from ideas.envs.registry import ENVS
from ideas.hyperparameters import ConfigError
from tests.conftest import compose_spec

# The ant's legs in the torso frame, in actuator order (front left, front right, back left, back right): the
# direction of each hip, the direction a positive hip angle swings its foot, and the sign of the ankle angle that
# presses its foot down. A trot moves diagonal legs together: front left with back left, front right with back right.
HIPS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]) / math.sqrt(2.0)
SWING = np.stack([-HIPS[:, 1], HIPS[:, 0]], axis=1)
DOWN = np.array([1.0, -1.0, -1.0, 1.0])
TROT_PAIR = np.array([0, 1, 0, 1])
HIP_SWEEP = 0.2  # rad each side of the middle
ANKLE_LIFTED, ANKLE_PLANTED = np.radians([47.0, 65.0])
WAYPOINT_RADIUS = 0.5  # m: close enough to a doorway's waypoint to head for the next one
SLOW_DOWN = 3.0  # m from the goal the strides start to shorten
TURN_SLOW_DOWN = 1.0  # m from a doorway's waypoint, where the way turns: a sharp turn at full stride flips the ant
STAND_RADIUS = 0.2  # m from the goal the ant goes limp (zero action: it stops within a step or so) ...
WALK_AGAIN = 0.3  # m ... until it has drifted this far, still inside the success radius
MIN_STRIDE = 0.4  # shorter strides shuffle on the spot
DOOR_APPROACH = 1.2  # m before and after a doorway: the torso crosses the wall square to it


def heading(observation):
    """The torso's yaw from the observation's quaternion (w, x, y, z) at [3:7]."""
    w, x, y, z = observation[3:7]
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def joint_action(env, observation, target):
    """The motor command that brings the leg joints near ``target`` (rad) by the end of one env step.

    A motor's torque ``motor_gear``·a meets joint damping 1 and armature 1, so a joint's speed relaxes with a
    time constant of about 1 s: over one step of dt s a joint turns by (1 - e^-dt)·its speed plus
    motor_gear·(dt - (1 - e^-dt))·a.
    """
    dt, gear = env.dt, env.model.actuator_gear[0, 0]
    coast = 1.0 - math.exp(-dt)
    angles, speeds = observation[7:15], observation[21:29]
    return np.clip((target - angles - coast * speeds) / (gear * (dt - coast)), -1.0, 1.0)


def trot_targets(step, direction, stride):
    """Joint targets of a two-beat trot that moves the torso along ``direction`` (a unit vector, torso frame)."""
    targets = np.zeros(8)
    for leg in range(4):
        planted = TROT_PAIR[leg] == step % 2
        sweep = math.sqrt(2.0) * stride * HIP_SWEEP * float(SWING[leg] @ direction)
        targets[2 * leg] = -sweep if planted else sweep  # a planted foot pushes back, a lifted one reaches ahead
        lift = 0.0 if planted else stride * (ANKLE_PLANTED - ANKLE_LIFTED)
        targets[2 * leg + 1] = DOWN[leg] * (ANKLE_PLANTED - lift)
    return targets


def route(start, goal):
    """Waypoints from ``start`` to ``goal`` (x, y): square through each doorway on the shorter way round the rooms."""
    first, last = room_of(start), room_of(goal)
    if first == last:
        return [np.asarray(goal)]
    ways = [[first, (first + step) % 4, last] for step in (1, -1)] if (last - first) % 4 == 2 else [[first, last]]
    candidates = []
    for rooms in ways:
        points = []
        for a, b in itertools.pairwise(rooms):
            door = doorway(a, b)
            across = np.array(ROOMS[b]) - np.array(ROOMS[a])  # the direction from room a into room b
            points += [door - DOOR_APPROACH * across / 2, door + DOOR_APPROACH * across / 2]
        points.append(np.asarray(goal))
        length = sum(np.linalg.norm(q - p) for p, q in zip([np.asarray(start), *points], points, strict=False))
        candidates.append((length, points))
    return min(candidates, key=lambda c: c[0])[1]


class WaypointWalker:
    """Trots the torso through ``waypoints`` to the last one and stands there limp; acts only by motor commands."""

    def __init__(self, env, waypoints):
        self.env = env
        self.waypoints = list(waypoints)
        self.standing = False

    def action(self, obs, step):
        """The motor command for ``obs`` at env step ``step`` of the episode (the trot's beat is its parity)."""
        observation, torso = obs["observation"], obs["achieved_goal"][:2]
        if len(self.waypoints) > 1 and np.linalg.norm(self.waypoints[0] - torso) < WAYPOINT_RADIUS:
            self.waypoints.pop(0)
        offset = self.waypoints[0] - torso
        distance = float(np.linalg.norm(offset))
        last = len(self.waypoints) == 1
        self.standing = last and distance < (WALK_AGAIN if self.standing else STAND_RADIUS)
        if self.standing:
            return np.zeros(8)
        yaw = heading(observation)
        ahead = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]]) @ (offset / distance)
        stride = float(np.clip(distance / (SLOW_DOWN if last else TURN_SLOW_DOWN), MIN_STRIDE, 1.0))
        return joint_action(self.env, observation, trot_targets(step, ahead, stride))


def walk(env, obs, waypoints, steps):
    """Walk from ``obs`` through ``waypoints``: (success at the last step, the first step within reach or None)."""
    walker, reached, info = WaypointWalker(env, waypoints), None, {"is_success": 0.0}
    for step in range(steps):
        obs, _, _, _, info = env.step(walker.action(obs, step))
        if reached is None and info["is_success"]:
            reached = step + 1
    return float(info["is_success"]), reached


def walk_episode(env, seed, steps):
    """Reset with ``seed`` and walk through the doorways to the goal: ``walk``'s (success, first step within reach)."""
    obs, _ = env.reset(seed=seed)
    return walk(env, obs, route(obs["achieved_goal"][:2], obs["desired_goal"][:2]), steps)


def test_start_and_goal_lie_in_different_rooms_clear_of_the_walls():
    env = AntFourRoomsEnv()
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        start, goal = obs["achieved_goal"], obs["desired_goal"]
        assert room_of(start) != room_of(goal), seed
        for point in (start, goal):
            low, high = free_area(room_of(point))
            assert np.all((low <= point[:2]) & (point[:2] <= high)), (seed, point)
        assert 0.45 <= goal[2] <= 0.55 and obs["observation"].shape == (29,)


def test_every_room_starts_and_every_other_room_is_a_goal():
    env = AntFourRoomsEnv()
    pairs = set()
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        pairs.add((room_of(obs["achieved_goal"]), room_of(obs["desired_goal"])))
    assert pairs == {(a, b) for a in range(4) for b in range(4) if a != b}


@pytest.mark.parametrize("door_width", [2.0, 3.0])
def test_each_inner_wall_leaves_two_doorways_of_door_width_at_the_room_middles(door_width):
    for axis in (0, 1):  # pieces along y at x = 0, then along x at y = 0
        along = 1 - axis
        pieces = sorted(
            (c[along] - h[along], c[along] + h[along])
            for c, h in wall_segments(door_width)
            if c[axis] == 0.0 and h[axis] == WALL_HALF
        )
        assert pieces[0][0] == -ARENA and pieces[-1][1] == ARENA
        gaps = [(a[1], b[0]) for a, b in itertools.pairwise(pieces)]
        np.testing.assert_allclose([b - a for a, b in gaps], [door_width, door_width])
        np.testing.assert_allclose([(a + b) / 2 for a, b in gaps], [-ARENA / 2, ARENA / 2])


def wall_crossings(before, after, door_width):
    """The points where the torso's move from ``before`` to ``after`` (x, y) crosses an inner wall's line
    outside a doorway, that is, through a wall."""
    crossings = []
    for axis in (0, 1):
        if np.sign(before[axis]) != np.sign(after[axis]):
            where = (before + after)[1 - axis] / 2
            if abs(abs(where) - ARENA / 2) > door_width / 2:
                crossings.append(where)
    return crossings


@pytest.mark.parametrize(
    ("start", "heading_to", "doorway_ahead"),
    [
        ((-2.5, -6.2), (1.0, 0.0), False),  # the wall at x = 0, between the outer wall and a doorway
        ((1.3, 2.5), (0.0, -1.0), False),  # the wall at y = 0, between the doorways, by the walls' crossing
        ((-6.2, -2.5), (0.0, 1.0), False),  # the wall at y = 0, beyond its doorway
        ((-2.5, -ARENA / 2), (1.0, 0.0), True),  # the doorway between rooms 0 and 1
        ((ARENA / 2, 2.5), (0.0, -1.0), True),  # the doorway between rooms 2 and 1
    ],
)
def test_the_walking_ant_passes_the_walls_only_through_the_doorways(start, heading_to, doorway_ahead):
    """The trot heads for a point 4 m beyond the wall line 2.5 m ahead: it presses into a wall and never crosses one
    (sliding along it into a doorway is allowed); through a doorway it gets into the other room."""
    env = AntFourRoomsEnv()
    obs, _ = env.reset(seed=0)
    qpos = env.data.qpos.copy()
    qpos[:2] = start
    env.set_state(qpos, np.zeros(env.model.nv))
    obs = env._get_obs()
    walker = WaypointWalker(env, [np.array(start) + 6.5 * np.array(heading_to)])
    torso, closest, crossings = np.array(start), math.inf, []
    for step in range(40):
        obs, *_ = env.step(walker.action(obs, step))
        crossings += wall_crossings(torso, obs["achieved_goal"][:2], env.door_width)
        torso = obs["achieved_goal"][:2].copy()
        closest = min(closest, float(np.min(np.abs(torso))) - WALL_HALF)
    assert crossings == []
    assert closest < 1.0  # from 2.4 m away the torso came up to the wall (its legs reach ~0.8 m) or passed it
    if doorway_ahead:
        assert room_of(torso) != room_of(np.array(start))


def test_success_within_the_distance_threshold():
    env = AntFourRoomsEnv(distance_threshold=0.4)
    goal = np.array([4.0, -3.0, 0.5])
    inside, outside = goal + np.array([0.39, 0, 0]), goal + np.array([0, 0.41, 0])
    np.testing.assert_array_equal(env.compute_reward(np.stack([goal, inside, outside]), goal, None), [0, 0, -1])


def test_the_constructor_defaults_are_the_declared_parameters_and_bad_ones_are_refused():
    declared = ENVS["AntFourRooms"].Parameters()
    signature = inspect.signature(AntFourRoomsEnv.__init__).parameters
    for name in ("door_width", "distance_threshold", "frame_skip", "motor_gear", "timestep", "integrator"):
        assert signature[name].default == getattr(declared, name), name
    with pytest.raises(ConfigError, match=r"^door_width=0.5 is out of range"):
        AntFourRoomsEnv(door_width=0.5)
    with pytest.raises(ConfigError, match=r"^env.door_width=0.5 is out of range: expected a float in \[1, 7\]"):
        compose_spec("env=AntFourRooms", "env.door_width=0.5")


def test_the_goal_space_is_the_arena_and_the_heights_of_a_standing_ant():
    """The box a level above the bottom proposes subgoals in (that it holds the goals: test_env_contract.py)."""
    low, high = AntFourRoomsEnv().goal_space_bounds()
    np.testing.assert_array_equal(low, [-ARENA, -ARENA, 0.45])
    np.testing.assert_array_equal(high, [ARENA, ARENA, 0.7])


EPISODE = ENVS["AntFourRooms"].Parameters().max_episode_steps


def doorways_to_goal(obs):
    """How many doorways lie between the start and the goal of a reset's ``obs``: 1 or 2."""
    apart = (room_of(obs["desired_goal"]) - room_of(obs["achieved_goal"])) % 4
    return min(apart, 4 - apart)


def test_a_trotting_controller_walks_through_the_doorways_to_the_goal_within_the_episode():
    """The task can be solved through the action space: seeds 0 and 1 need two doorways, 2 and 3 one.

    Over seeds 0-29 it succeeds in 29 of 30 episodes (on seed 13 it falls on its back against a door post),
    first reaching the goal after 21-119 steps, median 67.
    """
    env = AntFourRoomsEnv()
    assert [doorways_to_goal(env.reset(seed=seed)[0]) for seed in range(4)] == [2, 2, 1, 1]
    outcomes = [walk_episode(env, seed, EPISODE) for seed in range(4)]
    assert sum(success for success, _ in outcomes) >= 3, outcomes
    assert all(reached < EPISODE // 2 for success, reached in outcomes if success), outcomes


def test_doing_nothing_never_succeeds():
    """The free floor: zero actions leave the torso in its room, and every goal lies in another one."""
    env = AntFourRoomsEnv()
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        start = obs["achieved_goal"].copy()
        for _ in range(EPISODE):
            obs, _, _, _, info = env.step(np.zeros(8))
            assert not info["is_success"]
        assert np.linalg.norm(obs["achieved_goal"][:2] - start[:2]) < 0.5
