"""The learner's hand-written backprop equals autograd's, for the paper's network and others."""

from __future__ import annotations

import pytest
import torch

from agent.learner import mse_gradients
from agent.qnetwork import QNetwork
from agent.targets import td_loss


@pytest.mark.parametrize("hidden", [(64, 64), (32,), (16, 8, 4)])
def test_hand_written_gradients_match_autograd(hidden):
    torch.manual_seed(0)
    net = QNetwork(301, 12, hidden)
    obs = torch.randn(64, 301)
    actions = torch.randint(12, (64,))
    targets = torch.randn(64)
    loss = td_loss(net(obs), actions, targets)
    loss.backward()
    params = list(net.parameters())
    with torch.no_grad():
        mine, grads = mse_gradients(params, obs, actions, targets)
    assert torch.allclose(mine, loss.detach(), rtol=1e-5, atol=1e-6)
    for param, grad in zip(params, grads, strict=True):
        assert grad.shape == param.shape
        assert torch.allclose(grad, param.grad, rtol=1e-4, atol=1e-6)


def test_functional_forward_matches_the_module():
    from agent.learner import mlp

    torch.manual_seed(1)
    net = QNetwork(255, 12, (64, 64))
    obs = torch.randn(5, 255)
    with torch.no_grad():
        assert torch.allclose(mlp(list(net.parameters()), obs), net(obs), atol=1e-6)


def test_direct_adam_steps_equal_the_optimizers_own():
    from agent.config import TrainConfig
    from agent.learner import DoubleDQN, mse_gradients
    from agent.replay_buffer import Batch

    config = TrainConfig()
    torch.manual_seed(2)
    ours = DoubleDQN(20, 4, config)
    reference = DoubleDQN(20, 4, config)
    reference.online.load_state_dict(ours.online.state_dict())
    reference.target.load_state_dict(ours.target.state_dict())
    for _ in range(5):
        batch = Batch(torch.randn(8, 20), torch.randint(4, (8,)), torch.randn(8), torch.randn(8, 20),
                      torch.zeros(8), torch.zeros(8), torch.ones(8))
        ours.update(batch)
        # The reference takes the same gradient through the public optimiser API.
        with torch.no_grad():
            from agent.learner import mlp
            from agent.targets import double_dqn_target

            targets = double_dqn_target(batch.rewards, mlp(reference._online_params, batch.next_obs),
                                        mlp(reference._target_params, batch.next_obs), batch.terminated, 0.99)
            _, grads = mse_gradients(reference._online_params, batch.obs, batch.actions, targets)
        for param, grad in zip(reference._online_params, grads, strict=True):
            param.grad = grad
        reference.optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(reference._target_params, reference._online_params, config.tau)
    for a, b in zip(ours.online.parameters(), reference.online.parameters(), strict=True):
        assert torch.equal(a, b)
