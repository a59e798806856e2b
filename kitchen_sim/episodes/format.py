"""The episode file: its format and version, the digests it records, and reading, checking and writing it.

An episode file says which kitchen (and which exact build of it, by hash), which env config, seed
and policy produced it, then what happened at every step. ``docs/episodes.md`` documents the
format; `FORMAT_VERSION` is bumped whenever a reader of the old version would misread the new one.

Episode files are parsed as JSON and checked field by field, the env block and task by `EnvConfig`
too; nothing in them is executed. Reading and checking a file builds no env and starts no physics,
so a bad file is refused at once.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from kitchen_sim.core.actions import ACTIONS
from kitchen_sim.core.errors import EpisodeError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.core.manifest import is_number
from kitchen_sim.core.mdp import START_MODES
from kitchen_sim.env.config import EnvConfig

FORMAT = "kitchen_sim.episode"
FORMAT_VERSION = 1

ENV_KEYS = tuple(f.name for f in dataclasses.fields(EnvConfig)
                 if f.name not in ("task", "start", *EnvConfig.RUNTIME_FIELDS))
"""The header's ``env`` block: every `EnvConfig` field that changes behaviour, except the task and the
start, which the header records as fields of their own (``task``; ``start`` is the reset's option).
Version 1 holds ``scene``, ``obs_mode``, ``interaction_target``, ``fov``, ``visibility_distance``,
``reach_distance``, ``reward`` and ``gamma``; a new field here needs a new version."""
COMPARED_FIELDS = ("target", "failed", "fail_reason", "reward", "subgoal", "pose", "held", "visible", "reachable",
                   "terminated", "truncated", "obs_sha256")
"""Step fields a replay compares, in this order; the first that differs is the divergence."""
START_FIELDS = ("subgoal", "pose", "held", "visible", "reachable", "obs_sha256")
"""Fields of the state after reset, compared as step 0."""
SOURCE_KINDS = ("planner", "random", "policy")
"""What may choose an episode's actions: the planner, the seeded random policy, or a trained policy."""


# -- digests -----------------------------------------------------------------------------------------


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


# -- the env a header describes ----------------------------------------------------------------------


def env_header(config: EnvConfig) -> dict[str, Any]:
    """Return the header's ``env`` block for an env's config.

    Args:
        config: The env's config (its scene made portable, see `kitchen_sim.episodes.run.portable_scene`).

    Returns:
        ``{key: value for key in ENV_KEYS}``.
    """
    data = config.to_dict()
    return {key: data[key] for key in ENV_KEYS}


def header_config(episode: dict[str, Any], where: str = "episode") -> EnvConfig:
    """Return the config of the env an episode was recorded in: its ``env`` block with its ``task``.

    The header's task is the one the env ran, the kitchen's own or an override, so the config
    always carries it.

    Args:
        episode: The episode document.
        where: The file name, for messages.

    Returns:
        The config.

    Raises:
        EpisodeError: Naming the field, if a value is not one an env takes.
    """
    try:
        config = EnvConfig.from_dict(episode["env"])
    except (TypeError, ValueError) as exc:
        raise EpisodeError(f"{where}: env: {exc}") from None
    try:
        return config.replace(task=episode["task"])
    except (TypeError, ValueError) as exc:
        raise EpisodeError(f"{where}: {exc}") from None


# -- writing -----------------------------------------------------------------------------------------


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


# -- reading and checking ----------------------------------------------------------------------------


_NAMES = {a.name for a in ACTIONS}


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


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
    "reward": (is_number, "a finite number"),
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
    # The JSON type of each of ENV_KEYS, named in the message; `header_config` then checks the values.
    "scene": (lambda v: isinstance(v, str) and bool(v), "a kitchen name or spec path"),
    "obs_mode": (lambda v: isinstance(v, str), "an observation mode name"),
    "interaction_target": (lambda v: isinstance(v, str), "a target rule name"),
    "fov": (is_number, "a number of degrees"),
    "visibility_distance": (is_number, "a number of metres"),
    "reach_distance": (is_number, "a number of metres"),
    "reward": (lambda v: isinstance(v, str), "a reward mode name"),
    "gamma": (is_number, "a discount in (0, 1]"),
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
    header_config(doc, where)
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
