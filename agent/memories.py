"""Per-kitchen memories of the sequential protocol, and their files.

When a phase ends, the last ``memory_size`` transitions of its replay buffer become its kitchen's
memory, which later phases sample (``replay`` mixes it into their batches, ``agem`` computes its
reference gradient on it), kept with its `Teacher`: the greedy policy's Q-values along its test
rollout, which ``distill`` holds later phases to. Each memory is written to
``RUN/memories/<kitchen>.npz``, one uncompressed ``numpy.savez`` archive holding only plain arrays,
so it loads with ``allow_pickle=False``:

======================  ==================  ======================================================
array                   dtype, shape        meaning
======================  ==================  ======================================================
``format_version``      int64, ()           `FORMAT_VERSION`
``obs_mode``            unicode, ()         the observation mode of ``obs`` and ``next_obs``
``obs_size``            int64, ()           the observation length D of that mode
``obs``                 float32, [N, D]     the observation a transition starts in
``actions``             int64, [N]          the action taken
``rewards``             float32, [N]        the (n-step, discounted) reward the learner stored
``next_obs``            float32, [N, D]     the observation it bootstraps from
``terminated``          float32, [N]        1 where the task was completed (no bootstrap)
``truncated``           float32, [N]        1 where the step limit cut the episode
``horizons``            float32, [N]        the env steps the transition spans
``teacher_obs``         float32, [M, D]     optional: the observations of the kitchen's greedy
                                            rollout from its fixed start as the phase ended
``teacher_q``           float32, [M, A]     optional: the network's Q-values there, then
======================  ==================  ======================================================

Rows are oldest first. The two teacher arrays come together or not at all; ``distill`` needs them.
A file that is missing, truncated, not an ``.npz`` archive, of another format version or of another
observation layout, or whose arrays hold values the run could not have stored (an action outside its
action space, a non-finite float, a flag other than 0 or 1, a horizon outside [1, ``n_step``], teacher
Q-values for another action count) is a `CheckpointError` that names it.
"""

from __future__ import annotations

import io
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from agent.replay_buffer import Batch, ReplayBuffer
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_bytes_atomically
from kitchen_sim.env.encoding import obs_size

FORMAT_VERSION = 1
MEMORIES = "memories"
"""The run directory's folder of memory files."""
DTYPES = {"obs": np.float32, "actions": np.int64, "rewards": np.float32, "next_obs": np.float32,
          "terminated": np.float32, "truncated": np.float32, "horizons": np.float32}
"""Each transition array and its dtype, in `ReplayBuffer.FIELDS` order."""
TEACHER = ("teacher_obs", "teacher_q")
"""The optional arrays of the kitchen's greedy policy as its phase ended (`Teacher`)."""


def memory_path(run_dir: str | os.PathLike[str], kitchen: str) -> Path:
    """Return the memory file of a kitchen (by short name) of a run."""
    return Path(run_dir) / MEMORIES / f"{kitchen}.npz"


@dataclass(frozen=True, eq=False)
class Teacher:
    """A kitchen's greedy policy as its phase ended, where its test rollout went.

    Attributes:
        obs: ``[M, D]`` the observations of the greedy rollout from the kitchen's fixed start.
        q: ``[M, A]`` the network's Q-values on them then.
    """

    obs: np.ndarray
    q: np.ndarray


@dataclass(frozen=True, eq=False)
class Memory:
    """A kitchen's kept transitions, sampled uniformly with replacement, and optionally its teacher.

    Attributes:
        arrays: One array per name of `DTYPES`, all of the same length.
        teacher: The greedy policy as the kitchen's phase ended; None in a file written without it.
    """

    arrays: dict[str, np.ndarray]
    teacher: Teacher | None = None

    @classmethod
    def from_buffer(cls, buffer: ReplayBuffer, size: int, teacher: Teacher | None = None) -> Memory:
        """Keep the last ``size`` transitions of a replay buffer (all of them if it holds fewer).

        Args:
            buffer: A non-empty replay buffer.
            size: The most transitions to keep.
            teacher: The greedy policy to keep with them, if any.

        Returns:
            The memory, oldest transition first.
        """
        n = min(size, len(buffer))
        # The ring's newest row is just before its write position.
        index = (buffer.pos - n + np.arange(n)) % buffer.capacity
        return cls({name: getattr(buffer, name)[index].copy() for name in DTYPES}, teacher)

    def __len__(self) -> int:
        return len(self.arrays["actions"])

    def sample(self, n: int, rng: np.random.Generator) -> Batch:
        """Draw ``n`` transitions uniformly, with replacement, as a batch whose columns are all kept.

        Args:
            n: How many.
            rng: The run's generator.

        Returns:
            The batch (``columns`` None).
        """
        index = rng.integers(0, len(self), n)
        return Batch(*(torch.from_numpy(self.arrays[name][index]) for name in ReplayBuffer.FIELDS))

    def save(self, path: str | os.PathLike[str], obs_mode: str) -> Path:
        """Write the memory file atomically.

        Args:
            path: The ``.npz`` file.
            obs_mode: The observation mode its observations are in.

        Returns:
            The path written.
        """
        data = io.BytesIO()
        teacher = {} if self.teacher is None else {"teacher_obs": self.teacher.obs, "teacher_q": self.teacher.q}
        np.savez(data, format_version=np.int64(FORMAT_VERSION), obs_mode=np.str_(obs_mode),
                 obs_size=np.int64(obs_size(obs_mode)), **self.arrays, **teacher)
        return write_bytes_atomically(path, data.getvalue())


