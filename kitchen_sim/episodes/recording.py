"""Recorded episodes: a versioned JSON file per episode, a field-by-field replay check, videos and maps.

An episode file says which kitchen (and which exact build of it, by hash), which env config, seed
and policy produced it, then what happened at every step. Replaying it re-runs the recorded actions
in a fresh env and compares every recorded field, so a later change to the simulator, the scene or
the policy shows up as the first step and field that differ. ``docs/episodes.md`` documents the
format; `FORMAT_VERSION` is bumped whenever a reader of the old version would misread the new one.

Episode files are parsed as JSON and checked field by field; nothing in them is executed. Reading
and checking a file does not load the physics engine, so a bad file is refused at once.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from kitchen_sim.core.actions import ACTIONS, Actions, to_action
from kitchen_sim.core.errors import EpisodeError, KitchenSimError, UnknownKitchenError
from kitchen_sim.core.files import check_writable, write_text_atomically
from kitchen_sim.core.mdp import MAX_EPISODE_STEPS, START_MODES
from kitchen_sim.scenes import BUNDLED, display_name, is_spec_path, resolve_scene

if TYPE_CHECKING:
    from kitchen_sim.core.mdp import Pose
    from kitchen_sim.env.kitchen_env import KitchenEnv

FORMAT = "kitchen_sim.episode"
FORMAT_VERSION = 1

ENV_KEYS = ("scene", "obs_mode", "interaction_target", "fov", "visibility_distance", "reach_distance", "reward",
            "gamma")
"""The env config recorded in the header: exactly the `KitchenEnv` arguments that change behaviour."""
COMPARED_FIELDS = ("target", "failed", "fail_reason", "reward", "subgoal", "pose", "held", "visible", "reachable",
                   "terminated", "truncated", "obs_sha256")
"""Step fields a replay compares, in this order; the first that differs is the divergence."""
START_FIELDS = ("subgoal", "pose", "held", "visible", "reachable", "obs_sha256")
"""Fields of the state after reset, compared as step 0."""
SOURCE_KINDS = ("planner", "random", "policy")

Policy = Callable[[np.ndarray], Any]
"""A policy maps an observation to an action: an `Actions` member, its index, or its name."""


# -- hashes ----------------------------------------------------------------------------------------


def file_sha256(path: str | os.PathLike[str]) -> str:
    """Return the sha256 of a file's bytes.

    Args:
        path: The file.

    Returns:
        The hex digest.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def scene_sha256(scene_dir: str | os.PathLike[str]) -> str:
    """Return a hash of a compiled scene: its manifest, URDFs and meshes, by relative path and content.

    The manifest carries the sha256 of the spec it was compiled from, so a spec edit changes this too.

    Args:
        scene_dir: A compiled scene directory.

    Returns:
        The hex digest.
    """
    root = Path(scene_dir)
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and not p.name.startswith(".")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + file_sha256(path).encode() + b"\n")
    return digest.hexdigest()


def obs_sha256(obs: np.ndarray) -> str:
    """Return the digest of an observation: the sha256 of its little-endian float32 bytes.

    Args:
        obs: The observation.

    Returns:
        The hex digest.
    """
    return hashlib.sha256(np.ascontiguousarray(obs, dtype="<f4").tobytes()).hexdigest()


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


@dataclass
class RunPolicy:
    """A trained policy from a run directory, with what the episode header records about it.

    Attributes:
        act: The greedy policy.
        checkpoint: The checkpoint file it was loaded from.
        scene: The kitchen argument the run trained on (a bundled name or a spec path).
        env_config: Env arguments the policy was trained with (``obs_mode``).
        max_steps: The run's episode length.
    """

    act: Policy
    checkpoint: Path
    scene: str
    env_config: dict[str, Any] = field(default_factory=dict)
    max_steps: int = MAX_EPISODE_STEPS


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


# -- recording ---------------------------------------------------------------------------------------


