"""Greedy evaluation from the fixed start, judged against the planner's optimal plan."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from agent.policy import load_policy
from agent.rundir import kitchen_names, policy_path, read_config
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.record import record_episode
from kitchen_sim.episodes.run import policy_source
from kitchen_sim.planner.store import run_plans


class Rollout(NamedTuple):
    """The outcome of one greedy episode.

    Attributes:
        success: Whether the whole task was completed.
        actions: Actions taken (at most the step limit).
        fails: Actions that failed.
        ret: The undiscounted return.
    """

    success: bool
    actions: int
    fails: int
    ret: float


def greedy_rollout(env: KitchenEnv, policy: Callable[[np.ndarray], int], max_steps: int) -> Rollout:
    """Run one episode from the kitchen's fixed start, acting with ``policy``.

    Args:
        env: The kitchen (its observation mode must be the policy's).
        policy: Observation to action.
        max_steps: The step limit.

    Returns:
        The outcome.
    """
    obs, _ = env.reset(seed=0, options={"start": "fixed"})
    fails = 0
    ret = 0.0
    for step in range(1, max_steps + 1):
        obs, reward, terminated, _, info = env.step(policy(obs))
        fails += int(info["failed"])
        ret += reward
        if terminated:
            return Rollout(True, step, fails, float(ret))
    return Rollout(False, max_steps, fails, float(ret))


def is_optimal(rollout: Rollout, optimal_actions: int) -> bool:
    """Return whether a rollout completed the task in the optimal number of actions with no fails."""
    return rollout.success and rollout.actions == optimal_actions and rollout.fails == 0


def evaluate_run(run_dir: str | os.PathLike[str], *, episodes: bool = True) -> dict[str, Any]:
    """Evaluate every kitchen of a run with its saved greedy policy.

    Args:
        run_dir: The run directory.
        episodes: Also record each kitchen's test episode, with its GIF and map, into
            ``run_dir/episodes/`` (replayable with ``kitchen-sim replay``).

    Returns:
        ``{"kitchens": [{"name", "success", "actions", "fails", "optimal_actions"}]}``, plus each
        kitchen's ``episode`` file when ``episodes`` is set.

    Raises:
        CheckpointError: If a policy checkpoint is missing, corrupt or mismatched.
    """
    config = read_config(run_dir)
    rows = []
    plans = run_plans(config.kitchens, run_dir)
    for scene, name, optimal in zip(config.kitchens, kitchen_names(config), plans, strict=True):
        policy = load_policy(run_dir, name)
        env = KitchenEnv.from_config(config.env_config(scene))
        try:
            if episodes:
                out = Path(run_dir) / "episodes"
                recorded = record_episode(
                    env, policy, out / f"{name}.json", video=out / f"{name}.gif", map_png=out / f"{name}.png",
                    source=policy_source(policy_path(run_dir, config, name), run_dir),
                    max_steps=config.max_steps, optimal=optimal.poses, overwrite=True)
                summary = recorded["summary"]
                result = Rollout(summary["success"], summary["actions"], summary["fails"], summary["return"])
            else:
                result = greedy_rollout(env, policy, config.max_steps)
        finally:
            env.close()
        row = {"name": name, "success": result.success, "actions": result.actions, "fails": result.fails,
               "optimal_actions": optimal.length}
        if episodes:
            row["episode"] = str(recorded["episode"])
        rows.append(row)
    return {"kitchens": rows}
