from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from agent.memories import DTYPES, Memory, Teacher, load_memory
from agent.replay_buffer import ReplayBuffer
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.env.encoding import obs_size

GOAL = obs_size("goal")


def _filled(capacity: int, rows: int) -> ReplayBuffer:
    buffer = ReplayBuffer(capacity, GOAL)
    for i in range(rows):
        obs = np.full(GOAL, i, np.float32)
        buffer.add(obs, i % 5, float(i), obs + 1, terminated=False, truncated=i % 4 == 3, horizon=1 + i % 3)
    return buffer


def test_a_memory_keeps_the_buffers_last_transitions_oldest_first_across_the_ring_wrap():
    memory = Memory.from_buffer(_filled(10, 23), 4)  # the ring holds 13..22; the last four are 19..22
    assert memory.arrays["rewards"].tolist() == [19.0, 20.0, 21.0, 22.0]
    assert memory.arrays["obs"][:, 0].tolist() == [19.0, 20.0, 21.0, 22.0]
    assert memory.arrays["next_obs"][:, 0].tolist() == [20.0, 21.0, 22.0, 23.0]
    assert len(Memory.from_buffer(_filled(10, 3), 4)) == 3  # a buffer with fewer gives all it has


N_ACTIONS, N_STEP = 5, 3
"""`_filled` stores actions 0..4 and horizons 1..3."""


def _load(path, obs_mode: str = "goal"):
    return load_memory(path, obs_mode, n_actions=N_ACTIONS, n_step=N_STEP)


def test_a_memory_file_round_trips_and_opens_without_pickle(tmp_path):
    memory = Memory.from_buffer(_filled(50, 30), 20)
    path = memory.save(tmp_path / "memories" / "grab-apple.npz", "goal")
    loaded = _load(path)
    for name, dtype in DTYPES.items():
        assert loaded.arrays[name].dtype == dtype
        assert np.array_equal(loaded.arrays[name], memory.arrays[name]), name
    with np.load(path, allow_pickle=False) as archive:
        assert int(archive["format_version"]) == 1 and str(archive["obs_mode"]) == "goal"
        assert int(archive["obs_size"]) == GOAL


def _rewritten(path, **changes) -> None:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in archive.files}
    arrays.update(changes)
    data = io.BytesIO()
    np.savez(data, **arrays)
    path.write_bytes(data.getvalue())


def _column(name, value, rows=20):
    """The array ``name`` of a 20-row memory with its first row set to ``value``."""
    dtype = DTYPES[name]
    column = np.ones(rows, dtype) if name == "horizons" else np.zeros(rows, dtype)
    column[0] = value
    return column


def _npy_renamed(path) -> None:
    np.save(path.with_suffix(".npy"), np.zeros(3))
    path.with_suffix(".npy").replace(path)


def _only_obs(path) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("obs.npy", b"")


def _halved(path) -> None:
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])


@pytest.mark.parametrize("damage, message", [
    (_halved, "corrupt or truncated memory file"),
    (_npy_renamed, r"not a memory file \(one ndarray, not an .npz archive\)"),
    (_only_obs, "not a memory file"),
    (lambda p: _rewritten(p, obs=np.zeros((20, 255), np.float32)),
     r"array obs is float32 \(20, 255\), expected float32 \(20, 301\)"),
    (lambda p: _rewritten(p, format_version=np.int64(2)), "memory format version 2, expected 1"),
    (lambda p: _rewritten(p, format_version=np.float64(1.5)), r"format_version is float64 \(\), expected a scalar"),
    (lambda p: _rewritten(p, format_version=np.array([1, 1])), r"format_version is int64 \(2,\)"),
    (lambda p: _rewritten(p, format_version=np.str_("1")), "format_version is <U1"),
    (lambda p: _rewritten(p, obs_size=np.array([GOAL])), r"obs_size is int64 \(1,\)"),
    (lambda p: _rewritten(p, obs_mode=np.int64(3)), "obs_mode is int64"),
    (lambda p: _rewritten(p, actions=np.int64(3)), r"array actions is int64 \(\), expected int64 \(N,\)"),
    (lambda p: _rewritten(p, actions=np.zeros((20, 1), np.int64)), r"array actions is int64 \(20, 1\)"),
    (lambda p: _rewritten(p, actions=np.array([object()] * 20, dtype=object)), "corrupt or truncated memory file"),
    (lambda p: _rewritten(p, actions=_column("actions", N_ACTIONS)), r"actions range over 0\.\.5, but this run has 5"),
    (lambda p: _rewritten(p, actions=_column("actions", -1)), r"actions range over -1\.\.0"),
    (lambda p: _rewritten(p, rewards=_column("rewards", np.nan)), "array rewards holds a value that is not finite"),
    (lambda p: _rewritten(p, obs=np.full((20, GOAL), np.inf, np.float32)), "array obs holds a value that is not"),
    (lambda p: _rewritten(p, terminated=_column("terminated", 0.5)), "array terminated holds a flag other than 0"),
    (lambda p: _rewritten(p, truncated=_column("truncated", 2.0)), "array truncated holds a flag other than 0"),
    (lambda p: _rewritten(p, horizons=_column("horizons", 0.0)), r"horizons .* not a whole number in \[1, 3\]"),
    (lambda p: _rewritten(p, horizons=_column("horizons", N_STEP + 1)), r"horizons .* in \[1, 3\]"),
    (lambda p: _rewritten(p, horizons=_column("horizons", 1.5)), "horizons .* not a whole number"),
])
def test_a_bad_memory_file_is_one_checkpoint_error_naming_it(tmp_path, damage, message):
    path = Memory.from_buffer(_filled(50, 30), 20).save(tmp_path / "m.npz", "goal")
    damage(path)
    with pytest.raises(CheckpointError, match=message) as error:
        _load(path)
    text = str(error.value)
    assert text.startswith(f"{path}: ") and "\n" not in text, text


