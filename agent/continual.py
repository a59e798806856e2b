"""The sequential protocol's record: earlier kitchens' memories, the batches they give, and R.

One `ContinualRecord` follows a sequential run. Before the first phase it scores the randomly
initialised network on every kitchen (the baseline b of forward transfer). When a phase ends it keeps
the phase's kitchen's memory (`agent.memories`, written to ``memories/<kitchen>.npz``) and, for
``ewc``, its anchor (`agent.ewc`, in the resumable state), scores the
greedy policy on every kitchen of the sequence, seen or not, and rewrites ``continual.json``: the
kitchens, the strategy, the performance matrices R[i][j] (after phase i, on kitchen j) of success
(completed with 0 fails) and of the optimal-action ratio (optimal ÷ actions on success, else 0), and
their P, F, BWT and FWT (`agent.continual_metrics`) once every kitchen has had its phase. An online
adaptation run's record also holds the kitchens it inherits (their memories from the first phase
on), the ``before`` row of the network it starts from, and what those kitchens lost by the end.

It also measures the paper's claim that an update "does not increase the loss on previous
environment": in every phase after the first (an adaptation run's first too), every
``probe_interval``-th update is checked on a
fixed probe batch from the earlier kitchens' memories, drawn by its own generator so that measuring
never changes training. The update counts as raising the loss when the probe's TD loss, against
targets fixed before the update, is higher after it.
"""

from __future__ import annotations

import json
import os
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agent.config import TrainConfig
from agent.continual_metrics import lost, transfer_metrics
from agent.evaluate import greedy_rollout, zero_shot_row
from agent.ewc import Anchor
from agent.learner import DoubleDQN
from agent.memories import Memory, Teacher, load_memory, memory_path
from agent.replay_buffer import Batch, ReplayBuffer
from agent.replay_mixing import memory_batch, mixed_batch
from agent.rundir import CONTINUAL, kitchen_names
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.env.kitchen_env import KitchenEnv

SCORES = ("success", "optimal_ratio")
"""The two scores of each performance matrix, as `zero_shot_row` names them."""


def _recording(policy: Callable[[np.ndarray], int], into: list[np.ndarray]) -> Callable[[np.ndarray], int]:
    """Return ``policy`` acting as before, but keeping a float32 copy of every observation it sees."""

    def act(obs: np.ndarray) -> int:
        into.append(obs.astype(np.float32, copy=True))
        return policy(obs)

    return act


