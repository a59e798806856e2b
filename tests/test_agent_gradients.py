"""The learner's update: the readable default against a reference written out here, the fast path against it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from agent.config import TrainConfig
from agent.learner import DoubleDQN, fast_gradients, mlp
from agent.qnetwork import QNetwork
from agent.replay_buffer import Batch
from agent.targets import double_dqn_target, td_loss


def one_hot_batches(count: int, rows: int, obs_dim: int, n_actions: int, columns: torch.Tensor,
                    seed: int) -> list[Batch]:
    """Minibatches like a kitchen's: 0/1 observations, non-zero only in ``columns``, some terminations."""
    gen = torch.Generator().manual_seed(seed)
    batches = []
    for _ in range(count):
        obs, next_obs = torch.zeros(rows, obs_dim), torch.zeros(rows, obs_dim)
        obs[:, columns] = torch.rand(rows, len(columns), generator=gen).round()
        next_obs[:, columns] = torch.rand(rows, len(columns), generator=gen).round()
        batches.append(Batch(obs, torch.randint(n_actions, (rows,), generator=gen), torch.randn(rows, generator=gen),
                             next_obs, (torch.rand(rows, generator=gen) < 0.2).float(), torch.zeros(rows),
                             torch.randint(1, 4, (rows,), generator=gen).float(), columns))
    return batches


def twins(obs_dim: int, n_actions: int, config: TrainConfig, **changes: object) -> tuple[DoubleDQN, DoubleDQN]:
    """Two learners with the same weights, the second with ``changes`` to the config."""
    first = DoubleDQN(obs_dim, n_actions, config)
    second = DoubleDQN(obs_dim, n_actions, replace(config, **changes))
    second.online.load_state_dict(first.online.state_dict())
    second.target.load_state_dict(first.target.state_dict())
    return first, second


def test_readable_update_equals_the_double_dqn_step_written_out():
    """Target, MSE, Adam (amsgrad) and the soft update, each from its formula, over a few steps and an lr drop."""
    config = TrainConfig(n_step=3, gamma=0.9, lr=1e-3, tau=0.05, hidden=(16, 8))
    torch.manual_seed(0)
    learner = DoubleDQN(10, 4, config)
    online, target = QNetwork(10, 4, (16, 8)), QNetwork(10, 4, (16, 8))
    online.load_state_dict(learner.online.state_dict())
    with torch.no_grad():  # a target unlike the online network, so the Double-DQN argmax matters
        for param, source in zip(target.parameters(), online.parameters(), strict=True):
            param.copy_(source + 0.3 * torch.randn_like(source))
    learner.target.load_state_dict(target.state_dict())
    beta1, beta2, eps = 0.9, 0.999, 1e-8  # torch.optim.Adam's defaults, which the learner keeps
    params = list(online.parameters())
    m, v, v_max = ([torch.zeros_like(p) for p in params] for _ in range(3))
    lr = config.lr
    for step, batch in enumerate(one_hot_batches(4, 16, 10, 4, torch.arange(10), seed=1), start=1):
        if step == 3:  # reduce-on-plateau, as `Trainer` does it, through the optimiser's param groups
            for group in learner.optimizer.param_groups:
                group["lr"] *= 0.3
            lr *= 0.3
        rows = torch.arange(len(batch.actions))
        with torch.no_grad():
            best = online(batch.next_obs).argmax(1)
            assert (best != target(batch.next_obs).argmax(1)).any()  # so plain DQN's max would differ
            bootstrap = target(batch.next_obs)[rows, best]
            y = batch.rewards + config.gamma ** batch.horizons * (1 - batch.terminated) * bootstrap
        loss = ((online(batch.obs)[rows, batch.actions] - y) ** 2).mean()
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            for k, (param, grad) in enumerate(zip(params, grads, strict=True)):
                m[k] = beta1 * m[k] + (1 - beta1) * grad
                v[k] = beta2 * v[k] + (1 - beta2) * grad * grad
                v_max[k] = torch.maximum(v_max[k], v[k])
                denom = (v_max[k] / (1 - beta2 ** step)).sqrt() + eps
                param -= lr / (1 - beta1 ** step) * m[k] / denom
            for param, source in zip(target.parameters(), params, strict=True):
                param.copy_((1 - config.tau) * param + config.tau * source)
        assert learner.update(batch).item() == pytest.approx(loss.item(), rel=1e-6)
    for mine, reference in ((learner.online, online), (learner.target, target)):
        for a, b in zip(mine.parameters(), reference.parameters(), strict=True):
            assert torch.allclose(a, b, rtol=1e-5, atol=1e-7)
    assert not torch.allclose(learner.online.layers[0].weight, learner.target.layers[0].weight, atol=1e-3)


@pytest.mark.parametrize("hidden, columns", [((64, 64), [0, 3, 7, 8, 21, 39]), ((32,), None),
                                             ((16, 8, 4), [1, 2, 5, 30])])