def _portable_scene(kitchen: str | os.PathLike[str]) -> str:
    """Return a kitchen argument that resolves from any working directory: spec and scene paths made absolute."""
    scene = str(kitchen)
    if scene not in BUNDLED and (is_spec_path(scene) or Path(scene).is_dir()):
        return str(Path(scene).resolve())
    return scene


def kitchen_env(kitchen: str | os.PathLike[str] | Any, env_config: dict[str, Any] | None = None) -> KitchenEnv:
    """Return the env to record in: a given (possibly wrapped) env itself, or a new one for a kitchen.

    Args:
        kitchen: A kitchen name, spec path or scene directory, or an env.
        env_config: `KitchenEnv` arguments for a new env (keys of `ENV_KEYS` other than ``scene``).

    Returns:
        The unwrapped env.
    """
    from kitchen_sim.env.kitchen_env import KitchenEnv

    if isinstance(getattr(kitchen, "unwrapped", None), KitchenEnv):
        return kitchen.unwrapped
    scene = _portable_scene(kitchen)
    config = {k: v for k, v in (env_config or {}).items() if k in ENV_KEYS and k != "scene"}
    return KitchenEnv(scene, **config)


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


def caption_lines(kitchen: str, t: int, step: dict[str, Any] | None, episode_return: float,
                  task: Sequence[Any]) -> list[str]:
    """Return a frame's caption: the step, action, target and reward, then the outcome.

    Args:
        kitchen: Kitchen name.
        t: Actions taken so far.
        step: The step record just taken, or None for the start frame.
        episode_return: Return so far.
        task: The env's sub-goals.

    Returns:
        Two lines.
    """
    if step is None:
        goals = ", ".join(f"{g.action.name}({g.object_type})" for g in task)
        return [f"{kitchen}  t=0  start", f"task: {goals}"]
    target = f" -> {step['target']}" if step["target"] else ""
    first = f"{kitchen}  t={t}  {step['action']}{target}  r={step['reward']:+.2f}  return={episode_return:+.2f}"
    if step["failed"]:
        second = f"FAILED: {step['fail_reason']}"
    elif step["terminated"]:
        second = "task complete"
    else:
        second = f"sub-goal {step['subgoal'] + 1}/{len(task)}"
    if step["held"]:
        second += f"  holding {step['held']}"
    return [first, second]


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
        env: The env (it is reset here).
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
    renderer = None
    if frames is not None:
        from kitchen_sim.media.render import FrameRenderer

        renderer = FrameRenderer(env.world, top_down=top_down)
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
    from kitchen_sim import __version__

    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "kitchen": name,
        "scene_sha256": scene_sha256(env.world.scene_dir),
        "env": {**{k: getattr(env.config, k) for k in ENV_KEYS}, "scene": _portable_scene(env.config.scene)},
        "seed": seed,
        "start": start,
        "max_steps": max_steps,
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


# -- the file ----------------------------------------------------------------------------------------


