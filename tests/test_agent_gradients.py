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


def test_numpy_greedy_matches_the_network_and_follows_its_updates():
    import numpy as np

    from agent.config import TrainConfig
    from agent.learner import DoubleDQN
    from agent.replay_buffer import Batch

    torch.manual_seed(3)
    learner = DoubleDQN(30, 5, TrainConfig())
    obs = torch.randn(40, 30)
    batch = Batch(obs[:8], torch.randint(5, (8,)), torch.randn(8), obs[8:16], torch.zeros(8), torch.zeros(8),
                  torch.ones(8))
    for _ in range(2):  # before and after a gradient step, which changes the weights in place
        with torch.no_grad():
            expected = learner.online(obs).argmax(1).tolist()
        assert [learner.greedy(np.ascontiguousarray(o.numpy())) for o in obs] == expected
        learner.update(batch)


def test_an_update_restricted_to_the_non_zero_columns_equals_the_full_one():
    from agent.config import TrainConfig
    from agent.learner import DoubleDQN
    from agent.replay_buffer import Batch

    torch.manual_seed(4)
    full, restricted = DoubleDQN(40, 6, TrainConfig()), DoubleDQN(40, 6, TrainConfig())
    restricted.online.load_state_dict(full.online.state_dict())
    restricted.target.load_state_dict(full.target.state_dict())
    columns = torch.tensor([0, 3, 7, 8, 21, 39])
    obs, next_obs = torch.zeros(16, 40), torch.zeros(16, 40)
    obs[:, columns], next_obs[:, columns] = torch.rand(16, 6).round(), torch.rand(16, 6).round()
    fields = (obs, torch.randint(6, (16,)), torch.randn(16), next_obs, torch.zeros(16), torch.zeros(16), torch.ones(16))
    before = full.online.layers[0].weight.detach().clone()
    for _ in range(3):
        full.update(Batch(*fields))
        restricted.update(Batch(*fields, columns))
    for a, b in zip(full.online.parameters(), restricted.online.parameters(), strict=True):
        assert torch.allclose(a, b, atol=1e-6)
    after = restricted.online.layers[0].weight.detach()
    inactive = [c for c in range(40) if c not in columns.tolist()]
    assert not torch.equal(after[:, columns], before[:, columns])  # the step did move the weights
    assert torch.equal(after[:, inactive], before[:, inactive])  # and left the always-zero columns alone
