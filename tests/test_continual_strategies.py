from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import torch

from agent.agem import project
from agent.config import TrainConfig
from agent.learner import HOLD_LEAD, DoubleDQN, held_targets
from agent.memories import Memory
from agent.replay_buffer import Batch, ReplayBuffer
from agent.replay_mixing import memory_batch, mixed_batch, split_evenly

OBS = 8


def test_agem_projects_a_conflicting_gradient_onto_the_reference_plane():
    g, ref = torch.tensor([1.0, 0.0]), torch.tensor([-1.0, 1.0])
    # g.ref = -1 < 0: g - (-1 / 2) ref = (0.5, 0.5).
    projected = project(g, ref)
    assert torch.allclose(projected, torch.tensor([0.5, 0.5]))
    assert float(projected @ ref) == pytest.approx(0.0)


@pytest.mark.parametrize("g", [[1.0, 1.0], [1.0, 2.0], [0.0, 0.0]])
def test_agem_leaves_a_gradient_that_agrees_with_the_reference_unchanged(g):
    g = torch.tensor(g)
    assert torch.equal(project(g, torch.tensor([1.0, -0.5])), g)


def _buffer(marker: float, rows: int = 40) -> ReplayBuffer:
    buffer = ReplayBuffer(100, OBS)
    rng = np.random.default_rng(int(marker))
    for i in range(rows):
        obs = np.zeros(OBS, np.float32)
        obs[0], obs[1 + i % (OBS - 1)] = marker, 1.0
        buffer.add(obs, int(rng.integers(3)), float(rng.normal()), obs, terminated=i % 7 == 0, truncated=False)
    return buffer


def test_replay_batches_take_half_from_the_current_buffer_and_split_the_rest_evenly():
    current = _buffer(0.0)
    memories = [Memory.from_buffer(_buffer(m), 30) for m in (1.0, 2.0, 3.0)]
    rng = np.random.default_rng(0)
    batch = mixed_batch(current, memories, 64, rng)
    markers = batch.obs[:, 0].tolist()
    assert [markers.count(m) for m in (0.0, 1.0, 2.0, 3.0)] == [32, 11, 11, 10]
    assert batch.columns is None and len(batch.actions) == 64
    odd = mixed_batch(current, memories[:2], 7, rng).obs[:, 0].tolist()
    assert [odd.count(m) for m in (0.0, 1.0, 2.0)] == [4, 2, 1]
    # Without earlier kitchens a replay batch is the buffer's own sample, drawn the same way.
    alone = mixed_batch(current, [], 16, np.random.default_rng(5))
    assert torch.equal(alone.obs, current.sample(16, np.random.default_rng(5)).obs)
    reference = memory_batch(memories, 64, rng).obs[:, 0].tolist()
    assert [reference.count(m) for m in (1.0, 2.0, 3.0)] == [22, 21, 21]
    assert split_evenly(5, 3) == [2, 2, 1] and split_evenly(2, 3) == [1, 1, 0]


def _flat_grad(learner: DoubleDQN) -> torch.Tensor:
    return torch.cat([p.grad.reshape(-1) for p in learner.online.parameters()])


def test_an_agem_update_steps_along_a_gradient_orthogonal_to_the_memories_one():
    config = TrainConfig(hidden=(16,), lr=1e-2)
    batch = _buffer(1.0).sample(32, np.random.default_rng(0))
    # Rewards far below the batch's pull its Q-values the other way: the two gradients conflict.
    reference = batch._replace(rewards=batch.rewards - 50.0)
    torch.manual_seed(0)
    agem = DoubleDQN(OBS, 3, config)
    probe = DoubleDQN(OBS, 3, config)
    probe.load_state_dict(agem.state_dict())
    probe.loss(reference).backward()
    g_ref = _flat_grad(probe)
    probe.optimizer.zero_grad()
    probe.loss(batch).backward()
    assert float(_flat_grad(probe) @ g_ref) < 0
    agem.update(batch, [reference])
    assert float(_flat_grad(agem) @ g_ref) == pytest.approx(0.0, abs=1e-6 * float(g_ref @ g_ref))
    # A reference that agrees (the batch itself) changes nothing: the same step as without one.
    torch.manual_seed(0)
    plain, same = DoubleDQN(OBS, 3, config), DoubleDQN(OBS, 3, config)
    same.load_state_dict(plain.state_dict())
    plain.update(batch)
    same.update(batch, [batch])
    for a, b in zip(plain.online.parameters(), same.online.parameters(), strict=True):
        assert torch.equal(a, b)


def _record(probe_interval: int):
    from agent.continual import ContinualRecord

    config = TrainConfig(kitchens=("grab-apple", "coffee-on"), protocol="sequential", obs_mode="goal",
                         batch_size=16, learning_starts=16, hidden=(16,), probe_interval=probe_interval)
    return ContinualRecord(config, "unused")


