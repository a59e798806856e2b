from __future__ import annotations

import numpy as np

from agent.replay_buffer import Batch, ReplayBuffer


def _obs(value: float, dim: int = 3) -> np.ndarray:
    return np.full(dim, value, dtype=np.float32)


def test_termination_and_truncation_are_stored_apart():
    buffer = ReplayBuffer(4, 3)
    buffer.add(_obs(0), 1, 0.5, _obs(1), terminated=True, truncated=False)
    buffer.add(_obs(1), 2, 0.0, _obs(2), terminated=False, truncated=True)
    assert buffer.terminated[:2].tolist() == [1.0, 0.0]
    assert buffer.truncated[:2].tolist() == [0.0, 1.0]


def test_wraparound_overwrites_the_oldest():
    buffer = ReplayBuffer(3, 3)
    for i in range(5):
        buffer.add(_obs(i), i, float(i), _obs(i + 1), False, False)
    assert len(buffer) == 3 and buffer.pos == 2
    assert sorted(buffer.rewards.tolist()) == [2.0, 3.0, 4.0]
    assert buffer.obs[0].tolist() == [3.0] * 3


def test_samples_are_typed_and_consistent():
    buffer = ReplayBuffer(10, 3)
    for i in range(10):
        buffer.add(_obs(i), i % 12, float(i), _obs(i + 1), i == 9, False)
    batch = buffer.sample(32, np.random.default_rng(0))
    assert isinstance(batch, Batch)
    assert batch.obs.shape == (32, 3) and batch.actions.dtype.is_floating_point is False
    # Each sampled row keeps its own fields together: next_obs = obs + 1 and reward = obs.
    assert (batch.next_obs - batch.obs == 1).all()
    assert (batch.rewards == batch.obs[:, 0]).all()
    assert ((batch.terminated == 1) == (batch.rewards == 9)).all()


def test_sampling_is_a_function_of_the_generator():
    buffer = ReplayBuffer(50, 3)
    for i in range(50):
        buffer.add(_obs(i), 0, float(i), _obs(i), False, False)
    a = buffer.sample(8, np.random.default_rng(5)).rewards
    b = buffer.sample(8, np.random.default_rng(5)).rewards
    assert a.tolist() == b.tolist()


def test_state_dict_round_trip():
    buffer = ReplayBuffer(5, 3)
    for i in range(7):
        buffer.add(_obs(i), i, float(i), _obs(i + 1), i % 2 == 0, i % 3 == 0)
    other = ReplayBuffer(5, 3)
    other.load_state_dict(buffer.state_dict())
    assert (other.pos, other.size) == (buffer.pos, buffer.size)
    for name in ReplayBuffer.FIELDS:
        assert np.array_equal(getattr(other, name), getattr(buffer, name))


def test_batches_name_the_columns_ever_non_zero_and_the_state_keeps_them():
    buffer = ReplayBuffer(4, 6)
    obs, next_obs = np.zeros(6, np.float32), np.zeros(6, np.float32)
    obs[1], next_obs[4] = 1.0, 0.5
    buffer.add(obs, 0, 0.0, next_obs, False, False)
    assert buffer.sample(2, np.random.default_rng(0)).columns.tolist() == [1, 4]
    for _ in range(4):  # overwriting every transition still keeps the columns once seen
        buffer.add(np.zeros(6, np.float32), 0, 0.0, np.eye(6, dtype=np.float32)[2], False, False)
    assert buffer.sample(2, np.random.default_rng(0)).columns.tolist() == [1, 2, 4]
    restored = ReplayBuffer(4, 6)
    restored.load_state_dict(buffer.state_dict())
    assert restored.sample(2, np.random.default_rng(0)).columns.tolist() == [1, 2, 4]
