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
from agent.targets import double_dqn_target


def first_weight(params: list[torch.Tensor], columns: torch.Tensor | None) -> torch.Tensor:
    """Return the first layer's weight, restricted to the given input columns (all when None).

    The observation is one-hot rows plus a position, so a kitchen's replay buffer leaves most of its
    255-301 columns zero in every row (`Batch.columns` lists the rest, about 20-60). Products with those
    columns are products with zero: dropping them gives the same Q-values, up to float summation
    order, for a fraction of the largest matrix products of an update.
    """
    return params[0] if columns is None else params[0].index_select(1, columns)


def mlp(params: list[torch.Tensor], x: torch.Tensor, columns: torch.Tensor | None = None) -> torch.Tensor:
    """Return the `QNetwork` forward pass from its parameter list ``[W1, b1, W2, b2, ...]``.

    Args:
        params: The parameters, as ``nn.Linear`` stores them.
        x: ``[B, D]`` observations, or ``[B, K]`` of them restricted to ``columns``.
        columns: The input columns ``x`` holds (`Batch.columns`); None means all of them.

    Returns:
        ``[B, A]`` Q-values.
    """
    last = len(params) - 2
    for k in range(0, len(params), 2):
        weight = first_weight(params, columns) if k == 0 else params[k]
        x = torch.addmm(params[k + 1], x, weight.t())
        if k < last:
            x = torch.relu(x)
    return x


def forward_cache(params: list[torch.Tensor], x: torch.Tensor, columns: torch.Tensor | None = None
                  ) -> tuple[torch.Tensor, list[torch.Tensor], list[torch.Tensor]]:
    """Run the MLP forward and keep what backprop needs: each layer's input and pre-activation.

    Args:
        params: ``[W1, b1, W2, b2, ...]``, as ``nn.Linear`` stores them.
        x: ``[N, D]`` observations, or ``[N, K]`` of them restricted to ``columns``.
        columns: The input columns ``x`` holds; None means all of them.

    Returns:
        ``[N, A]`` Q-values, the inputs of every layer, and the pre-activations of the hidden layers.
    """
    inputs, pre = [x], []
    last = len(params) - 2
    for k in range(0, len(params), 2):
        weight = first_weight(params, columns) if k == 0 else params[k]
        z = torch.addmm(params[k + 1], x, weight.t())  # [N, out]
        if k < last:
            pre.append(z)
            x = torch.relu(z)
            inputs.append(x)
        else:
            x = z
    return x, inputs, pre


def backward(params: list[torch.Tensor], q_values: torch.Tensor, inputs: list[torch.Tensor],
             pre: list[torch.Tensor], actions: torch.Tensor, targets: torch.Tensor,
             columns: torch.Tensor | None = None) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Return the TD loss of `td_loss` and its gradient for every parameter, by hand-written backprop.

    For a network this small the autograd engine's bookkeeping costs more than the arithmetic; a test
    checks this against autograd.

    Args:
        params: ``[W1, b1, W2, b2, ...]``.
        q_values: ``[B, A]`` from `forward_cache`.
        inputs: Layer inputs from `forward_cache` (their first ``B`` rows are used).
        pre: Hidden pre-activations from `forward_cache` (first ``B`` rows).
        actions: ``[B]`` int64 actions taken.
        targets: ``[B]`` targets.
        columns: The input columns the forward pass used; the first layer's gradient is zero elsewhere.

    Returns:
        The scalar loss and one gradient per parameter, in ``params`` order.
    """
    rows = len(targets)
    index = actions.unsqueeze(1)  # [B, 1]
    error = q_values[:rows].gather(1, index).squeeze(1) - targets  # [B]
    loss = error.square().mean()
    delta = torch.zeros_like(q_values[:rows]).scatter_(1, index, (2.0 / rows) * error.unsqueeze(1))  # [B, A]
    grads: list[torch.Tensor] = []
    for k in range(len(params) // 2 - 1, -1, -1):
        grads.append(delta.sum(0))  # bias [out]
        grads.append(delta.t() @ inputs[k][:rows])  # weight [out, in]
        if k:
            delta = (delta @ params[2 * k]) * (pre[k - 1][:rows] > 0)
    grads.reverse()
    if columns is not None:
        grads[0] = torch.zeros_like(params[0]).index_copy_(1, columns, grads[0])
    return loss, grads


def mse_gradients(params: list[torch.Tensor], obs: torch.Tensor, actions: torch.Tensor,
                  targets: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Return the TD loss and its gradients on ``obs``: `forward_cache` then `backward`.

    Args:
        params: ``[W1, b1, W2, b2, ...]``.
        obs: ``[B, D]`` observations.
        actions: ``[B]`` int64 actions taken.
        targets: ``[B]`` targets.

    Returns:
        The scalar loss and one gradient per parameter.
    """
    return backward(params, *forward_cache(params, obs), actions, targets)