class ContinualRecord:
    """The memories and evaluations of one sequential run.

    Args:
        config: The run's config (``protocol="sequential"``).
        run_dir: The run directory.

    Attributes:
        trained: The kitchen index each phase trains (the sequence, ``repeat`` times; an adaptation
            run's kitchens after its ``inherited`` ones).
        baseline: The untrained network's `zero_shot_row` per kitchen, once `start` has run.
        before: An adaptation run's `zero_shot_row` per kitchen of the network it starts from, once
            `agent.adaptation_start.adopt` has run; None otherwise.
        to_optimal: Per finished phase, its episodes when its final streak of optimal evaluations
            began (None: its last evaluation was not optimal).
        held: ``distill_consolidate``: per finished phase, the steps `DoubleDQN.hold` took as it ended
            and whether every teacher's greedy actions agreed after them.
        rows: One list of `zero_shot_row` per finished phase, one per kitchen.
        memories: The finished kitchens' memories, by kitchen index.
        anchors: ``ewc``: the finished kitchens' anchors, by kitchen index.
        updates: Updates in each phase so far.
        raised: Per phase, ``[probed, raised]``: updates probed, and those that raised the probe's loss.
    """

    def __init__(self, config: TrainConfig, run_dir: str | os.PathLike[str]) -> None:
        self.config = config
        self.run_dir = Path(run_dir)
        self.names = kitchen_names(config)
        self.trained = [i for _ in range(config.repeat) for i in range(config.inherited, len(self.names))]
        self.baseline: list[dict[str, Any]] | None = None
        self.before: list[dict[str, Any]] | None = None
        self.to_optimal: list[int | None] = []
        self.held: list[dict[str, Any]] = []
        self.rows: list[list[dict[str, Any]]] = []
        self.memories: dict[int, Memory] = {}
        self.anchors: dict[int, Anchor] = {}
        self.updates: list[int] = []
        self.raised: list[list[int]] = []
        self._probe: tuple[int, Batch | None] | None = None

    def earlier(self, kitchen: int) -> list[Memory]:
        """Return the memories of every finished kitchen but ``kitchen``, in the config's order."""
        return [self.memories[j] for j in sorted(self.memories) if j != kitchen]

    def batches(self, buffer: ReplayBuffer, kitchen: int, rng: np.random.Generator
                ) -> tuple[Batch, list[Batch] | None]:
        """Draw one update's batch, and the projection's reference batches, by the run's strategy.

        Args:
            buffer: The current phase's replay buffer.
            kitchen: The kitchen the phase trains.
            rng: The run's generator.

        Returns:
            ``(batch, references)``: ``replay`` mixes the earlier memories into the batch
            (`mixed_batch`); ``agem`` draws one reference batch from them all (`memory_batch`),
            ``gem`` one of B transitions from each; None before any other kitchen has finished,
            and for ``finetune``, ``ewc`` and ``distill`` (which sample the buffer alone).
        """
        size = self.config.batch_size
        earlier = self.earlier(kitchen)
        if self.config.strategy == "replay":
            return mixed_batch(buffer, earlier, size, rng), None
        batch = buffer.sample(size, rng)
        if self.config.strategy == "agem" and earlier:
            return batch, [memory_batch(earlier, size, rng)]
        if self.config.strategy == "gem" and earlier:
            return batch, [m.sample(size, rng) for m in earlier]
        return batch, None

    def teacher(self, kitchen: int) -> tuple[torch.Tensor, torch.Tensor] | None:
        """``distill``: every other finished kitchen's `Teacher`, joined; None for other strategies or before one."""
        teachers = self._teachers(kitchen)
        if self.config.strategy != "distill" or not teachers:
            return None
        return _joined(teachers)

    def _teachers(self, kitchen: int) -> list[Teacher]:
        """Return the teachers of every finished kitchen but ``kitchen`` that has one, in the config's order."""
        return [m.teacher for m in self.earlier(kitchen) if m.teacher is not None]

    def learn(self, learner: DoubleDQN, buffer: ReplayBuffer, phase: int, rng: np.random.Generator) -> None:
        """Take one update of a phase with the strategy's batches, probing it every ``probe_interval`` updates.

        Args:
            learner: The run's network.
            buffer: The phase's replay buffer.
            phase: The phase.
            rng: The run's generator (the probe draws from its own).
        """
        self._count_phases(phase + 1)
        probe = self._probe_batch(phase) if self.updates[phase] % self.config.probe_interval == 0 else None
        targets = before = None
        if probe is not None:
            targets = learner.targets(probe)
            with torch.no_grad():
                before = float(learner.loss(probe, targets))
        kitchen = self.trained[phase]
        batch, reference = self.batches(buffer, kitchen, rng)
        anchors = [self.anchors[j] for j in sorted(self.anchors) if j != kitchen]
        learner.update(batch, reference, anchors or None, self.teacher(kitchen))
        if probe is not None:
            with torch.no_grad():
                after = float(learner.loss(probe, targets))
            self.raised[phase][0] += 1
            self.raised[phase][1] += int(after > before)
        self.updates[phase] += 1

    def _count_phases(self, phases: int) -> None:
        """Give the first ``phases`` phases their update and probe counters (a phase may take no update)."""
        while len(self.updates) < phases:
            self.updates.append(0)
            self.raised.append([0, 0])

    def _probe_batch(self, phase: int) -> Batch | None:
        """The phase's fixed probe batch from the other kitchens' memories (None while no other kitchen has one)."""
        if self._probe is None or self._probe[0] != phase:
            earlier = self.earlier(self.trained[phase])
            rng = np.random.default_rng([self.config.seed, zlib.crc32(b"probe"), phase])
            self._probe = (phase, memory_batch(earlier, self.config.batch_size, rng) if earlier else None)
        return self._probe[1]

    def score(self, policy: Callable[[np.ndarray], int], optimal: list[int],
              seen: dict[int, list[np.ndarray]] | None = None) -> list[dict[str, Any]]:
        """Roll the greedy policy out once from every kitchen's fixed start.

        Args:
            policy: Observation to action.
            optimal: Each kitchen's optimal plan length, in the config's order.
            seen: Kitchen indices whose rollout's observations to collect, into the lists given.

        Returns:
            One `zero_shot_row` per kitchen.
        """
        rows = []
        seen = seen or {}
        for k, (scene, name, length) in enumerate(zip(self.config.kitchens, self.names, optimal, strict=True)):
            env = KitchenEnv.from_config(self.config.env_config(scene))
            act = _recording(policy, seen[k]) if k in seen else policy
            try:
                rows.append(zero_shot_row(name, greedy_rollout(env, act, self.config.max_steps), length))
            finally:
                env.close()
        return rows

    def start(self, policy: Callable[[np.ndarray], int], optimal: list[int]) -> None:
        """Score the untrained network: the baseline b of forward transfer."""
        self.baseline = self.score(policy, optimal)

    def end_phase(self, kitchen: int, buffer: ReplayBuffer, learner: DoubleDQN, optimal: list[int]) -> None:
        """Keep the finished phase's memory (and anchor), score every kitchen, and rewrite ``continual.json``.

        Args:
            kitchen: The kitchen the phase trained.
            buffer: Its replay buffer.
            learner: The network after the phase.
            optimal: Each kitchen's optimal plan length.
        """
        phase = len(self.rows)
        observed: list[np.ndarray] = []
        row = self.score(learner.greedy, optimal, {kitchen: observed})
        obs = np.stack(observed)
        with torch.no_grad():
            q = learner.online(torch.from_numpy(obs)).numpy()
        teacher = Teacher(obs, q)
        if self.config.distill_consolidate:
            steps, agreed = learner.hold(_joined([*self._teachers(kitchen), teacher]), self.config.distill_consolidate)
            self.held.append({"steps": steps, "held": agreed})
            if agreed and steps:
                # The network that carries on, and is scored, is the one that held.
                row = self.score(learner.greedy, optimal)
        memory = Memory.from_buffer(buffer, self.config.memory_size, teacher)
        memory.save(memory_path(self.run_dir, self.names[kitchen]), self.config.obs_mode)
        self.memories[kitchen] = memory
        if self.config.strategy == "ewc":
            # Its own generator: the Fisher's minibatches leave the run's stream as it was.
            rng = np.random.default_rng([self.config.seed, zlib.crc32(b"fisher"), phase])
            self.anchors[kitchen] = learner.anchor([memory.sample(self.config.batch_size, rng)
                                                    for _ in range(self.config.fisher_batches)])
        self._count_phases(phase + 1)
        self.rows.append(row)
        write_text_atomically(self.run_dir / CONTINUAL, json.dumps(self.document(), indent=2) + "\n")

    def document(self) -> dict[str, Any]:
        """Return ``continual.json``: the matrices so far, with their metrics once every phase has ended."""
        assert self.baseline is not None
        doc: dict[str, Any] = {"kitchens": self.names, "strategy": self.config.strategy,
                               "repeat": self.config.repeat,
                               "phases": [self.names[k] for k in self.trained[: len(self.rows)]],
                               "complete": len(self.rows) == len(self.trained)}
        old = self.config.inherited  # an adaptation run's kitchens from the run it continues
        if self.config.adapt_from:
            doc.update({"from": self.config.adapt_from, "inherited": self.names[:old]})
        for name in SCORES:
            matrix = [[float(r[name]) for r in row] for row in self.rows]
            baseline = [float(r[name]) for r in self.baseline]
            # An adaptation run's metrics are those of its own phases, on the kitchens they trained.
            metrics = transfer_metrics([row[old:] for row in matrix], [k - old for k in self.trained],
                                       baseline[old:]) if doc["complete"] else {}
            doc[name] = {"R": matrix, "baseline": baseline, **metrics}
            if self.before is not None:
                doc[name]["before"] = [float(r[name]) for r in self.before]
        if self.before is not None and doc["complete"]:
            doc["lost"] = {name: lost(self.names[:old], doc[name]["before"][:old], doc[name]["R"][-1][:old])
                           for name in SCORES}
        doc["episodes_to_optimal"] = self.to_optimal
        if self.config.distill_consolidate:
            doc["held"] = self.held
        probed, raised = (sum(counts[i] for counts in self.raised) for i in (0, 1))
        doc["loss_raised"] = {"probe_interval": self.config.probe_interval, "probed": probed, "raised": raised,
                              "fraction": raised / probed if probed else None,
                              "phases": [{"probed": n, "raised": r} for n, r in self.raised]}
        doc["evaluations"] = {"baseline": self.baseline, **({} if self.before is None else {"before": self.before}),
                              "phases": self.rows}
        return doc

    def state_dict(self) -> dict[str, Any]:
        """Return the baseline, the rows and the probe's counts, as JSON (the memories are in their files)."""
        return {"baseline": self.baseline, "before": self.before, "rows": self.rows, "to_optimal": self.to_optimal,
                "updates": self.updates, "raised": self.raised, "held": self.held}

    def anchor_state(self) -> dict[str, Any]:
        """Return the anchors as nested tensors for the resumable state, keyed by kitchen index."""
        return {str(k): {"params": a.params, "fisher": a.fisher} for k, a in self.anchors.items()}

    def load_state_dict(self, state: dict[str, Any], anchors: dict[str, Any]) -> None:
        """Restore `state_dict`'s and `anchor_state`'s output (the memories are `load_memories`' job).

        Args:
            state: The saved record.
            anchors: The saved anchors.

        Raises:
            KeyError: If the state lacks a part.
        """
        self.baseline, self.rows = state["baseline"], state["rows"]
        self.updates, self.raised = state["updates"], state["raised"]
        # A state saved before these were kept: no adaptation run, and no record of earlier phases' streaks.
        self.before = state.get("before")
        self.to_optimal = state.get("to_optimal", [None] * len(self.rows))
        self.held = state.get("held", [])
        self.anchors = {int(k): Anchor(list(a["params"]), list(a["fisher"])) for k, a in anchors.items()}

    def load_memories(self, phases_done: int, n_actions: int) -> None:
        """Read the memories of the inherited kitchens and of the kitchens of the phases done from their files.

        Args:
            phases_done: Phases finished, whose kitchens have memory files.
            n_actions: The run's action count, which every stored action must fit.

        Raises:
            CheckpointError: If a memory file is missing, corrupt, of another observation layout or
                holds values this run could not have stored; the message names the file.
        """
        self.memories = {}
        for k in sorted({*range(self.config.inherited), *self.trained[:phases_done]}):
            path = memory_path(self.run_dir, self.names[k])
            memory = load_memory(path, self.config.obs_mode, n_actions=n_actions, n_step=self.config.n_step)
            if self.config.strategy == "distill" and memory.teacher is None:
                raise CheckpointError(f"{path}: no teacher arrays (teacher_obs, teacher_q), which the distill "
                                      "strategy needs")
            self.memories[k] = memory


def _joined(teachers: list[Teacher]) -> tuple[torch.Tensor, torch.Tensor]:
    """Return teachers' observations and Q-values, each stacked into one tensor, as `DoubleDQN.update` takes them."""
    return (torch.from_numpy(np.concatenate([t.obs for t in teachers])),
            torch.from_numpy(np.concatenate([t.q for t in teachers])))
