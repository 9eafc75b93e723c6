"""AntReach: start and goal ranges, success radius, observation size."""

import mujoco
import numpy as np
import pytest

from ideas.envs.ant_reach import AntReachEnv, torso_up
from ideas.hyperparameters import ConfigError


def test_start_and_goal_respect_their_ranges():
    env = AntReachEnv()
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        goal, start = obs["desired_goal"], obs["achieved_goal"]
        assert np.all(np.abs(goal[:2]) <= 6.5) and 0.45 <= goal[2] <= 0.55
        assert np.all(np.abs(start[:2]) <= 6.0)
        assert np.linalg.norm(start[:2] - goal[:2]) > 8.0
        assert obs["observation"].shape == (29,)


def test_easier_variant_through_its_ranges():
    env = AntReachEnv(goal_range=1.0, start_range=1.0, min_start_distance=0.5)
    obs, _ = env.reset(seed=0)
    assert np.linalg.norm(obs["achieved_goal"][:2] - obs["desired_goal"][:2]) > 0.5
    assert np.all(np.abs(obs["desired_goal"][:2]) <= 1.0)


def test_success_within_the_distance_threshold():
    env = AntReachEnv(distance_threshold=0.4)
    goal = np.array([1.0, 2.0, 0.5])
    inside, outside = goal + np.array([0.39, 0, 0]), goal + np.array([0, 0.41, 0])
    np.testing.assert_array_equal(env.compute_reward(np.stack([goal, inside, outside]), goal, None), [0, 0, -1])


def test_torso_placed_on_the_goal_succeeds():
    env = AntReachEnv()
    env.reset(seed=2)
    qpos = env.data.qpos.copy()
    qpos[:3] = env.goal
    env.set_state(qpos, np.zeros(env.model.nv))
    _, reward, terminated, _, info = env.step(np.zeros(8))
    assert reward == 0.0 and info["is_success"] == 1.0 and not terminated


def test_no_reset_leaves_the_ant_on_its_back():
    """Leg joints start inside their ranges, so the limits do not kick the ant over (6 of 40 flipped before)."""
    env = AntReachEnv()
    low, high = env._leg_range.T
    for seed in range(40):
        env.reset(seed=seed)
        legs = env.data.qpos[env._leg_qpos]
        assert np.all((legs >= low) & (legs <= high)), seed
        for _ in range(60):
            env.step(np.zeros(8))
        assert torso_up(env.data.qpos) > 0.5, f"seed {seed}: the torso's up axis points down"


PHYSICS = [(5, 0.01, "RK4"), (40, 0.01, "RK4"), (80, 0.005, "Euler")]


@pytest.mark.parametrize(("frame_skip", "timestep", "integrator"), PHYSICS)
def test_one_env_step_holds_the_action_for_frame_skip_physics_steps(frame_skip, timestep, integrator):
    env = AntReachEnv(frame_skip=frame_skip, timestep=timestep, integrator=integrator)
    env.reset(seed=0)
    before = env.data.time
    env.step(np.zeros(8))
    assert env.data.time - before == pytest.approx(timestep * frame_skip)
    assert env.model.opt.integrator == getattr(mujoco.mjtIntegrator, f"mjINT_{integrator.upper()}")


def test_an_unknown_integrator_is_refused_with_the_choices_named():
    with pytest.raises(ConfigError, match="integrator"):
        AntReachEnv(integrator="implicit")


def test_motor_gear_scales_the_torque():
    torques = []
    for gear in (150.0, 30.0):
        env = AntReachEnv(motor_gear=gear)
        env.reset(seed=0)
        env.step(np.ones(8))
        torques.append(env.data.qfrc_actuator[6:].copy())  # the 8 leg joints, after the free joint's 6 dofs
    np.testing.assert_allclose(torques, [np.full(8, 150.0), np.full(8, 30.0)])


def test_impossible_start_distance_is_refused_with_the_key_named():
    with pytest.raises(ConfigError, match=r"^min_start_distance=50 cannot be met"):
        AntReachEnv(min_start_distance=50.0)


def test_the_ant_is_as_its_docstring_says_against_ant_v5():
    """0.4 s control period, gear 30, ankles 45°-85°, hips ±30°, no geom rigid to the torso but its sphere."""
    env = AntReachEnv()
    model = env.model
    assert env.dt == pytest.approx(0.4) and np.all(model.actuator_gear[:, 0] == 30.0)
    degrees = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j): tuple(np.degrees(model.jnt_range[j]).round())
        for j in np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    }
    spans = {tuple(sorted(map(abs, r))) for name, r in degrees.items() if name.startswith("ankle")}
    hips = {r for name, r in degrees.items() if name.startswith("hip")}
    assert spans == {(45.0, 85.0)} and hips == {(-30.0, 30.0)}
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    on_torso = [g for g in range(model.ngeom) if model.geom_bodyid[g] == torso]
    assert [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in on_torso] == ["torso"]
    assert all(model.body_jntnum[b] == 1 for b in range(1, model.nbody)), "a body rigid to its parent"

