"""SAC: the soft TD target on a hand-computed batch, the α update direction, Polyak averaging, learning."""

import math

import pytest
import torch

from tests.conftest import make_level, make_trainer


@pytest.fixture
def sac():
    return make_level("algorithm=sac", "algorithm.hidden=[16,16]", "algorithm.n_critics=3", episodes=1)


def test_soft_target_matches_hand_computation(sac):
    with torch.no_grad():
        sac.temperature.log_alpha.fill_(math.log(0.5))
    rewards = torch.tensor([-1.0, 0.0])
    next_q = torch.tensor([[-2.0, -1.0], [-3.0, 0.5], [-2.5, -0.2]])  # (N=3, B=2)
    next_log_prob = torch.tensor([1.0, -1.0])
    discounts = torch.tensor([0.95, 0.95**2])  # a one-step and a two-step transition
    # y = r + γ^m (min_i Q̄_i - α log π): γ = 0.95, α = 0.5
    expected = torch.tensor([-1.0 + 0.95 * (-3.0 - 0.5 * 1.0), 0.0 + 0.9025 * (-1.0 + 0.5 * 1.0)])
    torch.testing.assert_close(sac.soft_target(rewards, discounts, next_q, next_log_prob), expected)


@pytest.mark.parametrize(("log_prob", "direction"), [(5.0, +1), (-5.0, -1)])
def test_alpha_grows_when_entropy_is_below_target_and_shrinks_above(sac, log_prob, direction, monkeypatch):
    """Target entropy is -dim(A) = -4: log π = 5 means entropy -5 < -4, so α must increase."""
    batch = sac.sample_batch()
    before = float(sac.temperature.alpha.detach())

    def fixed_actor(inputs, deterministic=False):
        actions = torch.zeros(inputs.shape[0], sac.act_dim, requires_grad=True)
        return actions, torch.full((inputs.shape[0],), log_prob) + 0 * actions.sum(-1)

    monkeypatch.setattr(sac, "actor", fixed_actor)
    sac.actor_optimizer = torch.optim.SGD([torch.zeros(1, requires_grad=True)], lr=0.0)
    sac.update_actor_and_temperature(batch)
    after = float(sac.temperature.alpha.detach())
    assert (after - before) * direction > 0


def test_fixed_alpha_stays_fixed():
    agent = make_level("algorithm.hidden=[16]", "algorithm.learn_alpha=false", "algorithm.alpha=0.3", episodes=1)
    agent.update_actor_and_temperature(agent.sample_batch())
    assert float(agent.temperature.alpha.detach()) == pytest.approx(0.3)


def test_polyak_averaging_moves_targets_by_tau(sac):
    online = sac.critics.layers[0].weight
    with torch.no_grad():
        sac.target_critics.layers[0].weight.zero_()
        online.fill_(2.0)
    sac.update_target_critics()
    torch.testing.assert_close(sac.target_critics.layers[0].weight, torch.full_like(online, 2.0 * 0.05))


def test_critic_loss_is_the_mean_of_the_critics_losses(sac, monkeypatch):
    """Three critics output constant Q = 0, 1, 2 against y = 0: losses ½·0, ½·1, ½·4, mean 5/6."""
    batch = sac.sample_batch()
    q = torch.tensor([0.0, 1.0, 2.0]).unsqueeze(1).expand(3, batch.rewards.shape[0]).clone().requires_grad_()
    monkeypatch.setattr(sac, "critics", lambda inputs, actions: q)
    monkeypatch.setattr(sac, "optimize", lambda optimizer, loss: None)
    metrics = sac.update_critics(batch, torch.zeros_like(batch.rewards))
    assert float(metrics["critic_loss"]) == pytest.approx(5.0 / 6.0)


@pytest.mark.parametrize(("clip", "expected"), [(True, [-10.0, -3.0, 0.0]), (False, [-12.0, -3.0, 0.5])])
def test_clip_target_bounds_the_target_by_the_return_range(clip, expected):
    """γ = 0.9 and rewards in [-1, 0]: no discounted return leaves [-1/(1-γ), 0] = [-10, 0]."""
    agent = make_level("algorithm.hidden=[16]", "algorithm.gamma=0.9", f"algorithm.clip_target={str(clip).lower()}")
    target = torch.tensor([-12.0, -3.0, 0.5])
    torch.testing.assert_close(agent.clip_to_return_range(target), torch.tensor(expected))


def test_train_fits_the_critics_to_the_clipped_target(monkeypatch):
    agent = make_level("algorithm.hidden=[16]", "algorithm.gamma=0.9", "algorithm.clip_target=true", episodes=1)
    batch = agent.sample_batch()
    monkeypatch.setattr(agent, "soft_target", lambda *args: torch.full_like(batch.rewards, 7.0))
    seen = []
    monkeypatch.setattr(agent, "update_critics", lambda batch, target: seen.append(target) or {})
    agent.train(batch)
    torch.testing.assert_close(seen[0], torch.zeros_like(batch.rewards))


def test_train_reduces_critic_loss_on_a_fixed_batch(sac):
    batch = sac.sample_batch()
    first = float(sac.update_critics(batch, batch.rewards)["critic_loss"])
    for _ in range(50):
        last = float(sac.update_critics(batch, batch.rewards)["critic_loss"])
    assert last < 0.5 * first


def test_short_run_logs_every_metric_once_per_epoch(tiny):
    history = make_trainer(*tiny).learn()
    assert len(history) == 2
    for metrics in history:
        for key in ("test/success_rate", "test/mean_return", "train/critic_loss", "train/actor_loss", "train/alpha"):
            assert math.isfinite(metrics[key])
        assert 0.0 <= metrics["test/success_rate"] <= 1.0
    assert [m["time/env_steps"] for m in history] == [50.0, 100.0]

