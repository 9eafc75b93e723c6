"""HER: future indices stay inside the episode, relabel fraction k/(k+1), rewards recomputed like the env's."""

import numpy as np
import pytest

from ideas.envs.registry import make_env
from ideas.her import Episode, HerReplayBuffer, episode_priorities, trajectory_energy
from tests.conftest import compose_spec

T = 10


def reward_fn(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    return -(np.linalg.norm(achieved - desired, axis=-1) > 0.05).astype(np.float32)


def episode_with_step_ids(episode_id: int) -> Episode:
    """Achieved goal at step t is (episode_id, t, 0); the desired goal is far from all of them."""
    steps = np.arange(T + 1, dtype=np.float32)
    achieved = np.stack([np.full(T + 1, episode_id), steps, np.zeros(T + 1)], axis=1).astype(np.float32)
    return Episode(
        observations=np.repeat(steps[:, None], 2, axis=1),
        achieved_goals=achieved,
        desired_goals=np.full((T, 3), 100.0, np.float32),
        actions=np.zeros((T, 1), np.float32),
    )


def make_buffer(k: int, capacity: int = 100 * T) -> HerReplayBuffer:
    return HerReplayBuffer(capacity, T, 2, 3, 1, k, reward_fn, np.random.default_rng(0))


def test_relabelled_goals_come_from_the_future_of_the_same_episode():
    buffer = make_buffer(k=4)
    for i in range(5):
        buffer.store(episode_with_step_ids(i))
    batch = buffer.sample(20_000)
    t = batch.observations[:, 0]
    assert np.all(batch.next_observations[:, 0] == t + 1)
    relabelled = batch.goals[:, 0] != 100.0
    goal_t = batch.goals[relabelled, 1]
    assert np.all(goal_t >= t[relabelled] + 1)
    assert np.all(goal_t <= T)
    assert relabelled.mean() == pytest.approx(4 / 5, abs=0.01)
    assert goal_t.max() == T


def test_n_step_transitions_sum_the_discounted_rewards_and_bootstrap_m_steps_later():
    buffer = HerReplayBuffer(100 * T, T, 2, 3, 1, 4, reward_fn, np.random.default_rng(0), n_step=3, gamma=0.5)
    for i in range(5):
        buffer.store(episode_with_step_ids(i))
    batch = buffer.sample(5000)
    t = batch.observations[:, 0].astype(int)
    m = np.minimum(3, T - t)  # the episode's end cuts the last transitions short
    assert np.all(batch.next_observations[:, 0] == t + m)
    np.testing.assert_allclose(batch.discounts, 0.5**m)
    # Achieved goal j matches a goal only if that goal is the achieved goal of step j: r_{t+i} = 0 iff t+i+1 = t'.
    goal_step = np.where(batch.goals[:, 0] == 100.0, -1, batch.goals[:, 1])
    expected = sum(np.where(i < m, -(0.5**i) * (t + i + 1 != goal_step), 0.0) for i in range(3))
    np.testing.assert_allclose(batch.rewards, expected)
    assert set(np.round(batch.rewards[(goal_step == -1) & (m == 3)], 6)) == {-1.75}
    assert (batch.rewards > -1.75).mean() > 0.3  # relabelled goals reached within the three steps


def shortened(episode: Episode, steps: int) -> Episode:
    """The first ``steps`` steps of ``episode``."""
    return Episode(episode.observations[: steps + 1], episode.achieved_goals[: steps + 1],
                   episode.desired_goals[:steps], episode.actions[:steps])


def test_a_shorter_episode_keeps_its_own_length_in_sampling_relabelling_and_n_step_returns():
    buffer = HerReplayBuffer(100 * T, T, 2, 3, 1, 4, reward_fn, np.random.default_rng(0), n_step=3, gamma=0.5)
    buffer.store(shortened(episode_with_step_ids(0), 4))
    full = episode_with_step_ids(1)
    full.observations += 100.0  # told apart from the short episode by its observations
    buffer.store(full)
    assert buffer.n_transitions == 4 + T
    batch = buffer.sample(20_000)
    short = batch.observations[:, 0] < 100.0
    t = batch.observations[:, 0]
    assert set(t[short]) == {0, 1, 2, 3}  # never a step past its end
    assert np.all(batch.next_observations[short, 0] == np.minimum(t[short] + 3, 4))  # cut short at T_e = 4
    relabelled = short & (batch.goals[:, 0] == 0.0)
    assert batch.goals[relabelled, 1].max() == 4  # future goals up to its last achieved goal
    assert short.mean() == pytest.approx(0.5, abs=0.02)  # episodes drawn uniformly, whatever their length


def test_a_shorter_episode_keeps_its_length_through_a_checkpoint_and_a_longer_one_is_refused():
    buffer = make_buffer(k=4)
    buffer.store(shortened(episode_with_step_ids(0), 3))
    restored = make_buffer(k=4)
    restored.load_state_dict(buffer.state_dict())
    assert restored.n_transitions == 3
    assert set(restored.sample(1000).observations[:, 0]) == {0, 1, 2}
    longer = episode_with_step_ids(0)
    longer.actions = np.zeros((T + 1, 1), np.float32)
    with pytest.raises(ValueError, match=f"an episode of {T + 1} steps does not fit a buffer of episodes of {T}"):
        buffer.store(longer)


def test_goal_episode_matches_transition_episode():
    buffer = make_buffer(k=1)
    for i in range(3):
        ep = episode_with_step_ids(i)
        ep.observations[:, 1] = i
        buffer.store(ep)
    batch = buffer.sample(5000)
    relabelled = batch.goals[:, 0] != 100.0
    assert np.all(batch.goals[relabelled, 0] == batch.observations[relabelled, 1])
    assert relabelled.mean() == pytest.approx(0.5, abs=0.03)


def test_no_relabelling_with_k_zero_and_ring_overwrites_oldest():
    buffer = make_buffer(k=0, capacity=2 * T)
    for i in range(3):
        buffer.store(episode_with_step_ids(i))
    batch = buffer.sample(1000)
    assert np.all(batch.goals == 100.0)
    assert np.all(batch.rewards == -1.0)
    assert buffer.n_episodes == 2
    assert set(np.unique(buffer.achieved_goals[:, 0, 0])) == {1.0, 2.0}


def test_rewards_equal_the_envs_own_compute_reward():
    spec = compose_spec()
    env = make_env(spec.env_name, spec.env_params)
    rng = np.random.default_rng(1)
    compute = env.unwrapped.compute_reward
    buffer = HerReplayBuffer(1000, 50, 10, 3, 4, 4, lambda a, d: compute(a, d, None), rng)
    obs, _ = env.reset(seed=3)
    o, ag, dg, acts, rewards = [obs["observation"]], [obs["achieved_goal"]], [], [], []
    for _ in range(50):
        action = env.action_space.sample()
        dg.append(obs["desired_goal"])
        obs, reward, _, _, _ = env.step(action)
        o.append(obs["observation"])
        ag.append(obs["achieved_goal"])
        acts.append(action)
        rewards.append(reward)
    buffer.store(Episode(*(np.asarray(x, np.float32) for x in (o, ag, dg, acts))))
    batch = buffer.sample(500)
    single = [compute(a, g, None) for a, g in zip(batch.next_observations[:, :3], batch.goals, strict=True)]
    np.testing.assert_array_equal(batch.rewards, np.asarray(single, np.float32))
    assert (batch.rewards == 0).any() and (batch.rewards == -1).any()
    # Unrelabelled transitions reproduce the rewards the env returned while stepping.
    plain = HerReplayBuffer(1000, 50, 10, 3, 4, 0, lambda a, d: compute(a, d, None), np.random.default_rng(2))
    plain.store(buffer_episode(buffer))
    t_batch = plain.sample(200)
    steps = np.array([int(np.argmin(np.abs(np.asarray(o)[:-1] - x).sum(1))) for x in t_batch.observations])
    np.testing.assert_array_equal(t_batch.rewards, np.asarray(rewards, np.float32)[steps])


def buffer_episode(buffer: HerReplayBuffer) -> Episode:
    return Episode(buffer.observations[0], buffer.achieved_goals[0], buffer.desired_goals[0], buffer.actions[0])


def test_trajectory_energy_by_hand():
    """A point lifted 0.1 m in one step (dt = 1 s): E = 0, g·0.1 + ½·0.1², g·0.1; gains 0.986 then none."""
    lifted = np.array([[0, 0, 0.0], [0, 0, 0.0], [0, 0, 0.1], [0, 0, 0.1]])
    assert trajectory_energy(lifted, dt=1.0, clip=2.0) == pytest.approx([9.81 * 0.1 + 0.5 * 0.01])
    assert trajectory_energy(lifted, dt=1.0) == pytest.approx([0.5])  # each transition's gain clipped at 0.5
    still = np.tile([[1.0, 2.0, 0.4, 1.0, 2.5, 0.4]], (5, 1))  # two points that never move
    np.testing.assert_array_equal(trajectory_energy(still, dt=0.04), [0.0, 0.0])


def test_priorities_weigh_each_point_on_its_own_scale():
    """A gripper with energy 10 in every episode, a block with energy 1 in one of four: that episode gets
    10/10 + 1/0.25 = 5, the others 1 each (the gripper alone would make them all equal)."""
    energies = np.array([[10.0, 0.0], [10.0, 1.0], [10.0, 0.0], [10.0, 0.0]])
    np.testing.assert_allclose(episode_priorities(energies), [1.0, 5.0, 1.0, 1.0])


def test_energy_priority_replays_the_episodes_in_which_something_moved():
    def episode(label: float, moved: bool) -> Episode:
        achieved = np.zeros((T + 1, 3), np.float32)
        if moved:
            achieved[:, 0] = np.linspace(0.0, 0.2, T + 1)
        return Episode(
            observations=np.full((T + 1, 2), label, np.float32),
            achieved_goals=achieved,
            desired_goals=np.ones((T, 3), np.float32),
            actions=np.zeros((T, 1), np.float32),
        )

    rng = np.random.default_rng(0)
    uniform = HerReplayBuffer(100 * T, T, 2, 3, 1, 4, reward_fn, rng)
    energy = HerReplayBuffer(100 * T, T, 2, 3, 1, 4, reward_fn, rng, priority="energy", dt=0.04)
    for buffer in (uniform, energy):
        for label in (0.0, 1.0, 2.0):
            buffer.store(episode(label, moved=False))
    labels = energy.sample(3000).observations[:, 0]
    assert all(abs(np.mean(labels == k) - 1 / 3) < 0.05 for k in (0, 1, 2))  # nothing moved yet: uniform
    for buffer in (uniform, energy):
        buffer.store(episode(9.0, moved=True))
    assert np.mean(uniform.sample(4000).observations[:, 0] == 9.0) == pytest.approx(0.25, abs=0.03)
    assert np.all(energy.sample(4000).observations[:, 0] == 9.0)  # only the moving episode has energy
    restored = HerReplayBuffer(100 * T, T, 2, 3, 1, 4, reward_fn, rng, priority="energy", dt=0.04)
    restored.load_state_dict(energy.state_dict())
    np.testing.assert_allclose(restored.energy, energy.energy)
