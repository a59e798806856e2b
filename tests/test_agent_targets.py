from __future__ import annotations

import json
import math

import pytest
import torch

from agent.config import TrainConfig, epsilon
from agent.targets import double_dqn_target, td_loss


def test_double_dqn_target_matches_hand_computed_numbers():
    rewards = torch.tensor([1.0, 0.5, -1.0])
    # Online picks action 2, 0, 1; a plain max over the target network would pick 0, 1, 2 instead.
    next_q_online = torch.tensor([[0.1, 0.2, 0.9], [3.0, 1.0, 2.0], [0.0, 5.0, 4.0]])
    next_q_target = torch.tensor([[7.0, 1.0, 2.0], [1.5, 9.0, 0.0], [1.0, 2.0, 8.0]])
    terminated = torch.tensor([0.0, 0.0, 1.0])
    targets = double_dqn_target(rewards, next_q_online, next_q_target, terminated, 0.99)
    # 1 + 0.99 * Q_t[0, 2]; 0.5 + 0.99 * Q_t[1, 0]; termination: the reward alone.
    assert targets.tolist() == pytest.approx([1.0 + 0.99 * 2.0, 0.5 + 0.99 * 1.5, -1.0])


def test_double_dqn_target_differs_from_plain_dqn_max():
    rewards = torch.zeros(1)
    online = torch.tensor([[1.0, 0.0]])
    target = torch.tensor([[0.0, 10.0]])
    value = double_dqn_target(rewards, online, target, torch.zeros(1), 0.5)
    assert value.item() == 0.0  # plain DQN would give 0.5 * 10


def test_target_has_no_gradient_and_loss_is_mse_of_taken_actions():
    q = torch.tensor([[1.0, 2.0], [3.0, 4.0]], requires_grad=True)
    targets = double_dqn_target(torch.ones(2), q, q, torch.zeros(2), 0.9)
    assert not targets.requires_grad
    loss = td_loss(q, torch.tensor([1, 0]), torch.tensor([0.0, 1.0]))
    assert loss.item() == pytest.approx(((2.0 - 0.0) ** 2 + (3.0 - 1.0) ** 2) / 2)


def test_epsilon_schedule_is_the_papers():
    config = TrainConfig()
    assert epsilon(config, 0) == pytest.approx(0.9)
    assert epsilon(config, 1000) == pytest.approx(0.003 + 0.897 * math.exp(-1))
    assert epsilon(config, 10**6) == pytest.approx(0.003)


def test_config_defaults_are_algorithm_2_and_round_trip_json():
    config = TrainConfig()
    assert (config.gamma, config.tau, config.batch_size, config.buffer_size, config.lr, config.hidden) == (
        0.99, 0.002, 64, 10_000, 1e-4, (64, 64))
    assert (config.episodes, config.max_steps, config.eps_start, config.eps_end) == (2000, 100, 0.9, 0.003)
    assert TrainConfig.from_json(config.to_json()) == config


@pytest.mark.parametrize("changes, field", [({"protocol": "multitask"}, "obs_mode"), ({"episodes": 0}, "episodes"),
                                            ({"protocol": "x"}, "protocol"), ({"kitchens": ()}, "kitchens"),
                                            ({"seed": -1}, "seed: must not be negative"),
                                            ({"seed": 1.5}, "seed: expected int"),
                                            ({"hidden": 5}, "hidden: expected a list of int"),
                                            ({"episodes": "x"}, "episodes: expected int"),
                                            ({"until_optimal": 1}, "until_optimal: expected bool"),
                                            ({"lr": float("inf")}, "lr: expected float")])
def test_config_rejects_bad_values_naming_the_field(changes, field):
    with pytest.raises(ValueError, match=field):
        TrainConfig(**changes)
    # config.json holds lists where the config holds tuples; a string is not a list of kitchens.
    with pytest.raises(ValueError, match="kitchens: expected a list of str, got 'grab-apple'"):
        TrainConfig.from_json({"kitchens": "grab-apple"})
    assert TrainConfig.from_json({"kitchens": ["grab-apple"], "hidden": [8]}).hidden == (8,)
    # Lists and numpy numbers are taken as what they stand for, so the config still writes as JSON.
    import numpy as np

    config = TrainConfig(hidden=[32, 32], kitchens=["grab-apple"], seed=np.int64(3), lr=np.float32(0.5))
    assert (config.hidden, config.kitchens, config.seed, config.lr) == ((32, 32), ("grab-apple",), 3, 0.5)
    assert type(config.seed) is int and TrainConfig.from_json(json.loads(json.dumps(config.to_json()))) == config


@pytest.mark.parametrize("fast_update", [False, True])
def test_an_update_bootstraps_each_transition_with_gamma_to_its_horizon(fast_update):
    from agent.learner import DoubleDQN
    from agent.replay_buffer import Batch

    config = TrainConfig(n_step=3, gamma=0.9, hidden=(16,), seed=0, fast_update=fast_update)
    learner = DoubleDQN(8, 4, config)
    torch.manual_seed(1)
    with torch.no_grad():
        for param in learner.target.parameters():
            param.add_(0.3 * torch.randn_like(param))  # so the online argmax and the target's max differ
    obs, next_obs = torch.randn(4, 8), torch.randn(4, 8)
    actions = torch.tensor([0, 1, 2, 3])
    rewards = torch.tensor([1.0, -0.5, 0.25, 2.0])
    horizons = torch.tensor([1.0, 2.0, 3.0, 2.0])
    terminated = torch.tensor([0.0, 0.0, 0.0, 1.0])
    with torch.no_grad():
        q_now = learner.online(obs)
        best = learner.online(next_obs).argmax(1)
        bootstrap = learner.target(next_obs).gather(1, best.unsqueeze(1)).squeeze(1)
    # By hand: r + 0.9 ** h * Q_target(s', argmax Q_online(s')), and the reward alone where the task ended.
    expected = [rewards[k].item() + (0.0 if terminated[k] else 0.9 ** horizons[k].item() * bootstrap[k].item())
                for k in range(4)]
    loss = learner.update(Batch(obs, actions, rewards, next_obs, terminated, torch.zeros(4), horizons))
    assert loss.item() == pytest.approx(td_loss(q_now, actions, torch.tensor(expected)).item(), rel=1e-6)
    one_step = [rewards[k].item() + (0.0 if terminated[k] else 0.9 * bootstrap[k].item()) for k in range(4)]
    assert td_loss(q_now, actions, torch.tensor(one_step)).item() != pytest.approx(loss.item(), rel=1e-3)


def test_the_fast_update_field_keeps_the_digests_of_runs_written_before_it():
    from agent.config import TUNED

    # Digests of the commit before the field existed: their runs' checkpoints must still load.
    assert TrainConfig().digest() == "418302664bf079a2"
    assert TrainConfig(**TUNED).digest() == "ec58790215e4f90e"
    assert TrainConfig(fast_update=True).digest() != TrainConfig().digest()
    assert TrainConfig.from_json(TrainConfig(fast_update=True).to_json()).fast_update
