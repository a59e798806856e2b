"""The Double-DQN learner: epsilon-greedy acting and one gradient step per env step.

`DoubleDQN.update` reads as CleanRL writes it: the Double-DQN target from `agent.targets` without
gradient, the MSE loss, ``zero_grad(); backward(); step()`` with ``torch.optim.Adam`` (amsgrad), and a
soft target update after every step. ``TrainConfig.fast_update`` swaps the middle for
`fast_gradients`, a hand-written forward and backward pass that computes the same gradients with
fewer and smaller matrix products; the optimiser step and the target update are shared. Given a
reference batches (the sequential protocol's ``agem`` and ``gem`` strategies), the autograd gradient
is projected against theirs before the step (`agent.agem.project`, `agent.gem.project`); given anchors
(``ewc``), `agent.ewc.penalty` joins the loss; given a teacher (``distill``), the mean squared
error between the network's Q-values and the teacher's (its greedy actions lifted clear of the rest,
`held_targets`) joins it, weighted by ``distill_weight``.
"""

from __future__ import annotations

import numpy as np
import torch

from agent import agem, gem
from agent.config import TrainConfig
from agent.ewc import Anchor, empirical_fisher, penalty
from agent.qnetwork import QNetwork
from agent.replay_buffer import Batch
from agent.targets import double_dqn_target, td_loss

FUSED_ADAM = torch.__version__ >= (2, 4)
"""Whether torch has Adam's fused CPU kernel (torch 2.4 added it; the project allows 2.2)."""

HOLD_LEAD = 1e-3
"""How far `DoubleDQN.hold` wants a teacher's greedy action above the rest: a bare lead could flip
between torch's forward pass and acting's numpy one (their float32 sums differ by about 1e-6 here).
Half ``distill_margin`` (0.1) was tried: on the five kitchens, seed 4, two open-fridge rows 0.25
apart in L1 with different greedy actions never got that far apart in 20,000 steps."""


def held_targets(q: torch.Tensor, margin: float) -> torch.Tensor:
    """Return a teacher's Q-values with each row's greedy action lifted to at least ``margin`` above the rest.

    A greedy action only a hair above the runner-up would be lost to the smallest error in fitting
    it, and one flipped action changes the whole rollout after it.

    Args:
        q: ``[M, A]`` the teacher's Q-values.
        margin: How far the greedy action's target stands above the best other action's.

    Returns:
        ``[M, A]``: ``q``, but where a row's greedy action (ties to the lowest index, as in acting) is
        less than ``margin`` above the runner-up, its value is raised to the runner-up's plus ``margin``.
    """
    greedy = q.argmax(dim=1, keepdim=True)
    runner_up = q.scatter(1, greedy, float("-inf")).max(dim=1, keepdim=True).values
    return q.scatter(1, greedy, torch.maximum(q.gather(1, greedy), runner_up + margin))


def argmax_q(arrays: list[np.ndarray], obs: np.ndarray) -> int:
    """Return the greedy action of one observation, from the parameters as numpy arrays.

    Acting is one observation at a time, where numpy's per-call cost is a fraction of torch's
    dispatch; a test checks it against the network's argmax.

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


def mlp(params: list[torch.Tensor], x: torch.Tensor, first: torch.Tensor | None = None
        ) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Run the `QNetwork` forward pass from its parameters, keeping every hidden activation.

    Args:
        params: ``[W1, b1, W2, b2, ...]``, as ``nn.Linear`` stores them.
        x: ``[N, D]`` observations, or ``[N, K]`` of them restricted to some columns.
        first: The first layer's weight for those columns, ``[H, K]``; None means ``W1``.

    Returns:
        ``[N, A]`` Q-values, and the outputs of the hidden layers (after ReLU), first to last.
    """
    hidden = []
    last = len(params) - 2
    for k in range(0, len(params), 2):
        weight = params[k] if k or first is None else first
        x = torch.addmm(params[k + 1], x, weight.t())
        if k < last:
            x = torch.relu(x)
            hidden.append(x)
    return x, hidden


