"""Loading a trained policy as a plain function from an observation to an action."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agent.checkpoint import load_checkpoint
from agent.qnetwork import QNetwork
from agent.rundir import kitchen_names, policy_path, read_config
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.env.encoding import obs_size
from kitchen_sim.episodes.run import RunPolicy
from kitchen_sim.scenes import BUNDLED

POLICY_KIND = "policy"


def load_network(run_dir: str | os.PathLike[str], kitchen: str) -> tuple[QNetwork, dict[str, Any]]:
    """Load the Q-network that acts in a kitchen of a run.

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run, by short name (``grab-apple``, or a spec file's stem).

    Returns:
        ``(network, meta)``, the network in eval mode.

    Raises:
        CheckpointError: If the kitchen is not in the run, or the checkpoint is missing, corrupt or
            does not match the run's config.
    """
    config = read_config(run_dir)
    names = kitchen_names(config)
    if kitchen not in names:
        raise CheckpointError(f"{run_dir}: kitchen {kitchen!r} is not in this run (it has {', '.join(names)})")
    path = policy_path(run_dir, config, kitchen)
    state, meta = load_checkpoint(path, kind=POLICY_KIND)
    expected = obs_size(config.obs_mode)
    if meta.get("obs_dim") != expected:
        raise CheckpointError(f"{path}: does not match {run_dir}/config.json (obs_dim {meta.get('obs_dim')}, "
                              f"expected {expected})")
    if not config.matches(meta.get("config_digest")):
        raise CheckpointError(f"{path}: does not match {run_dir}/config.json (config digest "
                              f"{meta.get('config_digest')}, expected {config.digest()})")
    network = QNetwork(meta["obs_dim"], meta["n_actions"], tuple(meta["hidden"]), config.dueling)
    try:
        network.load_state_dict(state["online"])
    except (RuntimeError, KeyError) as exc:
        raise CheckpointError(f"{path}: weights do not fit the network ({str(exc).splitlines()[0]})") from exc
    network.eval()
    return network, meta


def load_policy(run_dir: str | os.PathLike[str], kitchen: str) -> Callable[[np.ndarray], int]:
    """Load the greedy policy that acts in a kitchen of a run.

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run, by short name.

    Returns:
        ``policy(obs) -> action index``: argmax of the Q-values, for observations of the run's ``obs_mode``.

    Raises:
        CheckpointError: As `load_network`.
    """
    network, _ = load_network(run_dir, kitchen)

    @torch.inference_mode()
    def policy(obs: np.ndarray) -> int:
        return int(network(torch.as_tensor(obs, dtype=torch.float32)).argmax())

    return policy


def load_run_policy(run_dir: str | os.PathLike[str], kitchen: str) -> RunPolicy:
    """Load a run's greedy policy for a kitchen, to hand down to the episode recorder.

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run: its short name, or the spec path it was trained on.

    Returns:
        The policy, its checkpoint and the run's env settings.

    Raises:
        CheckpointError: If the kitchen is not in the run or its checkpoint is bad.
    """
    config = read_config(run_dir)
    scenes = dict(zip(kitchen_names(config), config.kitchens, strict=True))
    name = str(kitchen)
    if name not in scenes:
        # A path must be the very spec or scene the run trained on, not another of the same file name.
        where = Path(name).resolve()
        name = next((short for short, scene in scenes.items()
                     if scene not in BUNDLED and Path(scene).resolve() == where), "")
        if not name:
            raise CheckpointError(f"{run_dir}: {kitchen} is not a kitchen of this run (it trained on "
                                  f"{', '.join(config.kitchens)})")
    act = load_policy(run_dir, name)
    # The env the run trained and evaluated in, so `record RUN` writes the rewards `evaluate` does.
    return RunPolicy(act, policy_path(run_dir, config, name), config.env_config(str(scenes[name])),
                     int(config.max_steps))
