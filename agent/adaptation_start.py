"""The start of an online adaptation run: RUN's network, optimiser, anchors and memories.

`read_source` checks, before the run writes a file, everything its first phase takes from RUN
(``adapt_from``): RUN's config and record (`agent.adaptation.source_config`); that RUN's kitchens are
the run's first ones; RUN's resumable state, which must be a finished run's and whose network and
optimiser must fit the run's network; and every inherited kitchen's memory file
(`ContinualRecord.load_memories`, as a resume reads them). `write_start` copies those memory files
into the run's ``memories/`` and writes ``checkpoints/start.pt``, so that neither the run nor a resume
of it reads RUN again, and `adopt` loads them into the first phase. Nothing in RUN is written.

The anchors of ``ewc``: RUN's own when RUN used ``ewc`` too (each old kitchen's weights as its phase
ended); otherwise each old kitchen's anchor is the network the run starts from, with a Fisher
estimate over ``fisher_batches`` minibatches of its memory. Other strategies keep no anchors.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agent.adaptation import check_out, source_config
from agent.checkpoint import load_checkpoint, save_checkpoint
from agent.config import TrainConfig
from agent.continual import ContinualRecord
from agent.ewc import Anchor
from agent.learner import DoubleDQN
from agent.memories import memory_path
from agent.rundir import CONFIG, START, STATE, STATE_KIND, kitchen_names
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_bytes_atomically
from kitchen_sim.env.encoding import obs_size

START_KIND = "adaptation-start"
"""The ``kind`` of ``checkpoints/start.pt``."""


@dataclass(frozen=True)
class Source:
    """What an adaptation run takes from RUN, checked.

    Attributes:
        learner: RUN's final `DoubleDQN` state: both networks and the optimiser.
        n_actions: Its action count.
        anchors: ``ewc``: each inherited kitchen's anchor, by kitchen index; empty for other strategies.
        memories: Each inherited kitchen's memory file, as read, by kitchen index.
    """

    learner: dict[str, Any]
    n_actions: int
    anchors: dict[int, Anchor]
    memories: dict[int, bytes]


def read_source(config: TrainConfig, run_dir: str | os.PathLike[str]) -> Source:
    """Check and read what an adaptation run's first phase starts from.

    Args:
        config: The adaptation run's config.
        run_dir: The adaptation run's directory, which must not lie in RUN (`agent.adaptation.check_out`).

    Returns:
        RUN's network, optimiser, anchors and memory files.

    Raises:
        ValueError: If ``run_dir`` lies in RUN.
        CheckpointError: If RUN cannot be continued (`agent.adaptation.source_config`), its kitchens
            are not the config's first ``inherited`` ones or its observation mode is another, or its
            state or a memory file is missing, corrupt or does not fit; the message names the file.
    """
    check_out(config, run_dir)
    run = Path(config.adapt_from)
    source = source_config(run)
    if list(source.kitchens) != list(config.kitchens[: config.inherited]) or source.obs_mode != config.obs_mode:
        raise CheckpointError(f"{run / CONFIG}: kitchens {kitchen_names(source)} observed as {source.obs_mode!r}, "
                              f"not this run's first {config.inherited} observed as {config.obs_mode!r}")
    path = run / STATE
    state, meta = load_checkpoint(path, kind=STATE_KIND)
    phases = len(ContinualRecord(source, run).trained)
    n_actions = meta.get("n_actions")
    if not source.matches(meta.get("config_digest")):
        raise CheckpointError(f"{path}: was written by another config than {run / CONFIG}")
    if meta.get("phase") != phases or "learner" not in state or not isinstance(n_actions, int) or n_actions < 1:
        raise CheckpointError(f"{path}: not the state of a finished run (phase {meta.get('phase')!r} of {phases})")
    learner = DoubleDQN(obs_size(config.obs_mode), n_actions, config)
    try:
        learner.load_state_dict(state["learner"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{path}: its network does not fit this run's ({type(exc).__name__}: {exc})") from None
    record = ContinualRecord(config, run)
    record.load_memories(0, n_actions)
    anchors: dict[int, Anchor] = {}
    if config.strategy == "ewc" and source.strategy == "ewc":
        anchors = _anchors(path, state.get("anchors"), learner, config.inherited)
    elif config.strategy == "ewc":
        for k, memory in record.memories.items():
            # Its own generator, as a phase's Fisher has, so the phases' streams stay as they were.
            rng = np.random.default_rng([config.seed, zlib.crc32(b"fisher-inherited"), k])
            anchors[k] = learner.anchor([memory.sample(config.batch_size, rng) for _ in range(config.fisher_batches)])
    names = kitchen_names(config)
    # Read once checked: what is copied is what was checked.
    memories = {k: memory_path(run, names[k]).read_bytes() for k in record.memories}
    return Source(learner.state_dict(), n_actions, anchors, memories)


def write_start(config: TrainConfig, run_dir: str | os.PathLike[str], source: Source) -> None:
    """Copy RUN's memory files into the run and write ``checkpoints/start.pt``, each atomically.

    Args:
        config: The adaptation run's config.
        run_dir: Its directory.
        source: `read_source`'s output.
    """
    names = kitchen_names(config)
    for k, data in source.memories.items():
        write_bytes_atomically(memory_path(run_dir, names[k]), data)
    anchors = {str(k): {"params": a.params, "fisher": a.fisher} for k, a in source.anchors.items()}
    save_checkpoint(Path(run_dir) / START, {"learner": source.learner, "anchors": anchors},
                    {"kind": START_KIND, "config_digest": config.digest(), "from": config.adapt_from,
                     "n_actions": source.n_actions})


def read_start(record: ContinualRecord, n_actions: int) -> dict[str, Any]:
    """Read an adaptation run's ``checkpoints/start.pt`` and its copied memories (into ``record``), checking both.

    A resume of a run cut before its first state calls this before it touches ``metrics.csv``, so a
    bad start leaves the run as it was.

    Args:
        record: The run's record.
        n_actions: The run's action count, which every stored action must fit.

    Returns:
        The start's tensors.

    Raises:
        CheckpointError: If ``start.pt`` or a copied memory file is missing, corrupt or of another config.
    """
    path = record.run_dir / START
    state, meta = load_checkpoint(path, kind=START_KIND)
    if not record.config.matches(meta.get("config_digest")):
        raise CheckpointError(f"{path}: was written by another config (digest {meta.get('config_digest')}, "
                              f"{record.run_dir / CONFIG} has {record.config.digest()})")
    record.load_memories(0, n_actions)
    return state


def adopt(learner: DoubleDQN, record: ContinualRecord, optimal: list[int]) -> None:
    """Start the first phase of an adaptation run from ``checkpoints/start.pt`` and the copied memories.

    The network takes RUN's weights and optimiser, the record RUN's anchors and memories, and the
    network so loaded is scored on every kitchen (``before``).

    Args:
        learner: The run's network, as created (it has given the baseline).
        record: The run's record.
        optimal: Each kitchen's optimal plan length.

    Raises:
        CheckpointError: If ``start.pt`` or a copied memory file is missing, corrupt or of another config.
    """
    config = record.config
    path = record.run_dir / START
    state = read_start(record, learner.n_actions)
    try:
        learner.load_state_dict(state["learner"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{path}: does not fit this run ({type(exc).__name__}: {exc})") from None
    record.anchors = _anchors(path, state.get("anchors"), learner, config.inherited) if config.strategy == "ewc" \
        else {}
    record.before = record.score(learner.greedy, optimal)


def _anchors(path: Path, saved: Any, learner: DoubleDQN, inherited: int) -> dict[int, Anchor]:
    """Return the inherited kitchens' anchors from a checkpoint's tree, or a `CheckpointError` naming ``path``."""
    shapes = [p.shape for p in learner.online.parameters()]
    try:
        anchors = {int(k): Anchor(list(a["params"]), list(a["fisher"])) for k, a in saved.items()}
        fits = sorted(anchors) == list(range(inherited)) and all(
            [t.shape for t in a.params] == shapes == [t.shape for t in a.fisher] for a in anchors.values())
    except (AttributeError, KeyError, TypeError, ValueError):
        fits = False
    if not fits:
        raise CheckpointError(f"{path}: no EWC anchor of the network's shape for each of the {inherited} "
                              "inherited kitchens")
    return anchors