def dumps(episode: dict[str, Any]) -> str:
    """Serialise an episode: the header readable, one line per step, so files diff well.

    Args:
        episode: The episode document.

    Returns:
        The JSON text.
    """
    lines = ["{"]
    items = list(episode.items())
    for k, (key, value) in enumerate(items):
        comma = "," if k < len(items) - 1 else ""
        if key == "steps":
            body = ",\n".join(f"  {json.dumps(step)}" for step in value)
            lines.append(f' "steps": [\n{body}\n ]{comma}' if value else f' "steps": []{comma}')
        else:
            lines.append(f" {json.dumps(key)}: {json.dumps(value)}{comma}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def write_episode(episode: dict[str, Any], path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Write an episode file atomically.

    Args:
        episode: The episode document.
        path: Where to write it.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.

    Raises:
        FileExistsError: If the file exists and ``overwrite`` is false.
    """
    return write_text_atomically(path, dumps(episode), overwrite=overwrite)


_NAMES = {a.name for a in ACTIONS}


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_str_or_none(value: Any) -> bool:
    return value is None or isinstance(value, str)


def _is_ids(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _is_pose(value: Any) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(_is_int(v) for v in value) and 0 <= value[2] < 4


_PERCEPT_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "subgoal": (lambda v: _is_int(v) and v >= 0, "a non-negative integer"),
    "pose": (_is_pose, "[i, j, heading] with heading 0-3"),
    "held": (_is_str_or_none, "an object id or null"),
    "visible": (_is_ids, "a list of object ids"),
    "reachable": (_is_ids, "a list of object ids"),
    "obs_sha256": (lambda v: isinstance(v, str) and len(v) == 64, "a 64-digit hex digest"),
}
_STEP_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "action": (lambda v: isinstance(v, str) and v in _NAMES, "an action name"),
    "target": (_is_str_or_none, "an object id or null"),
    "failed": (lambda v: isinstance(v, bool), "true or false"),
    "fail_reason": (_is_str_or_none, "a string or null"),
    "reward": (_is_number, "a finite number"),
    "terminated": (lambda v: isinstance(v, bool), "true or false"),
    "truncated": (lambda v: isinstance(v, bool), "true or false"),
    **_PERCEPT_CHECKS,
}
_HEADER_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "kitchen": (lambda v: isinstance(v, str) and bool(v), "a kitchen name"),
    "scene_sha256": (lambda v: isinstance(v, str) and len(v) == 64, "a 64-digit hex digest"),
    "env": (lambda v: isinstance(v, dict) and set(v) == set(ENV_KEYS), f"an object with keys {', '.join(ENV_KEYS)}"),
    "seed": (lambda v: v is None or (_is_int(v) and v >= 0), "a non-negative integer or null"),
    "start": (lambda v: isinstance(v, str) and v in START_MODES, " or ".join(repr(m) for m in START_MODES)),
    "max_steps": (lambda v: _is_int(v) and v > 0, "a positive integer"),
    "task": (lambda v: isinstance(v, list) and bool(v) and all(
        isinstance(g, list) and len(g) == 2 and all(isinstance(x, str) for x in g) for g in v),
        "a non-empty list of [action, object type] pairs"),
    "source": (lambda v: isinstance(v, dict) and isinstance(v.get("kind"), str) and v["kind"] in SOURCE_KINDS,
               f"an object whose kind is one of {', '.join(SOURCE_KINDS)}"),
    "start_state": (lambda v: isinstance(v, dict), "an object"),
    "steps": (lambda v: isinstance(v, list), "a list of steps"),
    "summary": (lambda v: isinstance(v, dict), "an object"),
}

_ENV_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "scene": (lambda v: isinstance(v, str) and bool(v), "a kitchen name or spec path"),
    "obs_mode": (lambda v: isinstance(v, str), "an observation mode name"),
    "interaction_target": (lambda v: isinstance(v, str), "a target rule name"),
    "fov": (_is_number, "a number of degrees"),
    "visibility_distance": (_is_number, "a number of metres"),
    "reach_distance": (_is_number, "a number of metres"),
    "reward": (lambda v: isinstance(v, str), "a reward mode name"),
    "gamma": (_is_number, "a discount in (0, 1]"),
}


def _check(where: str, prefix: str, record: Any, checks: dict[str, tuple[Callable[[Any], bool], str]]) -> None:
    """Check a record's fields; ``prefix`` is its field path, such as ``steps[3].``."""
    if not isinstance(record, dict):
        raise EpisodeError(f"{where}: {prefix.rstrip('.')}: expected an object, got {type(record).__name__}")
    for key, (ok, expected) in checks.items():
        if key not in record:
            raise EpisodeError(f"{where}: {prefix}{key}: missing")
        if not ok(record[key]):
            raise EpisodeError(f"{where}: {prefix}{key}: expected {expected}, got {json.dumps(record[key])[:60]}")


def parse_episode(text: str, where: str = "episode") -> dict[str, Any]:
    """Parse and check an episode document.

    Args:
        text: The file's text.
        where: The file name, for messages.

    Returns:
        The episode document.

    Raises:
        EpisodeError: If the text is truncated, corrupt, of a future version, or malformed.
    """
    if not text.strip():
        raise EpisodeError(f"{where}: empty file, not an episode")
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        # A complete document ends with its closing brace; anything else was cut off mid-write or mid-copy.
        if exc.pos >= len(text.rstrip()) or not text.rstrip().endswith("}"):
            raise EpisodeError(f"{where}: truncated: the JSON ends before the episode is complete") from None
        raise EpisodeError(f"{where}: corrupt JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise EpisodeError(f"{where}: corrupt: nested too deeply to be an episode") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise EpisodeError(f"{where}: not a kitchen_sim episode file (no \"format\": \"{FORMAT}\")")
    version = doc.get("version")
    if not _is_int(version) or version < 1:
        raise EpisodeError(f"{where}: version: expected a positive integer, got {json.dumps(version)}")
    if version > FORMAT_VERSION:
        raise EpisodeError(f"{where}: episode format version {version} is newer than this kitchen_sim reads "
                           f"(up to {FORMAT_VERSION}); upgrade kitchen_sim")
    _check(where, "", doc, _HEADER_CHECKS)
    _check(where, "env.", doc["env"], _ENV_CHECKS)
    _check(where, "start_state.", doc["start_state"], _PERCEPT_CHECKS)
    for k, step in enumerate(doc["steps"]):
        _check(where, f"steps[{k}].", step, _STEP_CHECKS)
    if len(doc["steps"]) > doc["max_steps"]:
        raise EpisodeError(f"{where}: steps: {len(doc['steps'])} steps, more than max_steps={doc['max_steps']}")
    if any(step["terminated"] for step in doc["steps"][:-1]):
        raise EpisodeError(f"{where}: steps: an episode ends at its first terminated step, and this one goes on")
    summary = doc["summary"]
    if summary.get("actions") != len(doc["steps"]):
        raise EpisodeError(f"{where}: summary.actions is {json.dumps(summary.get('actions'))} but the file holds "
                           f"{len(doc['steps'])} steps (truncated or edited?)")
    return doc


def load_episode(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and check an episode file.

    Args:
        path: The file.

    Returns:
        The episode document.

    Raises:
        EpisodeError: If the file is missing, unreadable, truncated, corrupt, or of a future version.
    """
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise EpisodeError(f"{path}: no such episode file") from None
    except UnicodeDecodeError:
        raise EpisodeError(f"{path}: corrupt: not UTF-8 text, so not an episode file") from None
    except OSError as exc:
        raise EpisodeError(f"{path}: cannot read: {exc.strerror}") from None
    return parse_episode(text, str(path))


# -- replay ------------------------------------------------------------------------------------------


def episode_env(episode: dict[str, Any], where: str = "episode") -> KitchenEnv:
    """Build a fresh env from an episode header.

    Args:
        episode: The episode document.
        where: The file name, for messages.

    Returns:
        The env.

    Raises:
        EpisodeError: If the kitchen is unknown or the env config is invalid.
    """
    config = dict(episode["env"])
    scene = config.pop("scene")
    try:
        resolve_scene(scene)
    except UnknownKitchenError as exc:
        raise EpisodeError(f"{where}: env.scene: {exc}") from None
    except KitchenSimError as exc:
        raise EpisodeError(f"{where}: env.scene: kitchen {episode['kitchen']!r} cannot be loaded: {exc}") from None
    from kitchen_sim.env.kitchen_env import KitchenEnv

    try:
        # The task the episode was recorded under, which may override the kitchen's own.
        return KitchenEnv(scene, task=[tuple(goal) for goal in episode["task"]], **config)
    except KitchenSimError as exc:
        raise EpisodeError(f"{where}: kitchen {episode['kitchen']!r} cannot be loaded: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise EpisodeError(f"{where}: env: {exc}") from None


def check_scene(episode: dict[str, Any], env: KitchenEnv, *, force: bool = False, where: str = "episode") -> bool:
    """Check that an env's scene is the one an episode was recorded in.

    Args:
        episode: The episode document.
        env: The env to replay in.
        force: Accept a changed scene.
        where: The file name, for messages.

    Returns:
        Whether the scene changed (only possible with ``force``).

    Raises:
        EpisodeError: If the scene changed and ``force`` is false.
    """
    current = scene_sha256(env.world.scene_dir)
    changed = current != episode["scene_sha256"]
    if changed and not force:
        raise EpisodeError(
            f"{where}: kitchen {episode['kitchen']!r} changed since recording (scene sha256 "
            f"{episode['scene_sha256'][:12]}... recorded, {current[:12]}... now); "
            "pass --force to replay against the new scene")
    return changed


def rerun(episode: dict[str, Any], env: KitchenEnv, *, policy: Policy | None = None,
          frames: list[np.ndarray] | None = None, top_down: bool = True) -> dict[str, Any]:
    """Play an episode again, with its seed and start, and record what happens now.

    Args:
        episode: The episode document.
        env: The env to play in (it is reset).
        policy: Who acts; the recorded actions, in order, if None (see `source_policy`).
        frames: If a list is given, one frame per state is appended.
        top_down: Put a top-down view beside the camera view in the frames.

    Returns:
        The new episode document; it stops early if the task now completes sooner.
    """
    if policy is None:
        policy = planner_policy([Actions[s["action"]] for s in episode["steps"]])
    return run_episode(env, policy, source=episode["source"], seed=episode["seed"], start=episode["start"],
                       max_steps=episode["max_steps"], frames=frames, top_down=top_down)


def source_policy(episode: dict[str, Any], env: KitchenEnv, *, force: bool = False,
                  where: str = "episode", load_run: RunLoader | None = None) -> Policy:
    """Rebuild the policy that recorded an episode: the same checkpoint, the planner, or the seeded random policy.

    Args:
        episode: The episode document.
        env: The env it will act in (the planner plans in it).
        force: Accept a checkpoint whose sha256 differs from the recorded one.
        where: The file name, for messages.
        load_run: Loads a run directory's policy, for a source that is a trained policy (the
            learner's ``agent.policy.load_run_policy``; the simulator does not import the learner).

    Returns:
        The policy.

    Raises:
        EpisodeError: If the source cannot be rebuilt, or its checkpoint changed and ``force`` is false.
    """
    source = episode["source"]
    if source["kind"] == "random":
        if not _is_int(source.get("seed")) or source["seed"] < 0:
            raise EpisodeError(f"{where}: source.seed: expected a non-negative integer for a random policy")
        return random_policy(source["seed"])
    if source["kind"] == "planner":
        from kitchen_sim.planner.search import plan

        return planner_policy(plan(env).actions)
    checkpoint, run_dir = source.get("checkpoint"), source.get("run_dir")
    if not isinstance(checkpoint, str) or not isinstance(run_dir, str):
        raise EpisodeError(f"{where}: source: a policy source needs 'checkpoint' and 'run_dir' paths")
    if not Path(checkpoint).is_file():
        raise EpisodeError(f"{where}: source.checkpoint: {checkpoint} no longer exists")
    if file_sha256(checkpoint) != source.get("sha256") and not force:
        raise EpisodeError(f"{where}: source.checkpoint: {checkpoint} changed since recording (sha256 differs); "
                           "pass --force to compare the new policy")
    if load_run is None:
        raise EpisodeError(f"{where}: source: replaying a trained policy needs its loader (the learner's "
                           "agent.policy.load_run_policy)")
    return load_run(run_dir, episode["kitchen"]).act


def compare_episodes(recorded: dict[str, Any], replayed: dict[str, Any], *, actions: bool = False) -> dict[str, Any]:
    """Compare two runs field by field.

    Args:
        recorded: The recorded episode.
        replayed: The episode from `rerun`.
        actions: Compare the actions too (the policy chose them anew), before every other field.

    Returns:
        ``{"steps", "identical", "first_divergence", "differing_steps"}``; ``first_divergence`` is
        null or ``{"step", "field", "recorded", "replayed"}``, where step 0 is the state after reset
        and step t the state after the t-th action.
    """
    pairs = [(recorded["start_state"], replayed["start_state"], START_FIELDS)]
    fields = ("action", *COMPARED_FIELDS) if actions else COMPARED_FIELDS
    pairs += [(rec, new, fields) for rec, new in zip(recorded["steps"], replayed["steps"], strict=False)]
    first = None
    differing = 0
    for t, (rec, new, names) in enumerate(pairs):
        name = next((f for f in names if rec[f] != new[f]), None)
        if name is not None:
            differing += 1
            if first is None:
                first = {"step": t, "field": name, "recorded": rec[name], "replayed": new[name]}
    if first is None and len(replayed["steps"]) > len(recorded["steps"]):
        t = len(recorded["steps"])
        first = {"step": t + 1, "field": "action", "recorded": None, "replayed": replayed["steps"][t]["action"]}
        differing += 1
    return {"steps": len(recorded["steps"]), "identical": first is None, "first_divergence": first,
            "differing_steps": differing}


def replay(episode: dict[str, Any], *, force: bool = False, policy: bool = False,
           where: str = "episode", load_run: RunLoader | None = None) -> dict[str, Any]:
    """Re-run an episode in a fresh env and compare every recorded field.

    Args:
        episode: A checked episode document (see `load_episode`).
        force: Compare even though the scene (or the checkpoint) changed since recording.
        policy: Let the recorded source choose the actions again (see `source_policy`) and compare
            them too, instead of replaying the recorded actions.
        where: The file name, for messages.
        load_run: Loads a run directory's policy (see `source_policy`).

    Returns:
        The `compare_episodes` result, with ``"scene_changed"`` added.

    Raises:
        EpisodeError: If the kitchen is unknown, or its scene changed and ``force`` is false.
    """
    env = episode_env(episode, where)
    try:
        changed = check_scene(episode, env, force=force, where=where)
        actor = source_policy(episode, env, force=force, where=where, load_run=load_run) if policy else None
        replayed = rerun(episode, env, policy=actor)
        return {**compare_episodes(episode, replayed, actions=policy), "scene_changed": changed}
    finally:
        env.close()


def replay_file(path: str | os.PathLike[str], *, force: bool = False, policy: bool = False,
                load_run: RunLoader | None = None) -> dict[str, Any]:
    """Load an episode file and replay it (see `replay`).

    Args:
        path: The episode file.
        force: Compare even though the scene changed.
        policy: Let the recorded source choose the actions again.
        load_run: Loads a run directory's policy (see `source_policy`).

    Returns:
        The comparison, with ``"file"`` and ``"kitchen"`` added.
    """
    episode = load_episode(path)
    return {"file": str(path), "kitchen": episode["kitchen"],
            **replay(episode, force=force, policy=policy, where=str(path), load_run=load_run)}


# -- maps and the evaluate hook ----------------------------------------------------------------------


def optimal_poses(episode: dict[str, Any]) -> tuple[Pose, ...]:
    """Return the planner's optimal path for an episode's env and task, or nothing when it cannot plan there.

    Args:
        episode: The episode document.

    Returns:
        The poses, start first; empty for the ``goal`` target rule or an unsolvable kitchen.
    """
    from kitchen_sim.planner.search import PlanningError, plan

    if episode["env"].get("interaction_target") != "nearest":
        return ()
    env = episode_env(episode)
    try:
        return plan(env).poses
    except PlanningError:
        return ()
    finally:
        env.close()


def draw_episode_map(env: KitchenEnv, episode: dict[str, Any], out: str | os.PathLike[str], *,
                     optimal: Sequence[Pose] | None = None, overwrite: bool = False) -> Path:
    """Draw the kitchen from above with the episode's path, its failed actions, and the optimal path.

    Args:
        env: The env the episode ran in (drawn in its current state).
        episode: The episode document.
        out: The PNG file.
        optimal: The optimal path; planned from the header's env config and task if None.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.
    """
    from kitchen_sim.core.files import write_bytes_atomically
    from kitchen_sim.core.mdp import Pose
    from kitchen_sim.media.maps import draw_map

    out = Path(out)
    if not overwrite and out.exists():
        raise FileExistsError(f"{out} exists (pass --overwrite to replace it)")
    states = [episode["start_state"], *episode["steps"]]
    path = [Pose(*s["pose"]) for s in states]
    failures = [Pose(*s["pose"]) for s in episode["steps"] if s["failed"]]
    if optimal is None:
        optimal = optimal_poses(episode)
    summary = episode["summary"]
    source = episode["source"]["kind"]
    title = (f"{episode['kitchen']} ({source}): {'success' if summary['success'] else 'no success'}, "
             f"{summary['actions']} actions, {summary['fails']} fails"
             + (f"; optimal {len(optimal) - 1}" if optimal else ""))
    data = draw_map(env.world, None, path=path, failures=failures, optimal=optimal,
                    goal_types=sorted({g.object_type for g in env.task}), title=title)
    return write_bytes_atomically(out, data)


def record_episode(
    kitchen: str | os.PathLike[str] | Any,
    policy: Policy,
    out_dir: str | os.PathLike[str],
    *,
    source: dict[str, Any],
    seed: int | None = 0,
    env_config: dict[str, Any] | None = None,
    video: str | None = ".gif",
    map_png: bool = True,
    optimal: Sequence[Pose] | None = None,
    stem: str | None = None,
    max_steps: int = MAX_EPISODE_STEPS,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Record one episode into a directory: ``<stem>.json``, the video and the map.

    This is what ``kitchen-sim evaluate`` calls for each kitchen's test episode.

    Args:
        kitchen: A kitchen name or spec path, or a `KitchenEnv` (possibly wrapped) to record in.
        policy: Maps an observation to an action.
        out_dir: The directory, such as ``runs/<run>/episodes``.
        source: The header's source entry, e.g. `policy_source(checkpoint)` or ``{"kind": "planner"}``.
        seed: Seed passed to ``env.reset``.
        env_config: Env arguments when ``kitchen`` is a name (ignored for an env).
        video: ``.gif``, ``.mp4`` or None for no video.
        map_png: Whether to draw the map.
        optimal: The planner's poses (``plan(...).poses``) for the map; planned here if None.
        stem: File name stem; the kitchen's name if None.
        max_steps: Truncate after this many actions.
        overwrite: Whether existing files may be replaced.

    Returns:
        ``{"kitchen", "episode", "video", "map", "frames", "summary"}`` with the paths written (or None).
    """
    env = kitchen_env(kitchen, env_config)
    name = display_name(env.config.scene)
    out = Path(out_dir)
    stem = stem or name
    paths = {"episode": out / f"{stem}.json", "video": out / f"{stem}{video}" if video else None,
             "map": out / f"{stem}.png" if map_png else None}
    if video:
        from kitchen_sim.media.render import check_video_path

        check_video_path(paths["video"])
    for p in paths.values():
        if p is not None:
            check_writable(p, overwrite=overwrite)
    frames: list[np.ndarray] | None = [] if video else None
    episode = run_episode(env, policy, source=source, seed=seed, max_steps=max_steps, frames=frames)
    write_episode(episode, paths["episode"], overwrite=overwrite)
    if video:
        from kitchen_sim.media.render import write_video

        write_video(paths["video"], frames or [], overwrite=overwrite)
    if map_png:
        draw_episode_map(env, episode, paths["map"], optimal=optimal, overwrite=overwrite)
    return {"kitchen": name, **{k: (str(v) if v else None) for k, v in paths.items()},
            "frames": len(frames) if frames is not None else 0, "summary": episode["summary"]}
