"""The Q-network: an MLP from an observation to one value per action."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class QNetwork(nn.Module):
    """ReLU MLP ``obs_dim -> hidden... -> n_actions`` (the paper's code: 64-64), optionally dueling.

    A dueling network (Wang et al., 2016) adds a value head beside the last layer, which then gives
    the advantages: ``Q = V + A - mean(A)``. The greedy action is the advantages' argmax, so
    ``layers`` alone (without ``value``) still rank the actions.

    Args:
        obs_dim: Observation length.
        n_actions: Number of actions.
        hidden: Hidden layer widths.
        dueling: Add the value head.
    """

    def __init__(self, obs_dim: int, n_actions: int, hidden: tuple[int, ...] = (64, 64), dueling: bool = False) -> None:
        super().__init__()
        widths = [obs_dim, *hidden, n_actions]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
        self.value = nn.Linear(widths[-2], 1) if dueling else None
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
        x = trunk = obs
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            trunk = x
            x = F.linear(x, layer.weight, layer.bias)
            if i < last:
                x = torch.relu(x)
        if self.value is None:
            return x
        # The last layer gave the advantages; the value head reads the same hidden layer.
        return F.linear(trunk, self.value.weight, self.value.bias) + x - x.mean(-1, keepdim=True)
