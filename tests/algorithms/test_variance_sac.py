"""variance_sac: eq. (9)-(11) on hand-computed batches, S in [0, 1], λ = 0 reproduces SAC exactly."""

import math

import pytest
import torch

from ideas.algorithms.variance_sac import VarianceRange
from tests.conftest import make_level, make_trainer

REWARDS = torch.tensor([-1.0, 0.0, -1.0])
NEXT_Q = torch.tensor([[-1.0, -2.0, 0.0], [-3.0, -2.0, 0.0], [-2.0, -2.0, 3.0]])  # (N=3, B=3)
NEXT_LOG_PROB = torch.tensor([0.5, -1.0, 2.0])
S = torch.tensor([0.2, 0.0, 1.0])
GAMMA, ALPHA = 0.95, 0.5
DISCOUNTS = torch.full((3,), GAMMA)  # one-step transitions: γ for every sample


def vsac(*overrides):
    agent = make_level("algorithm=variance_sac", "algorithm.hidden=[16,16]", *overrides)
    with torch.no_grad():
        agent.temperature.log_alpha.fill_(math.log(ALPHA))
    return agent


def test_variance_normalisation_of_eq9_by_hand():
    vr = VarianceRange(momentum=0.5)
    vr.update(1.0, 5.0)  # the first batch's smallest and largest variance
    assert (vr.low, vr.high) == (1.0, 5.0)
    torch.testing.assert_close(vr.normalise(torch.tensor([1.0, 2.0, 5.0])), torch.tensor([0.0, 0.25, 1.0]))
    vr.update(3.0, 9.0)  # EMA: low = 0.5·1 + 0.5·3 = 2, high = 0.5·5 + 0.5·9 = 7
    assert (vr.low, vr.high) == (2.0, 7.0)
    s = vr.normalise(torch.tensor([0.0, 4.5, 100.0]))
    torch.testing.assert_close(s, torch.tensor([0.0, 0.5, 1.0]))


def test_s_is_defined_when_the_variance_range_is_empty():
    vr = VarianceRange(momentum=0.9)
    vr.update(2.0, 2.0)
    s = vr.normalise(torch.tensor([2.0, 2.0, 3.0]))
    assert torch.isfinite(s).all()
    torch.testing.assert_close(s, torch.tensor([0.0, 0.0, 1.0]))


def test_eq10_matches_hand_computation():
    agent = vsac("algorithm.lam=0.2", "algorithm.n_critics=3", "algorithm.target=eq10")
    y = agent.curious_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S)
    # y = (1-λ) r + γ (min Q̄ - α log π) + λ S, λ = 0.2
    expected = torch.tensor(
        [
            0.8 * -1.0 + 0.95 * (-3.0 - 0.5 * 0.5) + 0.2 * 0.2,
            0.8 * 0.0 + 0.95 * (-2.0 + 0.5 * 1.0) + 0.0,
            0.8 * -1.0 + 0.95 * (0.0 - 0.5 * 2.0) + 0.2 * 1.0,
        ]
    )
    torch.testing.assert_close(y, expected)


def test_eq11_matches_hand_computation():
    agent = vsac("algorithm.lam=0.2", "algorithm.n_critics=3", "algorithm.target=eq11")
    y = agent.curious_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S)
    # y = r + γ min Q̄ + (1-λ) γ α H + λ S, H = -log π
    expected = torch.tensor(
        [
            -1.0 + 0.95 * -3.0 + 0.8 * 0.95 * 0.5 * -0.5 + 0.2 * 0.2,
            0.0 + 0.95 * -2.0 + 0.8 * 0.95 * 0.5 * 1.0 + 0.0,
            -1.0 + 0.95 * 0.0 + 0.8 * 0.95 * 0.5 * -2.0 + 0.2 * 1.0,
        ]
    )
    torch.testing.assert_close(y, expected)


def test_eq11_without_the_bonus_keeps_only_the_entropy_scaling():
    """The ablation bonus=false: eq. (11) with λ·S removed and α·H still scaled by (1 - λ)."""
    agent = vsac("algorithm.lam=0.2", "algorithm.n_critics=3", "algorithm.target=eq11", "algorithm.bonus=false")
    y = agent.curious_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S)
    expected = torch.tensor(
        [
            -1.0 + 0.95 * -3.0 + 0.8 * 0.95 * 0.5 * -0.5,
            0.0 + 0.95 * -2.0 + 0.8 * 0.95 * 0.5 * 1.0,
            -1.0 + 0.95 * 0.0 + 0.8 * 0.95 * 0.5 * -2.0,
        ]
    )
    torch.testing.assert_close(y, expected)
    assert agent.reward_bounds() == (-1.0, 0.0)


def test_lambda_one_removes_the_reward_from_eq10():
    agent = vsac("algorithm.lam=1.0", "algorithm.n_critics=3", "algorithm.target=eq10")
    with_reward = agent.curious_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S)
    without = agent.curious_target(torch.zeros(3), DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S)
    torch.testing.assert_close(with_reward, without)


@pytest.mark.parametrize(("target", "bounds"), [("eq10", (-8.0, 2.0)), ("eq11", (-10.0, 2.0))])
def test_clip_target_widens_the_return_range_by_the_bonus(target, bounds):
    """λ = 0.2, γ = 0.9: a step earns (1-λ)·r + λ·S in [-0.8, 0.2] (eq. 10) or r + λ·S in [-1, 0.2] (eq. 11)."""
    agent = vsac("algorithm.lam=0.2", "algorithm.gamma=0.9", f"algorithm.target={target}", "algorithm.clip_target=true")
    clipped = agent.clip_to_return_range(torch.tensor([-20.0, 1.0, 5.0]))
    torch.testing.assert_close(clipped, torch.tensor([bounds[0], 1.0, bounds[1]]))


def test_lambda_zero_eq10_is_the_sac_target():
    agent = vsac("algorithm.lam=0.0", "algorithm.n_critics=3", "algorithm.target=eq10")
    torch.testing.assert_close(
        agent.curious_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB, S),
        agent.soft_target(REWARDS, DISCOUNTS, NEXT_Q, NEXT_LOG_PROB),
    )


@pytest.mark.parametrize("target", ["eq10", "eq11"])
def test_curiosity_spreads_over_its_range_during_a_real_run(tiny, target):
    """S must carry information: over 40 updates of a short run it is neither stuck at 0 nor at 1."""
    agent = make_level("algorithm=variance_sac", *tiny, f"algorithm.target={target}", episodes=4)
    normalise, seen = agent.variance_range.normalise, []

    def recording(variance):
        s = normalise(variance)
        seen.append(s.detach().clone())
        return s

    agent.variance_range.normalise = recording
    for _ in range(40):
        metrics = agent.train(agent.sample_batch())
        assert float(metrics["var_min"]) <= float(metrics["var_max"])
    s = torch.cat(seen)
    assert float(((s > 0.05) & (s < 0.95)).float().mean()) > 0.3
    assert float(s.std()) > 0.1


def test_lambda_zero_reproduces_sac_metrics_exactly(tiny):
    shared = (*tiny, "algorithm.n_critics=4", "seed=7")
    sac = make_trainer("algorithm=sac", *shared).learn()
    curious = make_trainer("algorithm=variance_sac", "algorithm.lam=0.0", "algorithm.target=eq10", *shared).learn()
    for a, b in zip(sac, curious, strict=True):
        for key, value in a.items():
            if key not in ("time/steps_per_s", "time/eval_seconds", "time/train_seconds"):
                assert b[key] == value, key
        assert {"train/q_variance", "train/curiosity_S", "train/var_min", "train/var_max"} <= b.keys()