@pytest.mark.parametrize("shift, raised", [(0.0, 0), (-20.0, 1)])
def test_the_probe_counts_an_update_that_raises_the_earlier_kitchens_loss(shift, raised):
    record = _record(probe_interval=1)
    buffer = _buffer(1.0)
    buffer.rewards[:] = 10.0  # every step pulls Q up, towards 10
    memory = Memory.from_buffer(buffer, 40)
    # The same transitions: with the same rewards the step lowers their loss; with rewards of -10 it raises it.
    record.memories = {0: Memory({**memory.arrays, "rewards": memory.arrays["rewards"] + shift})}
    torch.manual_seed(0)
    learner = DoubleDQN(OBS, 3, record.config)
    record.learn(learner, buffer, 1, np.random.default_rng(0))
    assert record.raised == [[0, 0], [1, raised]] and record.updates == [0, 1]


def test_the_probe_measures_every_kth_update_and_never_changes_training():
    runs = {}
    for interval in (1, 3):
        record = _record(probe_interval=interval)
        record.memories = {0: Memory.from_buffer(_buffer(2.0), 40)}
        torch.manual_seed(0)
        learner = DoubleDQN(OBS, 3, record.config)
        rng = np.random.default_rng(0)
        for _ in range(7):
            record.learn(learner, _buffer(1.0), 1, rng)
        runs[interval] = (record.raised[1][0], torch.cat([p.reshape(-1) for p in learner.online.parameters()]))
    assert runs[1][0] == 7 and runs[3][0] == 3  # updates 0, 3 and 6
    assert torch.equal(runs[1][1], runs[3][1])


def test_the_ewc_penalty_and_its_gradient_match_the_hand_computed_values():
    from agent.ewc import Anchor, penalty

    theta = torch.tensor([1.0, 2.0], requires_grad=True)
    anchor = Anchor([torch.tensor([0.0, 0.0])], [torch.tensor([1.0, 3.0])])
    # 2/2 (1 * 1^2 + 3 * 2^2) = 13; its gradient is lambda F (theta - theta*) = (2, 12).
    value = penalty([theta], [anchor], 2.0)
    value.backward()
    assert float(value.detach()) == pytest.approx(13.0) and theta.grad.tolist() == [2.0, 12.0]
    # Two anchors add; none gives 0.
    other = Anchor([torch.tensor([1.0, 1.0])], [torch.tensor([4.0, 0.5])])
    assert float(penalty([theta], [anchor, other], 2.0).detach()) == pytest.approx(13.0 + 0.5)
    assert float(penalty([theta], [], 2.0).detach()) == 0.0


def test_the_fisher_estimate_is_the_mean_of_per_sample_squared_gradients():
    config = TrainConfig(hidden=(4,))
    torch.manual_seed(0)
    learner = DoubleDQN(OBS, 3, config)
    memory = Memory.from_buffer(_buffer(1.0), 40)
    batches = [memory.sample(3, np.random.default_rng(i)) for i in range(2)]
    anchor = learner.anchor(batches)
    # By hand: each of the six transitions' own gradient, squared, then their mean.
    squares, means = [], []
    for batch in batches:
        for i in range(3):
            learner.optimizer.zero_grad()
            learner.loss(Batch(*(column[i:i + 1] for column in batch[:-1]))).backward()
            squares.append([p.grad.square() for p in learner.online.parameters()])
        learner.optimizer.zero_grad()
        learner.loss(batch).backward()
        means.append([p.grad.square() for p in learner.online.parameters()])
    for k, got in enumerate(anchor.fisher):
        want = torch.stack([s[k] for s in squares]).mean(0)
        assert torch.allclose(got, want, rtol=1e-5, atol=1e-9)
    # Not the square of each minibatch's mean gradient, the estimate this replaced.
    assert not all(torch.allclose(got, torch.stack([m[k] for m in means]).mean(0))
                   for k, got in enumerate(anchor.fisher))
    assert all(torch.equal(a, p) for a, p in zip(anchor.params, learner.online.parameters(), strict=True))
    # Deterministic: the same batches give the same estimate.
    assert all(torch.equal(a, b) for a, b in zip(learner.anchor(batches).fisher, anchor.fisher, strict=True))


