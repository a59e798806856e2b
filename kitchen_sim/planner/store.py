"""Optimal plans kept on disk, so a kitchen is planned once per scene, task and MDP, not per command.

A plan is stored as JSON under ``$XDG_CACHE_HOME/kitchen_sim/plans/<key>.json`` (``~/.cache`` when
the variable is unset), and a training run keeps its own copies in ``RUN/plans/<kitchen>.json``.
The key is a SHA-256 over everything the planner's answer depends on:

- every file of the compiled scene directory (URDFs, meshes and ``scene.json``), so an edited spec,
  rebuilt, or a scene directory changed by hand never meets an old plan;
- the task, after any override;
- every env parameter that changes the MDP's transitions: ``fov``, ``visibility_distance``,
  ``reach_distance`` and ``interaction_target`` (the observation mode, reward and discount do not
  change which action sequences complete the task);
- the simulator's own source and robot model, and the PyBullet version, so a fix to the physics
  (which changes plans) is never answered from a cache filled before it.

Files are parsed, never unpickled, and checked on load: a file that is not a plan of this key, down
to a digest of its content, is ignored and the plan computed again. The cache is an optimisation
only: a cache directory that cannot be read or written leaves planning as it was.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from kitchen_sim.core.actions import Actions, to_action
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.core.manifest import read_manifest
from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.paths import assets_dir
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.search import DEFAULT_MAX_STATES, Plan, plan
from kitchen_sim.scenes import display_name, resolve_scene

PLAN_FORMAT = 1
"""The format of a stored plan; a file of another format is ignored."""
MDP_PARAMETERS = EnvConfig.TRANSITION_FIELDS
"""The `KitchenEnv` arguments besides the scene and the task that change its transitions."""
RUN_PLANS = "plans"
"""The directory of a run that holds the plans it was trained against, one ``<kitchen>.json`` each."""
_PACKAGE = Path(__file__).resolve().parent.parent
_MDP_CODE = ("core", "authoring", "scenes.py", "sim", "env", "planner")
"""The subpackages and modules whose code makes the MDP (the world reads door swings and grid points
from the compiler); the checks, generator, media, episodes and CLI only use or present its answers."""


def cache_dir() -> Path:
    """Return the directory of the plan cache.

    Returns:
        ``$XDG_CACHE_HOME/kitchen_sim/plans``, with ``~/.cache`` for an unset or empty variable.
    """
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "kitchen_sim" / "plans"


def _hash_files(digest: Any, root: Path, paths: Sequence[Path]) -> None:
    """Feed files to a digest, each with its path relative to ``root``, in sorted order."""
    for path in sorted(p for p in paths if p.is_file()):
        digest.update(str(path.relative_to(root)).encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")


@functools.cache
def _code_digest() -> str:
    """The digest of what the MDP is made of besides the scene: the simulator's modules, the robot and PyBullet.

    Editing code outside `_MDP_CODE` keeps the cache.
    """
    digest = hashlib.sha256()
    paths = [_PACKAGE / name for name in _MDP_CODE]
    _hash_files(digest, _PACKAGE, [f for path in paths for f in ([path] if path.suffix else path.glob("*.py"))])
    robot = assets_dir() / "robot"
    _hash_files(digest, robot, list(robot.rglob("*")))
    digest.update(metadata.version("pybullet").encode())
    return digest.hexdigest()


def _scene_digest(scene_dir: Path) -> str:
    digest = hashlib.sha256()
    _hash_files(digest, scene_dir, list(scene_dir.rglob("*")))
    return digest.hexdigest()


def _defaults() -> dict[str, Any]:
    """The env's own defaults of the MDP parameters, from `EnvConfig`, so they cannot drift."""
    return EnvConfig().transition_parameters()


def plan_key(scene_dir: Path, task: Sequence[tuple[str, str]], parameters: dict[str, Any]) -> str:
    """Return the cache key of a plan.

    Args:
        scene_dir: The compiled scene directory.
        task: The task as ``(action name, object type)`` pairs.
        parameters: A value for each of `MDP_PARAMETERS`.

    Returns:
        A hex SHA-256.
    """
    # Numbers as floats, so fov=90 and fov=90.0 (or a numpy float) share a key.
    values = {name: parameters[name] if isinstance(parameters[name], str) else float(parameters[name])
              for name in MDP_PARAMETERS}
    document = {"format": PLAN_FORMAT, "code": _code_digest(), "scene": _scene_digest(scene_dir),
                "task": [list(goal) for goal in task], "parameters": values}
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()


def _key_of(kitchen: str | os.PathLike[str] | KitchenEnv, task: Sequence[tuple[str, str]] | None,
            overrides: dict[str, Any]) -> str:
    if isinstance(kitchen, KitchenEnv):
        if task is not None or overrides:
            raise ValueError("give the task and env parameters to the KitchenEnv, not with it")
        goals = [(g.action.name, g.object_type) for g in kitchen.task]
        parameters = kitchen.config.transition_parameters()
        return plan_key(kitchen.world.scene_dir, goals, parameters)
    unknown = set(overrides) - set(MDP_PARAMETERS)
    if unknown:
        raise TypeError(f"not an env parameter of the MDP: {', '.join(sorted(unknown))}")
    scene_dir = resolve_scene(kitchen)
    if task is None:
        task = [(g["action"], g["object"]) for g in read_manifest(scene_dir)["task"]]
    # Normalised as the env would take them, so ("PickupObject", "Apple") and (6, "Apple") share a plan.
    goals = [(to_action(a).name, t) for a, t in task]
    return plan_key(scene_dir, goals, {**_defaults(), **overrides})


