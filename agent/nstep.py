"""n-step returns: per-step transitions in, discounted n-step transitions out into the replay buffer."""

from __future__ import annotations

import numpy as np

from agent.replay_buffer import ReplayBuffer


class NStepAccumulator:
    """Holds an episode's last steps until their n-step return is known, then stores it in a buffer.

    A step is stored once ``n_step`` steps have been pushed from it on, as the discounted sum of their
    rewards bootstrapping from the newest next observation (horizon ``n_step``). When the episode ends
    (terminated or truncated), every step still held is stored at once, each with the shorter horizon
    left to it, so nothing is carried into the next episode. With ``n_step`` 1 each step is stored as
    it is pushed.

    Args:
        buffer: Where the transitions go.
        n_step: Steps per stored transition, n.
        gamma: Discount factor.
    """

    def __init__(self, buffer: ReplayBuffer, n_step: int, gamma: float) -> None:
        self.buffer = buffer
        self.n_step = n_step
        self.gamma = gamma
        # Steps awaiting their return, oldest first: observation, action, reward.
        self.pending: list[tuple[np.ndarray, int, float]] = []

    def __len__(self) -> int:
        return len(self.pending)

    def push(self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, *, terminated: bool,
             truncated: bool) -> None:
        """Add one env step and store every transition it completes.

        An episode's last step must be pushed with ``terminated`` or ``truncated`` set: that flushes it.

        Args:
            obs: The observation the action was taken in.
            action: The action index.
            reward: The reward the learner sees for this step.
            next_obs: The observation after the action.
            terminated: The task was completed (the stored transitions do not bootstrap).
            truncated: The step limit ended the episode here (they still bootstrap).
        """
        self.pending.append((obs, action, reward))
        flush = terminated or truncated
        while self.pending and (flush or len(self.pending) == self.n_step):
            ret_n = 0.0
            # Newest first, r + gamma * rest: the float order every stored return was computed in.
            for _, _, r in reversed(self.pending):
                ret_n = r + self.gamma * ret_n
            first_obs, first_action, _ = self.pending.pop(0)
            self.buffer.add(first_obs, first_action, ret_n, next_obs, terminated, truncated, len(self.pending) + 1)