def test_an_ewc_update_is_pulled_towards_the_anchor_and_unchanged_at_it():
    config = TrainConfig(kitchens=("grab-apple", "coffee-on"), protocol="sequential", obs_mode="goal",
                         strategy="ewc", hidden=(16,), lr=1e-2, ewc_lambda=1e6)
    batch = _buffer(1.0).sample(32, np.random.default_rng(0))
    torch.manual_seed(0)
    plain, at_anchor, pulled = (DoubleDQN(OBS, 3, config) for _ in range(3))
    for learner in (at_anchor, pulled):
        learner.load_state_dict(plain.state_dict())
    here = at_anchor.anchor([batch])
    # At the anchor the penalty's gradient is zero: the same step as without it.
    plain.update(batch)
    at_anchor.update(batch, anchors=[here])
    for a, b in zip(plain.online.parameters(), at_anchor.online.parameters(), strict=True):
        assert torch.equal(a, b)
    # An anchor away from the weights, with a strong penalty, draws the step towards it.
    away = type(here)([p + 1.0 for p in here.params], [torch.ones_like(p) for p in here.params])

    def distance(learner):
        return sum(float((p.detach() - a).square().sum()) for p, a in zip(learner.online.parameters(), away.params,
                                                                  strict=True))

    before = distance(pulled)
    pulled.update(batch, anchors=[away])
    assert distance(pulled) < before


def test_gem_satisfies_every_constraint_and_moves_the_gradient_least():
    from agent import gem

    rng = np.random.default_rng(3)
    g = torch.tensor(rng.normal(size=50), dtype=torch.float32)
    refs = torch.tensor(rng.normal(size=(4, 50)), dtype=torch.float32)
    refs[0] = -g + 0.1 * refs[0]  # one kitchen that conflicts for sure
    z = gem.project(g, refs)
    assert (refs @ g < 0).any() and bool((refs @ z >= -1e-4 * g.norm() * refs.norm(dim=1)).all())
    # The closest feasible point: nudging it towards g breaks a constraint, and it is no farther than
    # another feasible point (the zero step).
    assert (refs @ (z + 0.01 * (g - z)) < 0).any() or torch.allclose(z, g)
    assert float((z - g).norm()) <= float(g.norm())
    # A gradient that already agrees with every kitchen is unchanged.
    assert torch.equal(gem.project(refs[1].abs(), refs[1:2].abs()), refs[1].abs())


def test_gems_projection_meets_the_kkt_conditions_of_its_quadratic_program():
    from agent import gem

    rng = np.random.default_rng(7)
    g = torch.tensor(rng.normal(size=40), dtype=torch.float32)
    refs = torch.tensor(rng.normal(size=(5, 40)), dtype=torch.float32)
    refs[:2] = -g + 0.3 * refs[:2]  # two kitchens that conflict for sure
    z = gem.project(g, refs).double()
    G, g = refs.double(), g.double()
    # Stationarity: z = g + G^T v for some v, recovered by least squares (G has full row rank).
    v = torch.linalg.lstsq(G.T, (z - g).unsqueeze(1)).solution.squeeze(1)
    scale = float(g.norm())
    assert torch.allclose(G.T @ v, z - g, atol=1e-5 * scale)
    Gz = G @ z
    tol = 1e-5 * scale * float(G.norm(dim=1).max())
    assert bool((v >= -1e-6).all()), v  # dual feasibility
    assert bool((Gz >= -tol).all()), Gz  # primal feasibility
    assert torch.allclose(v * Gz, torch.zeros_like(v), atol=tol)  # complementary slackness
    assert float(v.max()) > 0.1  # a constraint is active: z is not g, and not the zero step


def test_gem_with_one_earlier_kitchen_is_agem():
    from agent import gem

    g, ref = torch.tensor([1.0, 0.0, 2.0]), torch.tensor([-1.0, 1.0, -0.5])
    assert float(g @ ref) < 0
    assert torch.allclose(gem.project(g, ref.unsqueeze(0)), project(g, ref), atol=1e-6)


def test_held_targets_lift_a_greedy_action_too_close_to_the_runner_up_and_leave_the_rest():
    q = torch.tensor([[-1.0, -0.95, -2.0],  # greedy 1, 0.05 above: lifted to -1.0 + 0.2
                      [0.0, -1.0, -3.0],    # greedy 0, a full 1.0 clear: unchanged
                      [0.5, 0.5, 0.1]])     # a tie: the lowest index is greedy, as in acting
    assert torch.allclose(held_targets(q, 0.2), torch.tensor([[-1.0, -0.8, -2.0], [0.0, -1.0, -3.0],
                                                              [0.7, 0.5, 0.1]]))
    assert torch.equal(held_targets(q, 0.0), q)


def _distilling(**changes) -> TrainConfig:
    return TrainConfig(kitchens=("grab-apple", "coffee-on"), protocol="sequential", obs_mode="goal",
                       strategy="distill", hidden=(16,), lr=1e-2, batch_size=16, learning_starts=16, **changes)