def fast_gradients(online: list[torch.Tensor], target: list[torch.Tensor], batch: Batch,
                   gamma: float) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Return `DoubleDQN.update`'s loss and gradients, by a hand-written forward and backward pass.

    Three savings over autograd: for a network this small the autograd engine's bookkeeping is a
    large share of an update's cost; one online pass over ``[obs; next_obs]`` serves both the loss and the
    Double-DQN argmax; and the first layer uses only the observation columns ever non-zero in the
    replay buffer (`Batch.columns`, about 20-60 of 255-301 in a kitchen), since the others multiply
    zeros. The Q-values are the same up to float summation order; a test checks the update against
    the autograd one.

    Args:
        online: The online network's parameters ``[W1, b1, W2, b2, ...]``.
        target: The target network's parameters, in the same order.
        batch: The minibatch.
        gamma: The discount factor.

    Returns:
        The scalar loss and one gradient per online parameter, in ``online`` order.
    """
    rows = len(batch.obs)
    obs, next_obs, columns = batch.obs, batch.next_obs, batch.columns
    first_online = first_target = None
    if columns is not None:
        obs, next_obs = obs.index_select(1, columns), next_obs.index_select(1, columns)
        first_online, first_target = online[0].index_select(1, columns), target[0].index_select(1, columns)
    both = torch.cat((obs, next_obs))
    q_all, hidden = mlp(online, both, first_online)
    next_q_target, _ = mlp(target, both[rows:], first_target)
    targets = double_dqn_target(batch.rewards, q_all[rows:], next_q_target, batch.terminated,
                                gamma ** batch.horizons)
    # d loss / d Q for the loss's rows: 2 (Q(s, a) - y) / B at the action taken, 0 elsewhere.
    index = batch.actions.unsqueeze(1)  # [B, 1]
    error = q_all[:rows].gather(1, index).squeeze(1) - targets  # [B]
    delta = torch.zeros_like(q_all[:rows]).scatter_(1, index, (2.0 / rows) * error.unsqueeze(1))  # [B, A]
    inputs = [both[:rows]] + [h[:rows] for h in hidden]
    grads: list[torch.Tensor] = []
    for k in range(len(online) // 2 - 1, -1, -1):
        grads.append(delta.sum(0))  # bias [out]
        grads.append(delta.t() @ inputs[k])  # weight [out, in]
        if k:  # back through layer k's weight, then the ReLU before it (its output is > 0 where it passed)
            delta = (delta @ online[2 * k]) * (inputs[k] > 0)
    grads.reverse()
    if columns is not None:  # the skipped columns' weights get a zero gradient
        grads[0] = torch.zeros_like(online[0]).index_copy_(1, columns, grads[0])
    return error.square().mean(), grads


class DoubleDQN:
    """An online network, its slowly-following target copy, and their optimiser.

    Args:
        obs_dim: Observation length.
        n_actions: Number of discrete actions.
        config: The run's config (hidden widths, dueling, lr, gamma, tau, n_step, fast_update).
    """

    def __init__(self, obs_dim: int, n_actions: int, config: TrainConfig) -> None:
        self.config = config
        self.n_actions = n_actions
        self.online = QNetwork(obs_dim, n_actions, config.hidden, config.dueling)
        self.target = QNetwork(obs_dim, n_actions, config.hidden, config.dueling)
        self.target.load_state_dict(self.online.state_dict())
        self.target.requires_grad_(False)
        # fused: one kernel updates every parameter, where the per-tensor loop takes about three times
        # as long for a network this small. The arithmetic is Adam's either way.
        self.optimizer = torch.optim.Adam(self.online.parameters(), lr=config.lr, amsgrad=True, fused=FUSED_ADAM)
        self._online_params = list(self.online.parameters())
        self._target_params = list(self.target.parameters())
        # numpy views of the same memory, which every in-place update keeps current, for `argmax_q`;
        # a dueling network's value head adds the same to every action, so acting leaves it out.
        self._online_arrays = [p.detach().numpy() for p in self.online.layers.parameters()]
        self._target_arrays = [p.detach().numpy() for p in self.target.layers.parameters()]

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

    def update(self, batch: Batch, references: list[Batch] | None = None, anchors: list[Anchor] | None = None,
               teacher: tuple[torch.Tensor, torch.Tensor] | None = None) -> torch.Tensor:
        """Take one gradient step on a minibatch, then soft-update the target network.

        Args:
            batch: Transitions sampled from the replay buffer. An n-step transition's reward is the
                discounted sum of its rewards, and it bootstraps with ``gamma ** horizon``.
            references: Batches from earlier kitchens' memories: the step's gradient is projected so
                that it does not raise their loss to first order, by A-GEM (one batch from all the
                memories) or, with ``strategy="gem"``, GEM (one batch per kitchen). None: no
                projection. Not with ``fast_update``.
            anchors: EWC's earlier kitchens: their penalty (strength ``ewc_lambda``) is added to the loss
                that is differentiated; the loss returned is the TD loss alone. Not with ``fast_update``.
            teacher: ``distill``: ``(obs [M, D], q [M, A])``, earlier kitchens' observations and the Q-values
                their phases ended with; ``distill_weight`` times the mean squared error of the network's
                Q-values against `held_targets` of them (``distill_margin``) joins the loss differentiated.
                Not with ``fast_update``.

        Returns:
            The loss (a 0-d tensor without gradient).
        """
        if self.config.fast_update:
            with torch.no_grad():
                loss, grads = fast_gradients(self._online_params, self._target_params, batch, self.config.gamma)
            for param, grad in zip(self._online_params, grads, strict=True):
                param.grad = grad  # replaces the last step's, so no zero_grad
        else:
            loss = self.loss(batch)
            self.optimizer.zero_grad()
            total = loss
            if anchors:
                total = total + penalty(self._online_params, anchors, self.config.ewc_lambda)
            if teacher is not None:
                total = total + self.config.distill_weight * torch.mean(
                    (self.online(teacher[0]) - held_targets(teacher[1], self.config.distill_margin)) ** 2)
            total.backward()
            if references:
                self._project_gradient(references)
        self.optimizer.step()
        with torch.no_grad():
            # target <- target + tau (online - target)
            for target, online in zip(self._target_params, self._online_params, strict=True):
                target.lerp_(online, self.config.tau)
        return loss.detach()

    def hold(self, teacher: tuple[torch.Tensor, torch.Tensor], max_steps: int) -> tuple[int, bool]:
        """Step on the distillation loss alone until the greedy action is the teacher's at every observation.

        The loss is `update`'s distillation term plus, weighted alike, the mean hinge
        max(0, ``distill_margin`` − lead) on each row's lead of the teacher's greedy action over the
        rest, stepped by a fresh Adam at ``lr``. The greedy action agrees where that lead is more than
        `HOLD_LEAD`. Where it
        agrees at every observation of a kitchen's greedy rollout from its fixed start, that rollout
        plays again as it did. If not every one agrees within ``max_steps``, the network is put back
        as it was.

        Args:
            teacher: ``(obs [M, D], q [M, A])``, as `update` takes it.
            max_steps: The most steps to take.

        Returns:
            The steps taken, and whether every greedy action agreed after them (the network kept).
        """
        obs, q = teacher
        targets = held_targets(q, self.config.distill_margin)
        wanted = q.argmax(dim=1, keepdim=True)
        # The hinge's aim stays clear of HOLD_LEAD even with no margin.
        lead_aim = max(self.config.distill_margin, 2 * HOLD_LEAD)
        before = {k: v.clone() for k, v in self.online.state_dict().items()}
        # An Adam of its own: the run's carries the TD loss's second moments, which would shrink these
        # steps to nothing, and it goes on as it was.
        optimizer = torch.optim.Adam(self.online.parameters(), lr=self.config.lr)
        steps = 0
        while True:
            values = self.online(obs)
            runner_up = values.scatter(1, wanted, float("-inf")).max(dim=1, keepdim=True).values
            lead = values.gather(1, wanted) - runner_up
            agreed = bool(torch.all(lead > HOLD_LEAD))
            if agreed or steps == max_steps:
                break
            optimizer.zero_grad()
            fit = torch.mean((values - targets) ** 2) + torch.mean(torch.relu(lead_aim - lead))
            (self.config.distill_weight * fit).backward()
            optimizer.step()
            steps += 1
        if not agreed:
            # What did not hold is undone: the network goes on as its phase left it.
            with torch.no_grad():
                for name, param in self.online.state_dict().items():
                    param.copy_(before[name])
        return steps, agreed

    def targets(self, batch: Batch) -> torch.Tensor:
        """Return a batch's Double-DQN targets ``[B]`` from the current networks, without gradient."""
        with torch.no_grad():
            next_q_online = self.online(batch.next_obs)
            next_q_target = self.target(batch.next_obs)
            return double_dqn_target(batch.rewards, next_q_online, next_q_target, batch.terminated,
                                     self.config.gamma ** batch.horizons)

    def loss(self, batch: Batch, targets: torch.Tensor | None = None) -> torch.Tensor:
        """Return the TD loss of a batch, with gradient.

        Args:
            batch: The transitions.
            targets: ``[B]`` fixed targets to measure against; None: `targets` of the current networks.

        Returns:
            The 0-d MSE loss.
        """
        return td_loss(self.online(batch.obs), batch.actions, self.targets(batch) if targets is None else targets)

    def _project_gradient(self, references: list[Batch]) -> None:
        """Replace the parameters' gradients by their projection against the reference batches' gradients."""
        params = self._online_params
        grad = torch.cat([p.grad.reshape(-1) for p in params])  # [P]
        rows = []
        for reference in references:
            self.optimizer.zero_grad()
            self.loss(reference).backward()
            rows.append(torch.cat([p.grad.reshape(-1) for p in params]))
        if self.config.strategy == "gem":
            grad = gem.project(grad, torch.stack(rows))  # rows: [K, P]
        else:
            grad = agem.project(grad, rows[0])
        for param, part in zip(params, grad.split([p.numel() for p in params]), strict=True):
            param.grad = part.view_as(param).clone()

    def anchor(self, batches: list[Batch]) -> Anchor:
        """Return EWC's anchor: the online parameters now, and their diagonal empirical Fisher over some batches.

        Args:
            batches: Minibatches of the finished kitchen's memory; each transition's TD-loss gradient
                (against the current networks' targets) counts once in the Fisher's mean.

        Returns:
            The anchor (copies, unaffected by later updates).
        """

        def one(q_values: torch.Tensor, action: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
            return td_loss(q_values.unsqueeze(0), action.unsqueeze(0), target.unsqueeze(0))

        fisher = empirical_fisher(self.online, one, [(b.obs, b.actions, self.targets(b)) for b in batches])
        return Anchor([p.detach().clone() for p in self._online_params], fisher)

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
