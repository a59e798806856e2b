"""The Double-DQN learner: epsilon-greedy acting and one gradient step per env step.

Read top to bottom, in the style of CleanRL: the online and target networks, Adam (amsgrad), the
pure target from `agent.targets`, and a soft target update after every step.
"""

from __future__ import annotations

import numpy as np
import torch

from agent.config import TrainConfig
from agent.qnetwork import QNetwork
from agent.replay_buffer import Batch
from agent.targets import double_dqn_target, td_loss


class DoubleDQN:
    """An online network, its slowly-following target copy, and their optimiser.

    Args:
        obs_dim: Observation length.
        n_actions: Number of discrete actions.
        config: The run's config (hidden widths, lr, gamma, tau).
    """

    def __init__(self, obs_dim: int, n_actions: int, config: TrainConfig) -> None:
        self.config = config
        self.n_actions = n_actions
        self.online = QNetwork(obs_dim, n_actions, config.hidden)
        self.target = QNetwork(obs_dim, n_actions, config.hidden)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        # The fused CPU kernel updates all parameters in one call; the per-parameter loop costs
        # more than the arithmetic for a network this small.
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr, amsgrad=True, fused=True)
        self._online_params = list(self.online.parameters())
        self._target_params = list(self.target.parameters())

    @torch.inference_mode()
    def greedy(self, obs: np.ndarray) -> int:
        """Return argmax_a Q_online(obs, a).

        Args:
            obs: ``[obs_dim]`` observation.

        Returns:
            The action index (ties go to the lowest index).
        """
        return int(self.online(torch.from_numpy(obs)).argmax())

    def act(self, obs: np.ndarray, eps: float, rng: np.random.Generator) -> int:
        """Return an epsilon-greedy action.

        Args:
            obs: ``[obs_dim]`` observation.
            eps: Exploration rate.
            rng: The run's generator; it draws once per call, plus once more when exploring.

        Returns:
            The action index.
        """
        if rng.random() < eps:
            return int(rng.integers(self.n_actions))
        return self.greedy(obs)

    def update(self, batch: Batch) -> torch.Tensor:
        """Take one gradient step on a minibatch, then soft-update the target network.

        Args:
            batch: Transitions sampled from the replay buffer.

        Returns:
            The loss (a 0-d tensor; reading it forces no synchronisation until asked).
        """
        with torch.no_grad():
            next_q_online = self.online(batch.next_obs)  # [B, A]
            next_q_target = self.target(batch.next_obs)  # [B, A]
            discounts = torch.pow(self.config.gamma, batch.horizons) if self.config.n_step > 1 else self.config.gamma
            targets = double_dqn_target(batch.rewards, next_q_online, next_q_target, batch.terminated,
                                        discounts)  # [B]
        q_values = self.online(batch.obs)  # [B, A]
        loss = td_loss(q_values, batch.actions, targets)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        with torch.no_grad():
            # target <- target + tau (online - target), all parameters in one foreach kernel.
            torch._foreach_lerp_(self._target_params, self._online_params, self.config.tau)
        return loss.detach()

    def state_dict(self) -> dict[str, object]:
        """Return the networks' and the optimiser's state."""
        return {"online": self.online.state_dict(), "target": self.target.state_dict(),
                "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore `state_dict`'s output.

        Args:
            state: The state.
        """
        self.online.load_state_dict(state["online"])  # type: ignore[arg-type]
        self.target.load_state_dict(state["target"])  # type: ignore[arg-type]
        self.optimizer.load_state_dict(state["optimizer"])  # type: ignore[arg-type]
