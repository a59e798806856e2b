"""Running a policy in an env to make an episode document: the policies, the env, and the records of each step."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kitchen_sim import __version__
from kitchen_sim.core.actions import ACTIONS, Actions, to_action
from kitchen_sim.core.mdp import MAX_EPISODE_STEPS
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.format import (
    FORMAT,
    FORMAT_VERSION,
    SOURCE_KINDS,
    env_header,
    file_sha256,
    obs_sha256,
    scene_sha256,
)
from kitchen_sim.episodes.pictures import caption_lines
from kitchen_sim.media.render import FrameRenderer
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import BUNDLED, display_name, is_spec_path

Policy = Callable[[np.ndarray], Any]
"""A policy maps an observation to an action: an `Actions` member, its index, or its name."""


# -- policies ----------------------------------------------------------------------------------------


def random_policy(seed: int) -> Policy:
    """Return a policy that draws actions uniformly from its own seeded generator.

    Args:
        seed: Seed of the policy's generator (independent of the env's).

    Returns:
        The policy.
    """
    rng = np.random.default_rng(seed)
    return lambda obs: ACTIONS[int(rng.integers(len(ACTIONS)))]


def planner_policy(actions: Sequence[Actions]) -> Policy:
    """Return a policy that plays a fixed action sequence, such as the planner's, then stops.

    Args:
        actions: The actions in order.

    Returns:
        The policy; it raises StopIteration once the sequence is used up.
    """
    queue = iter(tuple(actions))
    return lambda obs: next(queue)


def planned(env: KitchenEnv) -> tuple[Policy, dict[str, Any]]:
    """Plan in an env and return the plan as a policy, with its header source entry.

    Args:
        env: The env, at its fixed start (the planner leaves it at the plan's end).

    Returns:
        ``(policy, {"kind": "planner", "optimal_actions": n})``.

    Raises:
        PlanningError: If the kitchen cannot be planned.
    """
    result = plan(env)
    return planner_policy(result.actions), {"kind": "planner", "optimal_actions": result.length}


@dataclass
class RunPolicy:
    """A trained policy from a run directory, with what the episode header records about it.

    The learner makes one (``agent.policy.load_run_policy``) and hands it down; the simulator never
    imports the learner.

    Attributes:
        act: The greedy policy.
        checkpoint: The checkpoint file it was loaded from.
        env_config: The env the policy acts in: the kitchen the run trained on (a bundled name or a
            spec path) and the run's ``obs_mode``.
        max_steps: The run's episode length.
    """

    act: Policy
    checkpoint: Path
    env_config: EnvConfig
    max_steps: int = MAX_EPISODE_STEPS

    @property
    def scene(self) -> str:
        """The kitchen argument the run trained on."""
        return self.env_config.scene


RunLoader = Callable[[str, str], RunPolicy]
"""Loads a run directory's policy for one of its kitchens: ``(run_dir, kitchen) -> RunPolicy``."""


def policy_source(checkpoint: str | os.PathLike[str], run_dir: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Return the header's source entry for a trained policy.

    Paths are stored absolute, so ``replay --policy`` finds them from any working directory.

    Args:
        checkpoint: The checkpoint file.
        run_dir: The run directory; ``replay --policy`` reloads the policy from it.

    Returns:
        ``{"kind": "policy", "checkpoint", "sha256", "run_dir"}``.
    """
    path = Path(checkpoint).resolve()
    return {"kind": "policy", "checkpoint": str(path), "sha256": file_sha256(path) if path.is_file() else None,
            "run_dir": str(Path(run_dir).resolve()) if run_dir is not None else None}


# -- the env -----------------------------------------------------------------------------------------


def portable_scene(kitchen: str | os.PathLike[str]) -> str:
    """Return a kitchen argument that resolves from any working directory: spec and scene paths made absolute.

    Args:
        kitchen: A bundled kitchen name, a spec path or a scene directory.

    Returns:
        The name, or the absolute path.
    """
    scene = str(kitchen)
    if scene not in BUNDLED and (is_spec_path(scene) or Path(scene).is_dir()):
        return str(Path(scene).resolve())
    return scene


def kitchen_env(kitchen: str | os.PathLike[str] | Any, env_config: EnvConfig | None = None) -> KitchenEnv:
    """Return the env to record in: a given (possibly wrapped) env itself, or a new one for a kitchen.

    Args:
        kitchen: A kitchen name, spec path or scene directory, or an env.
        env_config: The new env's config, its scene replaced by ``kitchen``; the defaults if None.

    Returns:
        The unwrapped env.
    """
    if isinstance(getattr(kitchen, "unwrapped", None), KitchenEnv):
        return kitchen.unwrapped
    return KitchenEnv.from_config((env_config or EnvConfig()).replace(scene=portable_scene(kitchen)))


# -- the episode -------------------------------------------------------------------------------------


def _percept_fields(obs: np.ndarray, info: dict[str, Any]) -> dict[str, Any]:
    return {
        "subgoal": int(info["subgoal"]),
        "pose": [int(v) for v in info["pose"]],
        "held": info["held"],
        "visible": list(info["visible"]),
        "reachable": list(info["reachable"]),
        "obs_sha256": obs_sha256(obs),
    }


def _step_record(action: Actions, obs: np.ndarray, reward: float, terminated: bool, truncated: bool,
                 info: dict[str, Any]) -> dict[str, Any]:
    return {
        "action": action.name,
        "target": info["target"],
        "failed": bool(info["failed"]),
        "fail_reason": info["fail_reason"],
        "reward": float(reward),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        **_percept_fields(obs, info),
    }


def run_episode(
    env: KitchenEnv,
    policy: Policy,
    *,
    source: dict[str, Any],
    seed: int | None = 0,
    start: str = "fixed",
    max_steps: int = MAX_EPISODE_STEPS,
    frames: list[np.ndarray] | None = None,
    top_down: bool = True,
) -> dict[str, Any]:
    """Run one episode and return its record; optionally render a frame per state.

    Args:
        env: The env (it is reset here). The header's env block and task are its config's.
        policy: Maps an observation to an action.
        source: The header's ``source`` entry, such as ``{"kind": "planner"}``.
        seed: Seed passed to ``env.reset``.
        start: ``fixed`` or ``random`` start pose.
        max_steps: Truncate after this many actions.
        frames: If a list is given, one captioned frame per state is appended (actions + 1).
        top_down: Put a top-down view beside the camera view in the frames.

    Returns:
        The episode document.
    """
    if source.get("kind") not in SOURCE_KINDS:
        raise ValueError(f"source kind must be one of {SOURCE_KINDS}, got {source.get('kind')!r}")
    name = display_name(env.config.scene)
    renderer = FrameRenderer(env.world, top_down=top_down) if frames is not None else None
    obs, info = env.reset(seed=seed, options={"start": start})
    start_record = _percept_fields(obs, info)
    if renderer is not None:
        frames.append(renderer.frame(caption_lines(name, 0, None, 0.0, env.task)))
    steps: list[dict[str, Any]] = []
    total = 0.0
    for t in range(1, max_steps + 1):
        try:
            action = to_action(policy(obs))
        except StopIteration:
            break
        obs, reward, terminated, truncated, info = env.step(action)
        truncated = bool(truncated or (t == max_steps and not terminated))
        step = _step_record(action, obs, reward, terminated, truncated, info)
        steps.append(step)
        total += step["reward"]
        if renderer is not None:
            frames.append(renderer.frame(caption_lines(name, t, step, total, env.task), alert=step["failed"]))
        if terminated:
            break
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "kitchen": name,
        "scene_sha256": scene_sha256(env.world.scene_dir),
        "env": env_header(env.config.replace(scene=portable_scene(env.config.scene))),
        "seed": seed,
        "start": start,
        "max_steps": max_steps,
        # The task the env runs: the config's override, or the kitchen's own when it has none.
        "task": [[g.action.name, g.object_type] for g in env.task],
        "source": source,
        "kitchen_sim_version": __version__,
        "start_state": start_record,
        "steps": steps,
        "summary": summarise(steps),
    }


def summarise(steps: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Return an episode's totals.

    Args:
        steps: Step records.

    Returns:
        ``{"success", "actions", "fails", "return"}``.
    """
    return {
        "success": bool(steps and steps[-1]["terminated"]),
        "actions": len(steps),
        "fails": sum(1 for s in steps if s["failed"]),
        "return": math.fsum(s["reward"] for s in steps),
    }