def _document(result: Plan, key: str) -> dict[str, Any]:
    body = {"format": PLAN_FORMAT, "key": key, "kitchen": result.kitchen,
            "actions": [a.name for a in result.actions], "poses": [list(p) for p in result.poses],
            "length": result.length, "expanded": result.expanded}
    return {**body, "digest": _digest(body)}


def _digest(body: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def parse_plan(document: Any, key: str) -> Plan | None:
    """Return the plan a stored document holds, or None if it is not a whole, unaltered plan of this key.

    Args:
        document: The parsed JSON.
        key: The key the plan must have been stored under (`plan_key`).

    Returns:
        The plan, or None.
    """
    if not isinstance(document, dict) or document.get("format") != PLAN_FORMAT or document.get("key") != key:
        return None
    body = {k: v for k, v in document.items() if k != "digest"}
    if document.get("digest") != _digest(body):
        return None
    actions, poses = body.get("actions"), body.get("poses")
    if not isinstance(actions, list) or not actions or not all(isinstance(a, str) and a in Actions.__members__
                                                                  for a in actions):
        return None
    if not isinstance(poses, list) or len(poses) != len(actions) + 1 or not all(
            isinstance(p, list) and len(p) == 3 and all(_is_int(v) for v in p) and 0 <= p[2] < 4 for p in poses):
        return None
    if not isinstance(body.get("kitchen"), str) or not _is_int(body.get("expanded")) or body.get("length") != len(
            actions):
        return None
    return Plan(body["kitchen"], tuple(Actions[a] for a in actions), tuple(Pose(*p) for p in poses),
                body["expanded"])


def read_plan(path: Path, key: str) -> Plan | None:
    """Read a stored plan, or None if the file is missing, unreadable or not a plan of this key (`parse_plan`).

    Args:
        path: The JSON file.
        key: The key the plan must have.

    Returns:
        The plan, or None.
    """
    try:
        return parse_plan(json.loads(path.read_text(encoding="utf-8")), key)
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None


def write_plan(path: Path, result: Plan, key: str) -> bool:
    """Store a plan atomically.

    Args:
        path: The JSON file.
        result: The plan.
        key: Its key.

    Returns:
        Whether it was written; a directory that cannot be written is not an error.
    """
    try:
        write_text_atomically(path, json.dumps(_document(result, key), indent=1) + "\n")
    except OSError:
        return False
    return True


def stored_plan(
    kitchen: str | os.PathLike[str] | KitchenEnv,
    *,
    task: Sequence[tuple[str, str]] | None = None,
    **parameters: Any,
) -> Plan | None:
    """Return a kitchen's plan from the plan cache, without planning.

    Args:
        kitchen: As for `optimal_plan`.
        task: As for `optimal_plan`.
        **parameters: As for `optimal_plan`.

    Returns:
        The stored plan, or None if the cache holds none for this kitchen, task and MDP.
    """
    key = _key_of(kitchen, task, parameters)
    return read_plan(cache_dir() / f"{key}.json", key)


def optimal_plan(
    kitchen: str | os.PathLike[str] | KitchenEnv,
    *,
    task: Sequence[tuple[str, str]] | None = None,
    max_states: int = DEFAULT_MAX_STATES,
    use_cache: bool = True,
    **parameters: Any,
) -> Plan:
    """Return a kitchen's optimal plan (`kitchen_sim.planner.search.plan`), from the plan cache when it holds one.

    Args:
        kitchen: A kitchen name, spec path or scene directory, or a `KitchenEnv`, whose task and
            parameters are then the plan's. The env is used only on a miss, and then left at the
            plan's end, as `plan` leaves it.
        task: ``(action, object type)`` pairs overriding the spec's task (not with an env).
        max_states: The search's budget on a miss.
        use_cache: False plans afresh and neither reads nor writes the cache.
        **parameters: `KitchenEnv` arguments of `MDP_PARAMETERS` (not with an env).

    Returns:
        The plan.

    Raises:
        PlanningError: If no plan exists within the state budget.
        UnknownKitchenError: If the kitchen is not found.
    """
    key = _key_of(kitchen, task, parameters)
    path = cache_dir() / f"{key}.json"
    if use_cache:
        hit = read_plan(path, key)
        if hit is not None:
            return hit
    if isinstance(kitchen, KitchenEnv):
        result = plan(kitchen, max_states=max_states)
    else:
        env = KitchenEnv(kitchen, task=list(task) if task is not None else None, **parameters)
        try:
            result = plan(env, max_states=max_states)
        finally:
            env.close()
    if use_cache:
        write_plan(path, result, key)
    return result


def run_plans(kitchens: Sequence[str | os.PathLike[str]], run_dir: str | os.PathLike[str]) -> list[Plan]:
    """Return the optimal plans of a training run's kitchens, and keep each in the run directory.

    A plan the run already holds under the right key is taken from it; any other comes from
    `optimal_plan`. Every kitchen is planned before any file is written, so a kitchen that cannot
    be planned leaves nothing behind.

    Args:
        kitchens: The run's kitchens, as its config names them.
        run_dir: The run directory; plans go to ``RUN/plans/<kitchen>.json``.

    Returns:
        The plans, in the order of ``kitchens``.

    Raises:
        PlanningError: If a kitchen's task cannot be completed within the state budget.
    """
    folder = Path(run_dir) / RUN_PLANS
    found = []
    for kitchen in kitchens:
        key = _key_of(kitchen, None, {})
        path = folder / f"{display_name(kitchen)}.json"
        kept = read_plan(path, key)
        found.append((path, key, kept, kept or optimal_plan(kitchen)))
    for path, key, kept, result in found:
        if kept is None:
            write_plan(path, result, key)
    return [result for *_, result in found]
