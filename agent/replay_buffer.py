"""A preallocated replay buffer that keeps termination apart from truncation."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """A minibatch of transitions, as torch tensors.

    Attributes:
        obs: ``[B, obs_dim]`` float32.
        actions: ``[B]`` int64.
        rewards: ``[B]`` float32.
        next_obs: ``[B, obs_dim]`` float32.
        terminated: ``[B]`` float32, 1 where the episode ended by completing the task (no bootstrap).
        truncated: ``[B]`` float32, 1 where the step limit cut the episode (it still bootstraps).
        horizons: ``[B]`` float32, the env steps the transition spans (1, or up to n for n-step returns):
            ``rewards`` is their discounted sum and ``next_obs`` the observation after the last of them.
        columns: ``[K]`` int64, the observation columns that have ever been non-zero in the buffer (every
            other column is zero in every row), or None: all columns may be non-zero.
    """

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    truncated: torch.Tensor
    horizons: torch.Tensor
    columns: torch.Tensor | None = None


class ReplayBuffer:
    """A ring buffer of transitions, written in place and sampled uniformly.

    The storage is numpy arrays with torch views sharing their memory, so `add` is a few numpy row
    writes and `sample` is one fancy index per field, with no allocation besides the batch itself.

    Args:
        capacity: Most transitions kept; the oldest are overwritten.
        obs_dim: Observation length.
    """

    FIELDS = ("obs", "actions", "rewards", "next_obs", "terminated", "truncated", "horizons")

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.capacity = capacity
        self.obs_dim = obs_dim
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.truncated = np.zeros(capacity, dtype=np.float32)
        self.horizons = np.ones(capacity, dtype=np.float32)
        # Observation columns ever non-zero: one-hot rows leave most of them zero in every transition.
        self.active = np.zeros(obs_dim, dtype=bool)
        self._columns: torch.Tensor | None = None
        self._views = {name: torch.from_numpy(getattr(self, name)) for name in self.FIELDS}
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, terminated: bool,
            truncated: bool, horizon: int = 1) -> None:
        """Store one transition, overwriting the oldest when full.

        Args:
            obs: The observation the action was taken in.
            action: The action index.
            reward: The reward received.
            next_obs: The observation after the action.
            terminated: Whether the task was completed (the bootstrap stops).
            truncated: Whether the step limit ended the episode here.
            horizon: Env steps this transition spans (n-step returns); ``reward`` is their discounted sum.
        """
        i = self.pos
        self.obs[i] = obs
        self.next_obs[i] = next_obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.terminated[i] = terminated
        self.truncated[i] = truncated
        self.horizons[i] = horizon
        seen = (obs != 0) | (next_obs != 0)
        if (seen & ~self.active).any():
            self.active |= seen
            self._columns = None
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """Draw a minibatch uniformly, with replacement.

        Args:
            batch_size: B.
            rng: The run's generator (sampling is part of the run's seeded stream).

        Returns:
            The batch.
        """
        index = torch.from_numpy(rng.integers(0, self.size, batch_size))
        views = self._views
        if self._columns is None:
            self._columns = torch.from_numpy(np.flatnonzero(self.active))
        return Batch(*(views[name].index_select(0, index) for name in self.FIELDS), self._columns)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Return the filled part of the buffer as tensors, plus its write position."""
        state = {name: self._views[name][: self.size].clone() for name in self.FIELDS}
        state["pos"] = torch.tensor(self.pos)
        state["active"] = torch.from_numpy(self.active.copy())
        return state

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        """Restore `state_dict`'s output.

        Args:
            state: The tensors.

        Raises:
            ValueError: If the shapes do not fit this buffer.
        """
        size = int(state["obs"].shape[0])
        if size > self.capacity or state["obs"].shape[1:] != (self.obs_dim,):
            raise ValueError(f"replay buffer of shape {tuple(state['obs'].shape)} does not fit capacity "
                             f"{self.capacity} x obs_dim {self.obs_dim}")
        for name in self.FIELDS:
            if int(state[name].shape[0]) != size:
                raise ValueError(f"replay buffer field {name} has {state[name].shape[0]} rows, expected {size}")
            self._views[name][:size] = state[name]
        self.size = size
        self.pos = int(state["pos"])
        if "active" not in state or tuple(state["active"].shape) != (self.obs_dim,):
            raise ValueError("replay buffer has no column mask of the observation's length")
        self.active = state["active"].numpy().astype(bool)
        self._columns = None
        if not 0 <= self.pos < self.capacity:
            raise ValueError(f"replay buffer position {self.pos} is outside capacity {self.capacity}")
