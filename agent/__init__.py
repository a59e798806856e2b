"""agent: the Double-DQN learner for kitchen_sim (needs torch; kitchen_sim itself does not).

The modules, each with one job: `config` (the run's dataclass), `qnetwork`, `replay_buffer`,
`nstep` (n-step returns into the buffer), `targets` (the pure Double-DQN target and loss),
`learner` (acting and one gradient step), `stopping` (patience, plateaus, restarts), `train` (the
per-kitchen, multitask and sequential protocols), `continual` (the sequential protocol's memories,
batches and performance matrices), `continual_metrics` (P, F, BWT, FWT), `memories` (per-kitchen
memory files and their teachers), `replay_mixing`, `agem`, `gem` and `ewc` (its strategies;
``distill`` is `learner`'s teacher term), `adaptation` and `adaptation_start` (continuing a finished
sequential run on new kitchens), `rundir` (a run directory's files), `checkpoint`, `policy`,
`evaluate`, `plots`, `throughput` (timing training), `sweep` (many runs on Ray Tune, with
intervals) and `cli` (the ``train``, ``evaluate`` and ``sweep`` commands, and run policies for
``record``). Torch is the ``train`` extra; `config`, `rundir` and
`cli` import without it, so the commands can say what to install.
"""

from __future__ import annotations

import importlib.util

from kitchen_sim.core.errors import TRAIN_EXTRA_HINT, MissingDependencyError

TRAIN_EXTRA = {"torch": "PyTorch", "tqdm": "tqdm"}
"""The ``train`` extra's packages, by import name, with the names the refusal gives them."""


def require_train_extra(purpose: str) -> None:
    """Refuse, in one line that says what to install, when a package of the ``train`` extra is missing.

    Args:
        purpose: What needs it, for the message (``"kitchen-sim train"``).

    Raises:
        MissingDependencyError: If torch or tqdm cannot be imported.
    """
    missing = [name for module, name in TRAIN_EXTRA.items() if importlib.util.find_spec(module) is None]
    if missing:
        raise MissingDependencyError(f"{purpose} needs {' and '.join(missing)}, which "
                                     f"{'is' if len(missing) == 1 else 'are'} not installed: {TRAIN_EXTRA_HINT}")