def test_fast_update_equals_the_readable_one(hidden, columns):
    config = TrainConfig(hidden=hidden, n_step=3, lr=1e-3)
    torch.manual_seed(2)
    readable, fast = twins(40, 6, config, fast_update=True)
    active = torch.tensor(columns) if columns is not None else torch.arange(40)
    batches = one_hot_batches(30, 32, 40, 6, active, seed=3)
    if columns is None:
        batches = [batch._replace(columns=None) for batch in batches]
    first_layer = readable.online.layers[0].weight.detach().clone()
    for batch in batches:
        assert fast.update(batch).item() == pytest.approx(readable.update(batch).item(), rel=1e-5)
    for mine, reference in ((fast.online, readable.online), (fast.target, readable.target)):
        for a, b in zip(mine.parameters(), reference.parameters(), strict=True):
            assert torch.allclose(a, b, rtol=1e-5, atol=1e-7)
    moved = fast.online.layers[0].weight.detach()
    assert not torch.allclose(moved[:, active], first_layer[:, active], atol=1e-4)  # the steps moved the weights
    inactive = [c for c in range(40) if c not in active.tolist()]
    assert torch.equal(moved[:, inactive], first_layer[:, inactive])  # and left the always-zero columns alone
    probes = torch.zeros(200, 40)
    probes[:, active] = torch.rand(200, len(active), generator=torch.Generator().manual_seed(4)).round()
    probes = [np.ascontiguousarray(o.numpy()) for o in probes]
    assert [fast.greedy(o) for o in probes] == [readable.greedy(o) for o in probes]
    assert [fast.greedy_target(o) for o in probes] == [readable.greedy_target(o) for o in probes]


@pytest.mark.parametrize("hidden", [(64, 64), (32,), (16, 8, 4)])
def test_fast_gradients_equal_autograds(hidden):
    # Adam divides out a gradient's scale, so the weights alone would hide a gradient off by a factor.
    torch.manual_seed(5)
    online, target = QNetwork(40, 6, hidden), QNetwork(40, 6, hidden)
    columns = torch.tensor([0, 4, 9, 33])
    batch = one_hot_batches(1, 32, 40, 6, columns, seed=6)[0]
    with torch.no_grad():
        targets = double_dqn_target(batch.rewards, online(batch.next_obs), target(batch.next_obs), batch.terminated,
                                    0.9 ** batch.horizons)
    loss = td_loss(online(batch.obs), batch.actions, targets)
    loss.backward()
    with torch.no_grad():
        mine, grads = fast_gradients(list(online.parameters()), list(target.parameters()), batch, 0.9)
    assert mine.item() == pytest.approx(loss.item(), rel=1e-6)
    for param, grad in zip(online.parameters(), grads, strict=True):
        assert grad.shape == param.shape
        assert torch.allclose(grad, param.grad, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize(("fast_update", "dueling"), [(False, False), (True, False), (False, True)])
def test_numpy_greedy_matches_the_network_and_follows_its_updates(fast_update, dueling):
    torch.manual_seed(3)
    learner = DoubleDQN(30, 5, TrainConfig(fast_update=fast_update, dueling=dueling, lr=1e-2))
    obs = torch.randn(40, 30)
    batch = Batch(obs[:8], torch.randint(5, (8,)), torch.randn(8), obs[8:16], torch.zeros(8), torch.zeros(8),
                  torch.ones(8))
    seen = []
    for _ in range(3):  # before and after gradient steps, which change the weights in place
        for network, greedy in ((learner.online, learner.greedy), (learner.target, learner.greedy_target)):
            with torch.no_grad():
                expected = network(obs).argmax(1).tolist()
            assert [greedy(np.ascontiguousarray(o.numpy())) for o in obs] == expected
        seen.append(expected)
        for _ in range(60):
            learner.update(batch)
    assert seen[0] != seen[-1]  # the updates did change the greedy actions being compared


def test_functional_forward_matches_the_module_and_its_column_restriction():
    torch.manual_seed(1)
    net = QNetwork(255, 12, (64, 64))
    params = list(net.parameters())
    columns = torch.tensor([2, 17, 100, 254])
    obs = torch.zeros(5, 255)
    obs[:, columns] = torch.randn(5, 4)
    with torch.no_grad():
        q, hidden = mlp(params, obs)
        restricted, _ = mlp(params, obs.index_select(1, columns), params[0].index_select(1, columns))
        assert torch.allclose(q, net(obs), atol=1e-6)
        assert torch.allclose(restricted, q, atol=1e-6)
        assert [h.shape for h in hidden] == [(5, 64), (5, 64)] and all((h >= 0).all() for h in hidden)


def test_a_dueling_head_adds_the_state_value_to_advantages_centred_on_their_mean():
    torch.manual_seed(0)
    network = QNetwork(7, 4, (8,), dueling=True)
    obs = torch.randn(5, 7)
    hidden = torch.relu(network.layers[0](obs))
    advantages, value = network.layers[1](hidden), network.value(hidden)
    q = network(obs)
    assert torch.allclose(q, value + advantages - advantages.mean(1, keepdim=True), atol=1e-6)
    assert torch.allclose(q.mean(1, keepdim=True), value, atol=1e-6)  # the mean Q-value is the state's value
    assert (q.argmax(1) == advantages.argmax(1)).all()
    assert QNetwork(7, 4, (8,)).value is None


def test_dueling_and_the_fast_update_are_refused_together():
    with pytest.raises(ValueError, match="dueling"):
        TrainConfig(dueling=True, fast_update=True)


def test_the_dueling_value_head_learns_and_its_target_copy_follows():
    torch.manual_seed(1)
    learner = DoubleDQN(30, 5, TrainConfig(dueling=True, lr=1e-2, tau=0.5))
    start = learner.online.value.weight.detach().clone()
    obs = torch.randn(16, 30)
    batch = Batch(obs[:8], torch.randint(5, (8,)), torch.randn(8) + 3, obs[8:], torch.ones(8), torch.zeros(8),
                  torch.ones(8))
    for _ in range(5):
        learner.update(batch)
    online, target = learner.online.value.weight, learner.target.value.weight
    assert not torch.equal(online, start)  # the value head is among the optimiser's parameters
    assert (target - online).abs().sum() < (start - online).abs().sum()  # the soft update moves it too
