"""The Q-network: an MLP from an observation to one value per action."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class QNetwork(nn.Module):
    """ReLU MLP ``obs_dim -> hidden... -> n_actions`` (the paper's code: 64-64)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...] = (64, 64)) -> None:
        super().__init__()
        widths = [obs_dim, *hidden, n_actions]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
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
        # Calling F.linear on the parameters skips nn.Module dispatch, a large share of the cost
        # for layers this small (the learner runs three forward passes per env step).
        x = obs
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = F.linear(x, layer.weight, layer.bias)
            if i < last:
                x = torch.relu(x)
        return x
