"""agent: the Double-DQN learner for kitchen_sim (needs torch; kitchen_sim itself does not).

The modules, each with one job: `config` (the run's dataclass), `qnetwork`, `replay_buffer`,
`targets` (the pure Double-DQN target and loss), `learner` (acting and one gradient step),
`train` (the per-kitchen and multitask protocols), `checkpoint`, `policy`, `evaluate`, `plots`
and `cli` (the ``train`` and ``evaluate`` commands). Torch is the ``train`` extra; `config`,
`rundir` and `cli` import without it, so the commands can say what to install.
"""

from __future__ import annotations

import importlib.util

from kitchen_sim.errors import TRAIN_EXTRA_HINT, MissingDependencyError


def require_torch(purpose: str) -> None:
    """Refuse, in one line that says what to install, when PyTorch is missing.

    Args:
        purpose: What needs it, for the message (``"kitchen-sim train"``).

    Raises:
        MissingDependencyError: If torch cannot be imported.
    """
    if importlib.util.find_spec("torch") is None:
        raise MissingDependencyError(f"{purpose} needs PyTorch, which is not installed: {TRAIN_EXTRA_HINT}")
