"""Reading a compiled scene's manifest (``scene.json``) and checking its shape before anything uses it.

The compiler writes the manifest, but a scene directory can be handed over, edited or damaged, so
every field the world and the env read is checked here, and a bad one is a `SceneError` naming the
file and the field.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from kitchen_sim.core.actions import to_action
from kitchen_sim.core.errors import SceneError
from kitchen_sim.core.vocabulary import PROPERTIES, TYPE_INFO

MANIFEST = "scene.json"
"""The manifest's file name inside a scene directory."""
MANIFEST_VERSION = 1
"""The manifest format this code reads and the compiler writes."""


def is_number(value: Any) -> bool:
    """Return whether a JSON value is a finite number (true and false are not numbers).

    Args:
        value: The value.

    Returns:
        True for a finite int or float.
    """
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


_BODY_FIELDS: dict[str, tuple[type | tuple[type, ...], str]] = {
    "id": (str, "a string"),
    "kind": (str, "a string"),
    "type": ((str, type(None)), "a string or null"),
    "urdf": (str, "a string"),
    "openable": (bool, "true or false"),
    "pickupable": (bool, "true or false"),
    "toggleable": (bool, "true or false"),
}


def read_manifest(scene_dir: Path) -> dict[str, Any]:
    """Read and check a scene directory's manifest.

    Args:
        scene_dir: The compiled scene directory.

    Returns:
        The manifest document.

    Raises:
        SceneError: If it is missing, not JSON, of another format, or a field is missing or malformed.
    """
    path = scene_dir / MANIFEST
    try:
        data = json.loads(path.read_text())
    except OSError:
        raise SceneError(f"{path}: scene manifest not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise SceneError(f"{path}: not a scene manifest (nested too deeply)") from None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_VERSION:
        found = data.get("format") if isinstance(data, dict) else data
        raise SceneError(f"{path}: unsupported manifest format {found!r}")
    for key in ("name", "robot", "task", "bodies", "outline"):
        if key not in data:
            raise SceneError(f"{path}: missing field {key!r}")
    try:
        _check(data)
    except ValueError as exc:
        raise SceneError(f"{path}: {exc}") from None
    return data


def _numbers(value: Any, n: int) -> bool:
    return isinstance(value, list) and len(value) == n and all(is_number(v) for v in value)


def _check(data: dict[str, Any]) -> None:
    """Raise ValueError naming the first malformed field the world or the env would read."""
    if not isinstance(data["name"], str) or not data["name"]:
        raise ValueError(f"name: expected a non-empty string, got {data['name']!r}")
    robot = data["robot"]
    if not isinstance(robot, dict) or not _numbers(robot.get("start"), 2) or not is_number(robot.get("heading")):
        raise ValueError(f"robot: expected {{\"start\": [x, y], \"heading\": degrees}}, got {robot!r}")
    outline = data["outline"]
    if not isinstance(outline, list) or len(outline) < 3 or not all(_numbers(p, 2) for p in outline):
        raise ValueError("outline: expected at least three [x, y] points")
    task = data["task"]
    if not isinstance(task, list):
        raise ValueError(f"task: expected a list of sub-goals, got {task!r}")
    for k, goal in enumerate(task):
        if not isinstance(goal, dict) or not isinstance(goal.get("object"), str):
            raise ValueError(f"task[{k}]: expected {{\"action\", \"object\"}}, got {goal!r}")
        try:
            to_action(goal.get("action"))
        except ValueError:
            raise ValueError(f"task[{k}].action: unknown action {goal.get('action')!r}") from None
    bodies = data["bodies"]
    if not isinstance(bodies, list):
        raise ValueError(f"bodies: expected a list, got {bodies!r}")
    seen: set[str] = set()
    for k, body in enumerate(bodies):
        if not isinstance(body, dict):
            raise ValueError(f"bodies[{k}]: expected a table, got {body!r}")
        for name, (kind, words) in _BODY_FIELDS.items():
            if name not in body:
                raise ValueError(f"bodies[{k}].{name}: missing")
            if not isinstance(body[name], kind):
                raise ValueError(f"bodies[{k}].{name}: expected {words}, got {body[name]!r}")
        if not _numbers(body.get("position"), 3) or not is_number(body.get("yaw")):
            raise ValueError(f"bodies[{k}]: expected a position [x, y, z] and a yaw")
        _check_body(k, body, seen)


def _check_body(k: int, body: dict[str, Any], seen: set[str]) -> None:
    """Raise ValueError for a body the world could not model: its fields have the right types already."""
    where, ident, otype = f"bodies[{k}]", body["id"], body["type"]
    if ident in seen:
        raise ValueError(f"{where}.id: duplicate id {ident!r}")
    seen.add(ident)
    # The door-free settling client leaves out every openable body: the world must know each one's
    # doors, and none may be a body that drops.
    if body["openable"] and otype is None:
        raise ValueError(f"{where}.type: an openable body needs an object type")
    if body["openable"] and body["pickupable"]:
        raise ValueError(f"{where}: a body cannot be both openable and pickupable")
    if otype is not None and otype not in TYPE_INFO:
        raise ValueError(f"{where}.type: unknown object type {otype!r}")
    states = body.get("states", {})
    if not isinstance(states, dict):
        raise ValueError(f"{where}.states: expected a table, got {states!r}")
    for prop, value in states.items():
        if prop not in PROPERTIES:
            raise ValueError(f"{where}.states.{prop}: unknown property")
        if not isinstance(value, bool):
            raise ValueError(f"{where}.states.{prop}: expected true or false, got {value!r}")
        if prop == "isPickedUp" and value:
            raise ValueError(f"{where}.states.isPickedUp: a body starts in the kitchen, not held")
