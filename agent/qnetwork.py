"""The Q-network: an MLP from an observation to one value per action."""

from __future__ import annotations

import torch
from torch import nn


class QNetwork(nn.Module):
    """ReLU MLP ``obs_dim -> hidden... -> n_actions`` (the paper's code: 64-64)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...] = (64, 64)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = obs_dim
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        layers.append(nn.Linear(width, n_actions))
        self.layers = nn.Sequential(*layers)
        self.obs_dim = obs_dim
        self.n_actions = n_actions
        self.hidden = tuple(hidden)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Return Q-values.

        Args:
            obs: ``[B, obs_dim]`` or ``[obs_dim]``.

        Returns:
            ``[B, n_actions]`` or ``[n_actions]``.
        """
        return self.layers(obs)