def test_a_distill_update_differentiates_the_td_loss_plus_the_weighted_squared_error_to_the_teacher():
    config = _distilling(distill_weight=3.0)
    batch = _buffer(1.0).sample(32, np.random.default_rng(0))
    teacher_obs = _buffer(2.0).sample(5, np.random.default_rng(1)).obs
    teacher_q = torch.tensor(np.random.default_rng(2).normal(size=(5, 3)), dtype=torch.float32)
    torch.manual_seed(0)
    learner, probe = DoubleDQN(OBS, 3, config), DoubleDQN(OBS, 3, config)
    start = copy.deepcopy(learner.state_dict())
    probe.load_state_dict(start)
    # The TD loss plus 3 x the mean, over rows and actions, of (Q - held q)^2.
    held = held_targets(teacher_q, 0.2)
    (probe.loss(batch) + 3.0 * ((probe.online(teacher_obs) - held) ** 2).mean()).backward()
    learner.update(batch, teacher=(teacher_obs, teacher_q))
    assert torch.allclose(_flat_grad(learner), _flat_grad(probe), atol=1e-6)
    plain = DoubleDQN(OBS, 3, config)
    plain.load_state_dict(start)
    plain.update(batch)  # the same step without a teacher
    assert not torch.allclose(_flat_grad(learner), _flat_grad(plain), atol=1e-4)


def test_distill_samples_the_buffer_alone_and_holds_every_other_finished_kitchens_teacher():
    from agent.continual import ContinualRecord
    from agent.memories import Teacher

    record = ContinualRecord(_distilling(), "unused")
    taught = {k: Teacher(np.full((k + 2, OBS), k, np.float32), np.full((k + 2, 3), -k, np.float32)) for k in (0, 1)}
    record.memories = {k: Memory.from_buffer(_buffer(5.0 + k), 40, taught[k]) for k in (0, 1)}
    current = _buffer(1.0)
    batch, references = record.batches(current, 1, np.random.default_rng(0))
    assert references is None
    assert torch.equal(batch.obs, current.sample(16, np.random.default_rng(0)).obs)
    obs, q = record.teacher(1)  # kitchen 1 trains again: only kitchen 0's teacher holds
    assert obs.shape == (2, OBS) and torch.all(obs == 0) and torch.all(q == 0)
    record.memories[2] = Memory.from_buffer(_buffer(7.0), 40)  # a memory without a teacher adds none
    obs, q = record.teacher(3)
    assert obs[:, 0].tolist() == [0.0, 0.0, 1.0, 1.0, 1.0] and q[:, 0].tolist() == [0, 0, -1, -1, -1]
    for strategy in ("replay", "finetune", "ewc"):
        other = ContinualRecord(dataclasses.replace(record.config, strategy=strategy, distill_weight=10.0), "unused")
        other.memories = record.memories
        assert other.teacher(3) is None


def _lead(learner: DoubleDQN, obs: torch.Tensor, wanted: torch.Tensor) -> torch.Tensor:
    """Each row's Q-value of its wanted action minus the best other action's."""
    with torch.no_grad():
        values = learner.online(obs)
    others = values.scatter(1, wanted[:, None], float("-inf")).max(dim=1).values
    return values.gather(1, wanted[:, None])[:, 0] - others


def test_hold_steps_until_every_teacher_action_leads_and_leaves_the_runs_adam_be():
    torch.manual_seed(0)
    learner, teacher = DoubleDQN(OBS, 3, _distilling()), DoubleDQN(OBS, 3, _distilling())
    obs = torch.tensor(np.random.default_rng(3).normal(size=(6, OBS)), dtype=torch.float32)
    with torch.no_grad():
        q = teacher.online(obs)
    wanted = q.argmax(dim=1)
    learner.update(_buffer(1.0).sample(16, np.random.default_rng(0)))  # the run's Adam has moments
    assert not torch.all(_lead(learner, obs, wanted) > HOLD_LEAD)  # the two networks disagree somewhere
    adam = copy.deepcopy(learner.optimizer.state_dict()["state"])
    steps, agreed = learner.hold((obs, q), 500)
    assert agreed and 0 < steps < 500
    assert torch.all(_lead(learner, obs, wanted) > HOLD_LEAD)
    assert [learner.greedy(row.numpy()) for row in obs] == wanted.tolist()
    after = learner.optimizer.state_dict()["state"]
    assert adam and all(torch.equal(after[i][k], v) for i, moments in adam.items() for k, v in moments.items())
    # Already agreeing: no step.
    assert learner.hold((obs, q), 500) == (0, True)


def test_hold_puts_the_network_back_when_it_cannot_agree_in_its_steps():
    torch.manual_seed(0)
    learner = DoubleDQN(OBS, 3, _distilling())
    # One observation, twice, with two different greedy actions: no network agrees with both.
    obs = torch.ones(2, OBS)
    q = torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    start = copy.deepcopy(learner.online.state_dict())
    assert learner.hold((obs, q), 50) == (50, False)
    assert all(torch.equal(v, start[k]) for k, v in learner.online.state_dict().items())