def argmax_q(arrays: list[np.ndarray], obs: np.ndarray) -> int:
    """Return the greedy action of one observation, from the parameters as numpy arrays.

    Args:
        arrays: ``[W1, b1, W2, b2, ...]`` as numpy views of the parameters.
        obs: ``[obs_dim]`` observation.

    Returns:
        argmax_a Q(obs, a) (ties go to the lowest index).
    """
    x = obs
    last = len(arrays) - 2
    for k in range(0, len(arrays), 2):
        x = arrays[k] @ x + arrays[k + 1]
        if k < last:
            x = np.maximum(x, 0.0)
    return int(np.argmax(x))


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
        # numpy views of the same memory, for one observation at a time: numpy's per-call cost is a
        # fraction of torch's dispatch, which dominates a 1-row forward pass.
        self._online_arrays = [p.detach().numpy() for p in self._online_params]
        self._target_arrays = [p.detach().numpy() for p in self._target_params]
        self._adam: tuple[list[torch.Tensor], ...] | None = None

    def greedy(self, obs: np.ndarray) -> int:
        """Return argmax_a Q_online(obs, a).

        Args:
            obs: ``[obs_dim]`` observation.

        Returns:
            The action index (ties go to the lowest index).
        """
        return argmax_q(self._online_arrays, obs)

    def greedy_target(self, obs: np.ndarray) -> int:
        """Return argmax_a Q_target(obs, a), the greedy policy of the averaged weights.

        Args:
            obs: ``[obs_dim]`` observation.

        Returns:
            The action index (ties go to the lowest index).
        """
        return argmax_q(self._target_arrays, obs)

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
            rows = len(batch.obs)
            # One online pass over [obs; next_obs] serves both the loss and the Double-DQN argmax; plain
            # tensor calls skip nn.Module.__call__, whose hooks cost more than the math here.
            both = torch.cat((batch.obs, batch.next_obs))
            columns = batch.columns
            if columns is not None:
                both = both.index_select(1, columns)
            q_all, inputs, pre = forward_cache(self._online_params, both, columns)
            next_q_target = mlp(self._target_params, both[rows:], columns)  # [B, A]
            discounts = torch.pow(self.config.gamma, batch.horizons) if self.config.n_step > 1 else self.config.gamma
            targets = double_dqn_target(batch.rewards, q_all[rows:], next_q_target, batch.terminated,
                                        discounts)  # [B]
            loss, grads = backward(self._online_params, q_all, inputs, pre, batch.actions, targets, columns)
            self._adam_step(grads)
        with torch.no_grad():
            # target <- target + tau (online - target), all parameters in one foreach kernel.
            torch._foreach_lerp_(self._target_params, self._online_params, self.config.tau)
        return loss

    def _adam_step(self, grads: list[torch.Tensor]) -> None:
        """Apply Adam (amsgrad) with the optimiser's own state, calling its fused kernel directly.

        The first step goes through ``optimizer.step()``, which creates the state; later steps skip
        the wrapper (hooks, profiling, grouping), which costs several times the kernel. A test checks
        that the parameters match ``optimizer.step()`` exactly.
        """
        if self._adam is None:
            for param, grad in zip(self._online_params, grads, strict=True):
                param.grad = grad
            self.optimizer.step()
            group = self.optimizer.param_groups[0]
            states = [self.optimizer.state[p] for p in self._online_params]
            self._adam = ([st["exp_avg"] for st in states], [st["exp_avg_sq"] for st in states],
                          [st["max_exp_avg_sq"] for st in states], [st["step"] for st in states], group)
            return
        exp_avgs, exp_avg_sqs, max_sqs, steps, group = self._adam
        beta1, beta2 = group["betas"]
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(self._online_params, grads, exp_avgs, exp_avg_sqs, max_sqs, steps, amsgrad=True,
                           lr=group["lr"], beta1=beta1, beta2=beta2, weight_decay=group["weight_decay"],
                           eps=group["eps"], maximize=False)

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
        self._adam = None
