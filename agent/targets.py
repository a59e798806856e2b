"""The Double-DQN target and loss, as pure functions of tensors."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def double_dqn_target(
    rewards: torch.Tensor,
    next_q_online: torch.Tensor,
    next_q_target: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float | torch.Tensor,
) -> torch.Tensor:
    """Return ``r + gamma (1 - terminated) Q_target(s', argmax_a Q_online(s', a))``.

    The online network picks the next action and the target network values it (van Hasselt et al.
    2015), which removes the max operator's upward bias. Only termination stops the bootstrap; a step
    cut off by the step limit bootstraps like any other.

    Args:
        rewards: ``[B]``.
        next_q_online: ``[B, A]`` online Q-values of the next observations.
        next_q_target: ``[B, A]`` target-network Q-values of the next observations.
        terminated: ``[B]``, 1.0 where the episode ended by completing the task.
        gamma: Discount factor, or ``[B]`` per-transition discounts (``gamma ** n`` for an n-step
            transition, whose ``rewards`` are already the discounted n-step sums).

    Returns:
        ``[B]`` targets, without gradient.
    """
    best = next_q_online.argmax(dim=1, keepdim=True)  # [B, 1]
    next_value = next_q_target.gather(1, best).squeeze(1)  # [B]
    return (rewards + gamma * (1.0 - terminated) * next_value).detach()


def td_loss(q_values: torch.Tensor, actions: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Return the mean squared error between Q(s, a) and the targets (the paper's loss).

    Args:
        q_values: ``[B, A]`` online Q-values of the observations.
        actions: ``[B]`` int64 actions taken.
        targets: ``[B]`` targets.

    Returns:
        The scalar loss.
    """
    taken = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)  # [B]
    return F.mse_loss(taken, targets)