def test_a_missing_or_foreign_memory_file_is_one_checkpoint_error_naming_it(tmp_path):
    path = Memory.from_buffer(_filled(50, 30), 20).save(tmp_path / "m.npz", "goal")
    with pytest.raises(CheckpointError, match=r"absent\.npz: no such memory file"):
        _load(tmp_path / "absent.npz")
    with pytest.raises(CheckpointError, match=r"m\.npz: observations of mode goal .* this run's are egocentric"):
        _load(path, "egocentric")
    # A memory of a run with more actions or a longer n-step horizon does not fit this one.
    with pytest.raises(CheckpointError, match=r"m\.npz: actions range over 0\.\.4, but this run has 4"):
        load_memory(path, "goal", n_actions=4, n_step=N_STEP)
    with pytest.raises(CheckpointError, match=r"m\.npz: array horizons .* \[1, 2\]"):
        load_memory(path, "goal", n_actions=N_ACTIONS, n_step=2)


def _taught(path):
    """A memory file with a three-row teacher of `N_ACTIONS` Q-values."""
    obs = np.arange(3 * GOAL, dtype=np.float32).reshape(3, GOAL)
    q = np.linspace(-1, 1, 3 * N_ACTIONS, dtype=np.float32).reshape(3, N_ACTIONS)
    return Memory.from_buffer(_filled(50, 30), 20, Teacher(obs, q)).save(path, "goal")


def test_a_memory_files_teacher_round_trips_and_a_file_without_one_loads_without_it(tmp_path):
    loaded = _load(_taught(tmp_path / "taught.npz"))
    assert loaded.teacher is not None
    assert np.array_equal(loaded.teacher.obs, np.arange(3 * GOAL, dtype=np.float32).reshape(3, GOAL))
    assert loaded.teacher.q.shape == (3, N_ACTIONS) and loaded.teacher.q[0, 0] == -1.0
    untaught = Memory.from_buffer(_filled(50, 30), 20).save(tmp_path / "untaught.npz", "goal")
    assert _load(untaught).teacher is None


@pytest.mark.parametrize("damage, message", [
    (lambda p: _without(p, "teacher_q"), "array teacher_obs without teacher_q"),
    (lambda p: _rewritten(p, teacher_q=np.zeros((3, N_ACTIONS + 1), np.float32)),
     r"array teacher_q is float32 \(3, 6\), expected float32 \(M, 5\)"),
    (lambda p: _rewritten(p, teacher_q=np.zeros((2, N_ACTIONS), np.float32)), r"array teacher_q is float32 \(2, 5\)"),
    (lambda p: _rewritten(p, teacher_obs=np.zeros((3, GOAL), np.float64)), r"array teacher_obs is float64"),
    (lambda p: _rewritten(p, teacher_obs=np.zeros((0, GOAL), np.float32), teacher_q=np.zeros((0, 5), np.float32)),
     r"array teacher_obs is float32 \(0, 301\)"),
    (lambda p: _rewritten(p, teacher_q=np.full((3, N_ACTIONS), np.nan, np.float32)),
     "array teacher_q holds a value that is not finite"),
])
def test_a_bad_teacher_is_one_checkpoint_error_naming_the_file(tmp_path, damage, message):
    path = _taught(tmp_path / "m.npz")
    damage(path)
    with pytest.raises(CheckpointError, match=message) as error:
        _load(path)
    assert str(error.value).startswith(f"{path}: ") and "\n" not in str(error.value)


def _without(path, name) -> None:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {n: archive[n] for n in archive.files if n != name}
    data = io.BytesIO()
    np.savez(data, **arrays)
    path.write_bytes(data.getvalue())
