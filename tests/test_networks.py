"""The critic ensemble equals N separate MLPs; the squashed Gaussian's log-probability is exact."""

import math

import torch
from torch import nn

from ideas.networks import CriticEnsemble, SquashedGaussianActor


def separate_critic(ensemble: CriticEnsemble, i: int) -> nn.Sequential:
    """Critic i of the ensemble as an ordinary nn.Linear MLP with the same weights."""
    layers: list[nn.Module] = []
    for j, layer in enumerate(ensemble.layers):
        fan_in, fan_out = layer.weight.shape[1:]
        linear = nn.Linear(fan_in, fan_out)
        with torch.no_grad():
            linear.weight.copy_(layer.weight[i].T)
            linear.bias.copy_(layer.bias[i, 0])
        layers.append(linear)
        if j < len(ensemble.layers) - 1:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def test_ensemble_equals_separate_mlps_with_the_same_weights():
    torch.manual_seed(0)
    ensemble = CriticEnsemble(5, in_dim=7, act_dim=3, hidden=(16, 16))
    inputs, actions = torch.randn(11, 7), torch.randn(11, 3)
    q = ensemble(inputs, actions)
    assert q.shape == (5, 11)
    for i in range(5):
        expected = separate_critic(ensemble, i)(torch.cat([inputs, actions], -1)).squeeze(-1)
        torch.testing.assert_close(q[i], expected, rtol=1e-5, atol=1e-6)


def test_ensemble_members_are_initialised_differently_and_trained_independently():
    torch.manual_seed(0)
    ensemble = CriticEnsemble(3, 4, 2, (8,))
    q = ensemble(torch.randn(6, 4), torch.randn(6, 2))
    assert not torch.allclose(q[0], q[1])
    q[0].sum().backward()
    grads = ensemble.layers[0].weight.grad
    assert grads[0].abs().sum() > 0 and grads[1].abs().sum() == 0 and grads[2].abs().sum() == 0


def test_squashed_gaussian_log_prob_matches_change_of_variables():
    torch.manual_seed(1)
    actor = SquashedGaussianActor(5, 2, (16,))
    inputs = torch.randn(4, 5)
    torch.manual_seed(2)
    action, log_prob = actor(inputs)
    mean, log_std = actor.head(actor.trunk(inputs)).chunk(2, -1)
    std = log_std.clamp(-20, 2).exp()
    pre_tanh = torch.atanh(action.clamp(-1 + 1e-6, 1 - 1e-6)).double()
    gaussian = torch.distributions.Normal(mean.double(), std.double()).log_prob(pre_tanh).sum(-1)
    expected = gaussian - torch.log(1 - torch.tanh(pre_tanh) ** 2).sum(-1)
    torch.testing.assert_close(log_prob.double(), expected, rtol=1e-4, atol=1e-4)
    assert action.abs().max() < 1.0


def test_deterministic_action_is_tanh_of_the_mean():
    actor = SquashedGaussianActor(3, 2, (8,))
    inputs = torch.randn(2, 3)
    action, _ = actor(inputs, deterministic=True)
    mean, _ = actor.head(actor.trunk(inputs)).chunk(2, -1)
    torch.testing.assert_close(action, torch.tanh(mean))
    assert math.isfinite(float(actor(inputs)[1].detach().sum()))
