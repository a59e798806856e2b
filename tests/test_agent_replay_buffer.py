from __future__ import annotations

import numpy as np
import pytest

from agent.nstep import NStepAccumulator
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


def _accumulate(n_step, rewards, *, terminated=False, truncated=False, gamma=0.9):
    """Push one episode of len(rewards) steps (obs i -> i + 1, action i) ending as told; return the buffer."""
    buffer = ReplayBuffer(16, 3)
    accumulator = NStepAccumulator(buffer, n_step, gamma)
    stored = []
    for i, r in enumerate(rewards):
        last = i == len(rewards) - 1
        accumulator.push(_obs(i), i, r, _obs(i + 1), terminated=terminated and last, truncated=truncated and last)
        stored.append(len(buffer))
    assert len(accumulator) == 0  # the episode's end flushed every step
    return buffer, stored


def test_n_step_returns_are_the_hand_computed_discounted_sums_bootstrapping_from_the_nth_next_obs():
    buffer, stored = _accumulate(3, [1.0, 2.0, 3.0, 4.0, 5.0], terminated=True)
    assert stored == [0, 0, 1, 2, 5]  # a step waits for two more, then the end flushes the last three
    # 1 + .9*2 + .81*3, 2 + .9*3 + .81*4, 3 + .9*4 + .81*5, then the shorter horizons left at the end.
    assert buffer.rewards[:5].tolist() == pytest.approx([5.23, 7.94, 10.65, 8.5, 5.0])
    assert buffer.horizons[:5].tolist() == [3, 3, 3, 2, 1]
    assert buffer.actions[:5].tolist() == [0, 1, 2, 3, 4]
    assert buffer.obs[:5, 0].tolist() == [0, 1, 2, 3, 4]
    # Each bootstraps from the observation after its last step: step i + 3, or the final one.
    assert buffer.next_obs[:5, 0].tolist() == [3, 4, 5, 5, 5]


def test_only_the_transitions_that_reach_a_termination_stop_the_bootstrap():
    buffer, _ = _accumulate(2, [1.0, 1.0, 1.0, 1.0], terminated=True)
    assert buffer.terminated[:4].tolist() == [0, 0, 1, 1]
    assert buffer.truncated[:4].tolist() == [0, 0, 0, 0]


def test_a_truncated_episode_flushes_its_steps_as_truncated_not_terminated():
    buffer, stored = _accumulate(3, [1.0, 0.0, 2.0, 0.0], truncated=True)
    assert stored == [0, 0, 1, 4]
    assert buffer.terminated[:4].tolist() == [0, 0, 0, 0]
    assert buffer.truncated[:4].tolist() == [0, 1, 1, 1]
    assert buffer.rewards[:4].tolist() == pytest.approx([1 + 0.81 * 2, 0.9 * 2, 2.0, 0.0])
    assert buffer.horizons[:4].tolist() == [3, 3, 2, 1]


def test_one_step_returns_are_stored_as_they_are_pushed():
    buffer, stored = _accumulate(1, [0.5, -1.0, 2.0], terminated=True)
    assert stored == [1, 2, 3]
    assert buffer.rewards[:3].tolist() == [0.5, -1.0, 2.0] and buffer.horizons[:3].tolist() == [1, 1, 1]


def test_the_next_episode_does_not_mix_with_the_flushed_one():
    buffer = ReplayBuffer(8, 3)
    accumulator = NStepAccumulator(buffer, 3, 0.5)
    accumulator.push(_obs(0), 0, 1.0, _obs(1), terminated=True, truncated=False)
    accumulator.push(_obs(10), 1, 4.0, _obs(11), terminated=False, truncated=False)
    accumulator.push(_obs(11), 2, 8.0, _obs(12), terminated=False, truncated=False)
    assert len(buffer) == 1 and len(accumulator) == 2
    accumulator.push(_obs(12), 3, 16.0, _obs(13), terminated=False, truncated=False)
    assert len(buffer) == 2 and buffer.rewards[1] == 4.0 + 0.5 * 8.0 + 0.25 * 16.0 and buffer.obs[1, 0] == 10