def load_memory(path: str | os.PathLike[str], obs_mode: str, *, n_actions: int, n_step: int) -> Memory:
    """Read a memory file written by `Memory.save`, without unpickling anything.

    Every array is checked before it is used: its dtype, shape and values must be ones this run
    could have stored.

    Args:
        path: The ``.npz`` file.
        obs_mode: The observation mode the run expects.
        n_actions: The run's action count: every action must lie in ``[0, n_actions)``.
        n_step: The run's ``n_step``: every horizon must lie in ``[1, n_step]``.

    Returns:
        The memory.

    Raises:
        CheckpointError: If the file is missing, corrupt or truncated, not an ``.npz`` archive, of
            another format version, its observations are of another mode or length, or an array is
            of the wrong dtype or shape or holds a value the run could not have stored.
    """
    if not Path(path).is_file():
        raise CheckpointError(f"{path}: no such memory file")
    try:
        return _checked(path, _read(path), obs_mode, n_actions, n_step)
    except (TypeError, ValueError) as exc:  # whatever numpy makes of an array the checks did not foresee
        raise CheckpointError(f"{path}: not a memory file ({type(exc).__name__}: {exc})") from None


def _read(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Return a memory file's arrays, by name, or a `CheckpointError` naming it."""
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):  # an .npy array under an .npz name
            raise CheckpointError(f"{path}: not a memory file (one {type(archive).__name__}, not an .npz archive)")
        with archive:
            optional = [name for name in TEACHER if name in archive.files]
            return {name: archive[name] for name in ("format_version", "obs_mode", "obs_size", *DTYPES, *optional)}
    except KeyError as exc:
        raise CheckpointError(f"{path}: not a memory file (no array {exc})") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise CheckpointError(f"{path}: corrupt or truncated memory file ({type(exc).__name__}: {exc})") from None


def _scalar(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], name: str, kinds: str) -> np.ndarray:
    """Return a 0-d array whose dtype kind is one of ``kinds``, or a `CheckpointError` naming the file."""
    value = arrays[name]
    if value.shape != () or value.dtype.kind not in kinds:
        raise CheckpointError(f"{path}: {name} is {value.dtype} {value.shape}, expected a scalar of kind {kinds!r}")
    return value


def _checked(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], obs_mode: str, n_actions: int,
             n_step: int) -> Memory:
    """Check a memory file's arrays against the run (`load_memory`) and return its memory."""
    version = int(_scalar(path, arrays, "format_version", "iu"))
    if version != FORMAT_VERSION:
        raise CheckpointError(f"{path}: memory format version {version}, expected {FORMAT_VERSION}")
    mode, size = str(_scalar(path, arrays, "obs_mode", "U")), int(_scalar(path, arrays, "obs_size", "iu"))
    expected = obs_size(obs_mode)
    if mode != obs_mode or size != expected:
        raise CheckpointError(f"{path}: observations of mode {mode} (size {size}), but this run's are {obs_mode} "
                              f"(size {expected})")
    actions = arrays["actions"]
    if actions.ndim != 1:
        raise CheckpointError(f"{path}: array actions is {actions.dtype} {actions.shape}, expected int64 (N,)")
    n = len(actions)
    for name, dtype in DTYPES.items():
        shape = (n, expected) if name in ("obs", "next_obs") else (n,)
        if arrays[name].dtype != dtype or arrays[name].shape != shape:
            raise CheckpointError(f"{path}: array {name} is {arrays[name].dtype} {arrays[name].shape}, expected "
                                  f"{np.dtype(dtype)} {shape}")
    if n == 0:
        raise CheckpointError(f"{path}: the memory holds no transitions")
    if actions.min() < 0 or actions.max() >= n_actions:
        raise CheckpointError(f"{path}: actions range over {actions.min()}..{actions.max()}, but this run has "
                              f"{n_actions} (0..{n_actions - 1})")
    for name in ("obs", "rewards", "next_obs", "horizons"):
        if not np.isfinite(arrays[name]).all():
            raise CheckpointError(f"{path}: array {name} holds a value that is not finite")
    for name in ("terminated", "truncated"):
        if not np.isin(arrays[name], (0.0, 1.0)).all():
            raise CheckpointError(f"{path}: array {name} holds a flag other than 0 and 1")
    horizons = arrays["horizons"]
    if not ((horizons >= 1) & (horizons <= n_step) & (horizons == np.round(horizons))).all():
        raise CheckpointError(f"{path}: array horizons holds a value that is not a whole number in [1, {n_step}] "
                              "(the run's n_step)")
    return Memory({name: arrays[name] for name in DTYPES}, _teacher(path, arrays, expected, n_actions))


def _teacher(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], size: int, n_actions: int
             ) -> Teacher | None:
    """Check a memory file's teacher arrays (`load_memory`): both or neither, of matching shapes, finite."""
    present = [name for name in TEACHER if name in arrays]
    if not present:
        return None
    if len(present) == 1:
        raise CheckpointError(f"{path}: array {present[0]} without {({*TEACHER} - {*present}).pop()}")
    obs, q = arrays["teacher_obs"], arrays["teacher_q"]
    m = len(obs) if obs.ndim else 0
    for name, value, shape in (("teacher_obs", obs, (m, size)), ("teacher_q", q, (m, n_actions))):
        if value.dtype != np.float32 or value.shape != shape or m == 0:
            raise CheckpointError(f"{path}: array {name} is {value.dtype} {value.shape}, expected float32 "
                                  f"(M, {shape[1]}) with the same M >= 1 rows as the other teacher array")
        if not np.isfinite(value).all():
            raise CheckpointError(f"{path}: array {name} holds a value that is not finite")
    return Teacher(obs, q)
