"""The run directory's layout: where each file of a training run lives.

```
runs/<run>/
  config.json                  the TrainConfig, complete
  metrics.csv                  one row per training episode
  eval.json                    greedy evaluation against the planner, plus training summaries
  checkpoints/state.pt         the latest resumable state (networks, optimiser, buffer, RNG, counters)
  checkpoints/policy-<k>.pt    per-kitchen protocol: the best greedy policy of kitchen k
  checkpoints/policy.pt        multitask protocol: the best greedy policy over all kitchens;
                               sequential protocol: the network as the last phase ended
  continual.json               sequential protocol: performance matrices and forgetting (docs/continual.md)
  memories/<k>.npz             sequential protocol: kitchen k's kept transitions (`agent.memories`)
  checkpoints/start.pt         online adaptation: the network, optimiser and anchors it started from
  from-scratch/<k>/            online adaptation: a per-kitchen run of new kitchen k, for forward transfer
  plots/                       the paper's Figures 2-5 (sequential: and continual_matrix.png, continual_curves.png)
```
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from agent.config import TrainConfig
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.scenes import display_name

CONFIG = "config.json"
METRICS = "metrics.csv"
EVAL = "eval.json"
STATE = "checkpoints/state.pt"
STATE_KIND = "train-state"
"""The ``kind`` of the resumable state's checkpoint."""
START = "checkpoints/start.pt"
FROM_SCRATCH = "from-scratch"
CONTINUAL = "continual.json"
PLOTS = "plots"


def kitchen_names(config: TrainConfig) -> list[str]:
    """Return the short names of the config's kitchens (bundled name or spec file stem)."""
    return [display_name(k) for k in config.kitchens]


def policy_path(run_dir: str | os.PathLike[str], config: TrainConfig, kitchen: str) -> Path:
    """Return the policy checkpoint that acts in a kitchen.

    Args:
        run_dir: The run directory.
        config: The run's config.
        kitchen: A short kitchen name from `kitchen_names`.

    Returns:
        The ``.pt`` path.
    """
    if config.protocol in ("multitask", "sequential"):
        return Path(run_dir) / "checkpoints" / "policy.pt"
    return Path(run_dir) / "checkpoints" / f"policy-{kitchen}.pt"


def read_config(run_dir: str | os.PathLike[str]) -> TrainConfig:
    """Read a run's ``config.json``.

    Args:
        run_dir: The run directory.

    Returns:
        The config.

    Raises:
        CheckpointError: If the directory is not a run or its config is unreadable.
    """
    path = Path(run_dir) / CONFIG
    if not Path(run_dir).exists():
        raise CheckpointError(f"{run_dir}: no such run directory")
    if not path.is_file():
        raise CheckpointError(f"{run_dir}: not a training run (no {CONFIG})")
    try:
        return TrainConfig.from_json(json.loads(path.read_text()))
    except (ValueError, TypeError) as exc:
        raise CheckpointError(f"{path}: {exc}") from exc
    except RecursionError:
        raise CheckpointError(f"{path}: not a run config (nested too deeply)") from None


def row_is_optimal(row: dict[str, Any]) -> bool:
    """Return whether an evaluation row (``eval.json``, ``continual.json``) is optimal with 0 fails."""
    return bool(row["success"]) and row["actions"] == row["optimal_actions"] and row["fails"] == 0


def episodes_to_optimal(row: dict[str, Any], training: dict[str, Any]) -> int | None:
    """Return the episodes a kitchen took to become optimal with 0 fails, or None when its row is not.

    Args:
        row: Its evaluation row (`row_is_optimal`).
        training: Its ``eval.json`` training record: ``episodes`` and ``episodes_to_optimal`` (None when
            the run trained its whole budget without ``until_optimal`` recording when, so the
            episodes it trained count).

    Returns:
        The episodes, or None.
    """
    if not row_is_optimal(row):
        return None
    return training["episodes"] if training["episodes_to_optimal"] is None else training["episodes_to_optimal"]


def budget_episodes(config: TrainConfig) -> int:
    """Return what a kitchen not optimal is charged: ``episodes x (1 + restarts)``, its most episodes."""
    return config.episodes * (1 + (config.restarts if config.until_optimal else 0))
