"""The scene spec: a human-friendly TOML (or JSON) description of a kitchen, parsed into dataclasses.

Parsing checks the structure of the spec (kinds, fields, types, units) and reports every problem
with its field path. Geometric checks that need the compiled scene live in `kitchen_sim.checks.validate`.
See ``docs/scene-spec.md`` for the reference of every field.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kitchen_sim.authoring.catalogue import CATALOGUE, FACINGS
from kitchen_sim.core.actions import INTERACTION_ACTIONS
from kitchen_sim.core.errors import SpecError
from kitchen_sim.core.vocabulary import OBJECT_TYPES, PROPERTIES

SPEC_VERSION = 1
"""The spec format version this code reads."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a spec.

    Attributes:
        field: Dotted field path, such as ``furniture[2].size``.
        message: What is wrong.
        severity: ``"error"`` or ``"warning"``.
    """

    field: str
    message: str
    severity: str = "error"

    def __str__(self) -> str:
        """Return ``field: message``."""
        return f"{self.field}: {self.message}"


@dataclass(frozen=True)
class RoomSpec:
    """The room: an axis-aligned outline polygon, walled on every edge.

    Attributes:
        outline: Corner points (x, y) in metres, in order around the room.
        wall_height: Wall height in metres.
        wall_thickness: Wall thickness in metres, built outside the outline.
    """

    outline: tuple[tuple[float, float], ...]
    wall_height: float = 2.5
    wall_thickness: float = 0.1


@dataclass(frozen=True)
class FurnitureSpec:
    """One piece of furniture from the catalogue.

    Attributes:
        id: Unique name, used by ``on``/``in`` references.
        kind: Catalogue kind, such as ``counter`` or ``fridge``.
        center: Centre (x, y) of its footprint in metres (for wall-mounted kinds, derived from ``wall``).
        size: Width, depth and height in metres, before rotation by ``facing``.
        facing: Which way its front faces: ``north`` (+y), ``south``, ``east`` (+x) or ``west``.
        hinge: Door hinge side seen from the front, ``left`` or ``right`` (openable kinds).
        on: Id of the furniture it stands on (appliances), or None for the floor.
        wall: Outline edge index it is mounted on (light switch, wall shelf).
        at: Distance in metres along the wall edge from its first corner.
        height: Mounting height of its centre in metres (wall-mounted kinds).
        states: Initial property values, such as ``{isToggled = true}``.
    """

    id: str
    kind: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    facing: str = "north"
    hinge: str = "right"
    on: str | None = None
    wall: int | None = None
    at: float | None = None
    height: float | None = None
    states: Mapping[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class ObjectSpec:
    """One small object of a seed type.

    Attributes:
        id: Unique name.
        type: Seed object type, such as ``Apple``.
        on: Id of the furniture it rests on.
        inside: Id of the openable furniture it rests in (``in`` in the file).
        at: Offset (dx, dy) in metres from the receptacle's centre.
        position: Absolute (x, y, z) of its bottom centre in metres, instead of a receptacle.
        states: Initial property values.
    """

    id: str
    type: str
    on: str | None = None
    inside: str | None = None
    at: tuple[float, float] = (0.0, 0.0)
    position: tuple[float, float, float] | None = None
    states: Mapping[str, bool] = field(default_factory=dict)


@dataclass(frozen=True)
class RobotSpec:
    """The robot's start pose.

    Attributes:
        start: Start position (x, y) in metres, on the 0.25 m grid.
        heading: Start heading in degrees: 0 faces +x (east), 90 faces +y (north).
    """

    start: tuple[float, float]
    heading: int = 0


@dataclass(frozen=True)
class SubGoalSpec:
    """One sub-goal: an interaction action on an object type.

    Attributes:
        action: An interaction action name, such as ``OpenObject``.
        object: The object type it acts on, such as ``Fridge``.
    """

    action: str
    object: str


@dataclass(frozen=True)
class SceneSpec:
    """A whole kitchen.

    Attributes:
        name: Kitchen name.
        description: One line saying what the task is.
        room: The room outline and walls.
        robot: The start pose.
        task: Ordered sub-goals.
        furniture: Furniture pieces.
        objects: Small objects.
        source: The file it was read from, if any.
    """

    name: str
    description: str
    room: RoomSpec
    robot: RobotSpec
    task: tuple[SubGoalSpec, ...]
    furniture: tuple[FurnitureSpec, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    source: str | None = None


class _Reader:
    """Collects problems while reading untyped data, so every problem is reported at once."""

    def __init__(self) -> None:
        self.problems: list[Problem] = []

    def fail(self, where: str, message: str) -> None:
        self.problems.append(Problem(where, message))

    def table(self, data: Any, where: str, allowed: set[str]) -> dict[str, Any]:
        if not isinstance(data, dict):
            self.fail(where, f"expected a table, got {type(data).__name__}")
            return {}
        for key in sorted(set(data) - allowed):
            self.fail(f"{where}.{key}" if where else key, f"unknown field (allowed: {', '.join(sorted(allowed))})")
        return data

    def number(self, data: dict[str, Any], key: str, where: str, default: float | None = None,
               positive: bool = False) -> float | None:
        value = data.get(key, default)
        path = f"{where}.{key}" if where else key
        if value is None:
            if default is None and key in data:
                self.fail(path, "expected a number")
            return None
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(path, f"expected a finite number, got {value!r}")
            return None
        if positive and value <= 0:
            self.fail(path, f"must be positive, got {value!r}")
            return None
        return float(value)

    def vector(self, data: dict[str, Any], key: str, where: str, length: int,
               default: tuple[float, ...] | None = None, positive: bool = False) -> tuple[float, ...] | None:
        path = f"{where}.{key}" if where else key
        value = data.get(key, default)
        if value is None:
            return None
        if (not isinstance(value, list | tuple) or len(value) != length
                or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                           for v in value)):
            self.fail(path, f"expected {length} finite numbers, got {value!r}")
            return None
        if positive and any(v <= 0 for v in value):
            self.fail(path, f"every entry must be positive, got {value!r}")
            return None
        return tuple(float(v) for v in value)

    def string(self, data: dict[str, Any], key: str, where: str, default: str | None = None,
               choices: tuple[str, ...] | None = None) -> str | None:
        path = f"{where}.{key}" if where else key
        value = data.get(key, default)
        if value is None:
            return None
        if not isinstance(value, str) or not value:
            self.fail(path, f"expected a non-empty string, got {value!r}")
            return None
        if choices is not None and value not in choices:
            self.fail(path, f"unknown value {value!r} (expected one of: {', '.join(choices)})")
            return None
        return value

    def states(self, data: dict[str, Any], where: str) -> dict[str, bool]:
        raw = data.get("states", {})
        path = f"{where}.states"
        if not isinstance(raw, dict):
            self.fail(path, "expected a table of property = true|false")
            return {}
        out: dict[str, bool] = {}
        for key, value in raw.items():
            if key not in PROPERTIES:
                self.fail(f"{path}.{key}", "unknown property")
            elif not isinstance(value, bool):
                self.fail(f"{path}.{key}", f"expected true or false, got {value!r}")
            elif key == "isPickedUp" and value:
                self.fail(f"{path}.{key}", "an object starts in the kitchen, not held: leave isPickedUp out")
            else:
                out[key] = value
        return out


def _read_room(r: _Reader, raw: Any) -> RoomSpec | None:
    data = r.table(raw, "room", {"outline", "wall_height", "wall_thickness"})
    outline_raw = data.get("outline")
    outline: list[tuple[float, float]] = []
    if not isinstance(outline_raw, list) or len(outline_raw) < 4:
        r.fail("room.outline", "expected a list of at least 4 [x, y] corners")
    else:
        for k, point in enumerate(outline_raw):
            if (not isinstance(point, list) or len(point) != 2
                    or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                               for v in point)):
                r.fail(f"room.outline[{k}]", f"expected [x, y] in metres, got {point!r}")
                return None
            outline.append((float(point[0]), float(point[1])))
        for k, (a, b) in enumerate(zip(outline, outline[1:] + outline[:1], strict=True)):
            if (a[0] == b[0]) == (a[1] == b[1]):
                r.fail(f"room.outline[{k}]", f"edge {a}->{b} must be axis-aligned and non-empty")
    height = r.number(data, "wall_height", "room", 2.5, positive=True)
    thickness = r.number(data, "wall_thickness", "room", 0.1, positive=True)
    if not outline or height is None or thickness is None:
        return None
    return RoomSpec(tuple(outline), height, thickness)


def _read_robot(r: _Reader, raw: Any) -> RobotSpec | None:
    data = r.table(raw, "robot", {"start", "heading"})
    start = r.vector(data, "start", "robot", 2)
    heading = data.get("heading", 0)
    if "start" not in data:
        r.fail("robot.start", "missing: the robot's start [x, y] in metres")
    if isinstance(heading, bool) or not isinstance(heading, int) or heading % 90:
        r.fail("robot.heading", f"expected a multiple of 90 degrees, got {heading!r}")
        return None
    if start is None:
        return None
    return RobotSpec((start[0], start[1]), heading % 360)


def _read_task(r: _Reader, raw: Any) -> tuple[SubGoalSpec, ...]:
    if not isinstance(raw, list) or not raw:
        r.fail("task", "expected at least one [[task]] sub-goal")
        return ()
    goals = []
    actions = tuple(a.name for a in INTERACTION_ACTIONS)
    for k, item in enumerate(raw):
        where = f"task[{k}]"
        data = r.table(item, where, {"action", "object"})
        action = r.string(data, "action", where, choices=actions)
        obj = r.string(data, "object", where, choices=OBJECT_TYPES)
        if "action" not in data:
            r.fail(f"{where}.action", "missing")
        if "object" not in data:
            r.fail(f"{where}.object", "missing")
        if action and obj:
            goals.append(SubGoalSpec(action, obj))
    return tuple(goals)


def _read_furniture(r: _Reader, raw: Any) -> list[FurnitureSpec]:
    if not isinstance(raw, list):
        r.fail("furniture", "expected a list of [[furniture]] tables")
        return []
    out = []
    fields = {"id", "kind", "center", "size", "facing", "hinge", "on", "wall", "at", "height", "states"}
    for k, item in enumerate(raw):
        where = f"furniture[{k}]"
        data = r.table(item, where, fields)
        kind = r.string(data, "kind", where, choices=tuple(sorted(CATALOGUE)))
        ident = r.string(data, "id", where)
        if ident is None and "id" not in data:
            r.fail(f"{where}.id", "missing")
        if kind is None:
            if "kind" not in data:
                r.fail(f"{where}.kind", "missing")
            continue
        entry = CATALOGUE[kind]
        size = r.vector(data, "size", where, 3, entry.default_size, positive=True)
        facing = r.string(data, "facing", where, "north", choices=FACINGS)
        hinge = r.string(data, "hinge", where, "right", choices=("left", "right"))
        on = r.string(data, "on", where)
        wall = data.get("wall")
        at = r.number(data, "at", where)
        height = r.number(data, "height", where, entry.default_height)
        center = r.vector(data, "center", where, 2)
        if entry.placement == "wall":
            if isinstance(wall, bool) or not isinstance(wall, int) or wall < 0:
                r.fail(f"{where}.wall", f"expected the index of an outline edge, got {wall!r}")
                wall = None
            if at is None:
                r.fail(f"{where}.at", "missing: distance in metres along the wall")
            center = center or (0.0, 0.0)
        else:
            for key in ("wall", "at"):
                if key in data:
                    r.fail(f"{where}.{key}", f"only wall-mounted kinds take {key!r}")
            if center is None:
                r.fail(f"{where}.center", "missing: centre [x, y] in metres")
        if on is not None and entry.placement != "surface":
            r.fail(f"{where}.on", f"a {kind} stands on the floor")
        states = r.states(data, where)
        if ident and kind and size and facing and hinge and center is not None:
            out.append(FurnitureSpec(ident, kind, (center[0], center[1]), (size[0], size[1], size[2]), facing,
                                     hinge, on, wall if isinstance(wall, int) else None, at, height, states))
    return out


def _read_objects(r: _Reader, raw: Any) -> list[ObjectSpec]:
    if not isinstance(raw, list):
        r.fail("objects", "expected a list of [[objects]] tables")
        return []
    out = []
    for k, item in enumerate(raw):
        where = f"objects[{k}]"
        data = r.table(item, where, {"id", "type", "on", "in", "at", "position", "states"})
        ident = r.string(data, "id", where)
        if "id" not in data:
            r.fail(f"{where}.id", "missing")
        kind = r.string(data, "type", where, choices=OBJECT_TYPES)
        if "type" not in data:
            r.fail(f"{where}.type", "missing")
        on = r.string(data, "on", where)
        inside = r.string(data, "in", where)
        at = r.vector(data, "at", where, 2, (0.0, 0.0))
        position = r.vector(data, "position", where, 3)
        if sum(x is not None for x in (on, inside, position)) != 1:
            r.fail(where, "give exactly one of 'on', 'in' or 'position'")
            continue
        states = r.states(data, where)
        if ident and kind and at is not None:
            out.append(ObjectSpec(ident, kind, on, inside, (at[0], at[1]),
                                  None if position is None else (position[0], position[1], position[2]), states))
    return out


def spec_from_dict(data: Any, source: str | None = None) -> SceneSpec:
    """Build a `SceneSpec` from parsed TOML or JSON data.

    Args:
        data: The parsed document.
        source: The file it came from, named in errors.

    Returns:
        The spec.

    Raises:
        SpecError: Naming the first problem; ``problems`` on the error lists all of them.
    """
    r = _Reader()
    top = r.table(data, "", {"version", "name", "description", "room", "robot", "task", "furniture", "objects"})
    version = top.get("version", SPEC_VERSION)
    if version != SPEC_VERSION:
        r.fail("version", f"unsupported spec version {version!r} (this kitchen_sim reads {SPEC_VERSION})")
    name = r.string(top, "name", "")
    if "name" not in top:
        r.fail("name", "missing")
    description = r.string(top, "description", "", "") if top.get("description") else ""
    room = _read_room(r, top.get("room")) if "room" in top else None
    if "room" not in top:
        r.fail("room", "missing [room] table")
    robot = _read_robot(r, top.get("robot")) if "robot" in top else None
    if "robot" not in top:
        r.fail("robot", "missing [robot] table")
    task = _read_task(r, top.get("task"))
    furniture = _read_furniture(r, top.get("furniture", []))
    objects = _read_objects(r, top.get("objects", []))
    ids: dict[str, str] = {}
    for group, items in (("furniture", furniture), ("objects", objects)):
        for k, item in enumerate(items):
            if item.id in ids:
                r.fail(f"{group}[{k}].id", f"duplicate id {item.id!r} (first used in {ids[item.id]})")
            ids.setdefault(item.id, f"{group}[{k}]")
    if r.problems or room is None or robot is None or name is None:
        problems = r.problems or [Problem("", "incomplete spec")]
        error = SpecError(problems[0].message, path=source, field=problems[0].field or None)
        error.problems = problems  # type: ignore[attr-defined]
        raise error
    return SceneSpec(name, description or "", room, robot, task, tuple(furniture), tuple(objects), source)


def load_spec(path: str | Path) -> SceneSpec:
    """Read a spec file (``.toml`` or ``.json``).

    Args:
        path: The spec file.

    Returns:
        The parsed spec.

    Raises:
        SpecError: If the file is missing, unreadable, not valid TOML/JSON, or malformed.
    """
    path = Path(path)
    try:
        text = path.read_bytes()
    except OSError as exc:
        raise SpecError(f"cannot read spec: {exc.strerror or exc}", path=str(path)) from None
    try:
        if path.suffix == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SpecError(f"not valid {'JSON' if path.suffix == '.json' else 'TOML'}: {exc}", path=str(path)) from None
    except RecursionError:
        raise SpecError("not a scene spec: nested too deeply", path=str(path)) from None
    return spec_from_dict(data, source=str(path))
