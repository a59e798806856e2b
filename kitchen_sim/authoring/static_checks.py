"""The checks of a scene spec that need no physics: references, geometry and the task.

They are the second stage of ``kitchen-sim scene validate`` (after the spec's own structure checks
in `kitchen_sim.authoring.spec`): ``on``/``in``/``wall`` references, a room outline that crosses
itself, furniture that overlaps other furniture or reaches into a wall, wall-mounted pieces that run
past their wall, objects inside a wall, a start pose off the grid or outside the room, and goal
object types that are missing or cannot take their action. `kitchen_sim.checks` runs the stages that
need the compiled scene.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

from kitchen_sim.authoring.catalogue import CATALOGUE, surface_height
from kitchen_sim.authoring.compiler import (
    footprint,
    grid_point,
    wall_mount,
)
from kitchen_sim.authoring.spec import FurnitureSpec, Problem, SceneSpec
from kitchen_sim.core.actions import to_action
from kitchen_sim.core.errors import SpecError
from kitchen_sim.core.mdp import GRID
from kitchen_sim.core.outline import point_in_outline
from kitchen_sim.core.vocabulary import CAPABILITY_OF, TYPE_INFO

TOLERANCE = 0.001
"""Metres two boxes may overlap, or a piece may reach past a wall, before it counts."""
DOOR_CLEARANCE = 0.065
"""Metres a closed door reaches in front of its piece: hinge offset plus door thickness."""

_FACING_VECTOR = {"north": (0.0, 1.0), "east": (1.0, 0.0), "south": (0.0, -1.0), "west": (-1.0, 0.0)}


@dataclass(frozen=True)
class Report:
    """The outcome of validating one spec.

    Attributes:
        spec: The spec file (or ``<data>`` for an in-memory spec).
        problems: Every problem found, errors and warnings, in check order.
        optimal_actions: The planner's optimal plan length, or None when the planner did not run or failed.
    """

    spec: str
    problems: tuple[Problem, ...]
    optimal_actions: int | None = None

    @property
    def valid(self) -> bool:
        """Whether there is no error (warnings are allowed)."""
        return not self.errors

    @property
    def errors(self) -> tuple[Problem, ...]:
        """The problems of severity ``error``."""
        return tuple(p for p in self.problems if p.severity == "error")

    @property
    def warnings(self) -> tuple[Problem, ...]:
        """The problems of severity ``warning``."""
        return tuple(p for p in self.problems if p.severity == "warning")

    def to_json(self) -> dict[str, Any]:
        """Return ``{"spec", "valid", "problems": [{"field", "message", "severity"}], "optimal_actions"}``."""
        return {
            "spec": self.spec,
            "valid": self.valid,
            "problems": [{"field": p.field, "message": p.message, "severity": p.severity} for p in self.problems],
            "optimal_actions": self.optimal_actions,
        }

    def to_text(self) -> str:
        """Return one line per problem, then a verdict line."""
        lines = [f"{self.spec}: {p.severity}: {p.field or '(file)'}: {p.message}" for p in self.problems]
        if self.valid:
            plan = f", optimal plan {self.optimal_actions} actions" if self.optimal_actions is not None else ""
            lines.append(f"{self.spec}: valid ({counted(len(self.warnings), 'warning')}{plan})")
        else:
            lines.append(f"{self.spec}: invalid ({counted(len(self.errors), 'error')}, "
                         f"{counted(len(self.warnings), 'warning')})")
        return "\n".join(lines)


def counted(n: int, noun: str) -> str:
    """Return ``"1 error"``, ``"2 errors"``: a count with its noun in the right number.

    Args:
        n: The count.
        noun: The singular noun.

    Returns:
        The phrase.
    """
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


class Box(NamedTuple):
    """An axis-aligned box in world coordinates, metres."""

    x0: float
    y0: float
    z0: float
    x1: float
    y1: float
    z1: float

    def overlaps(self, other: Box) -> bool:
        """Whether the two boxes share more than `TOLERANCE` along every axis."""
        return (min(self.x1, other.x1) - max(self.x0, other.x0) > TOLERANCE
                and min(self.y1, other.y1) - max(self.y0, other.y0) > TOLERANCE
                and min(self.z1, other.z1) - max(self.z0, other.z0) > TOLERANCE)

    def within_xy(self, other: Box) -> bool:
        """Whether this box's footprint lies inside the other's, within `TOLERANCE`."""
        return (self.x0 >= other.x0 - TOLERANCE and self.y0 >= other.y0 - TOLERANCE
                and self.x1 <= other.x1 + TOLERANCE and self.y1 <= other.y1 + TOLERANCE)

    def xy(self) -> str:
        """The footprint as text, ``(x0, y0)-(x1, y1)`` in metres."""
        return f"({metres(self.x0)}, {metres(self.y0)})-({metres(self.x1)}, {metres(self.y1)})"


def metres(value: float) -> str:
    """Format metres for a message: at most three decimals, no trailing zeros, never ``-0``."""
    text = f"{value:.3f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def blocking_problems(spec: SceneSpec) -> list[Problem]:
    """The errors that leave a spec without a sound task: the outline, the task, the start pose.

    A broken outline, a task no object of the kitchen can do, or a start off the grid or outside the
    room. These need no physics, so `kitchen_sim.scenes.resolve_scene` refuses a spec with any of
    them when it loads it; problems of placement (furniture that overlaps, say) are left to
    ``kitchen-sim scene validate``.

    Args:
        spec: The parsed spec.

    Returns:
        The errors found.
    """
    problems = _check_outline(spec)
    if not any(p.field == "room.outline" for p in problems):
        problems += _check_start(spec)
    problems += _check_task(spec)
    return [p for p in problems if p.severity == "error"]


def static_checks(spec: SceneSpec) -> tuple[list[Problem], bool]:
    """Run the checks that need no physics.

    Args:
        spec: The parsed spec.

    Returns:
        The problems found, and whether the spec is sound enough (outline, references) to compile.
    """
    problems: list[Problem] = []
    problems += _check_outline(spec)
    problems += _check_task(spec)
    if any(p.field == "room.outline" for p in problems):
        # Without a sound outline, "inside a wall" has no meaning, so no geometry is checked.
        return problems, False
    refs = _check_references(spec)
    problems += refs
    boxes = _furniture_boxes(spec) if not refs else {}
    problems += _check_furniture(spec, boxes)
    problems += _check_objects_in_room(spec)
    problems += _check_start(spec)
    return problems, not refs


def spec_error_problems(exc: SpecError) -> tuple[Problem, ...]:
    """The problems a `SpecError` carries, or one problem made from its message."""
    problems = getattr(exc, "problems", None)
    if problems:
        return tuple(problems)
    message = str(exc)
    for prefix in (exc.path, exc.field):
        if prefix and message.startswith(f"{prefix}: "):
            message = message[len(prefix) + 2:]
    return (Problem(exc.field or "", message),)


def snap_to_grid(value: float) -> float:
    """The grid coordinate nearest a coordinate in metres."""
    return round(value / GRID) * GRID


# -- geometry from the spec alone --------------------------------------------------------------


def _area(points: list[tuple[float, float]]) -> float:
    return 0.5 * abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(points, points[1:] + points[:1], strict=True)))


def _area_inside(outline: tuple[tuple[float, float], ...], box: Box) -> float:
    """Area of a rectangle that lies inside the outline (Sutherland-Hodgman: the clip window is convex)."""
    polygon = list(outline)
    for axis, bound, keep_above in ((0, box.x0, True), (0, box.x1, False), (1, box.y0, True), (1, box.y1, False)):
        if not polygon:
            return 0.0
        clipped: list[tuple[float, float]] = []
        for a, b in zip(polygon, polygon[1:] + polygon[:1], strict=True):
            a_in = (a[axis] >= bound) if keep_above else (a[axis] <= bound)
            b_in = (b[axis] >= bound) if keep_above else (b[axis] <= bound)
            if a_in:
                clipped.append(a)
            if a_in != b_in:
                t = (bound - a[axis]) / (b[axis] - a[axis])
                clipped.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        polygon = clipped
    return _area(polygon) if len(polygon) >= 3 else 0.0


def outside_room(spec: SceneSpec, box: Box) -> bool:
    """Whether more of the box's footprint than `TOLERANCE` allows lies outside the room's outline."""
    area = (box.x1 - box.x0) * (box.y1 - box.y0)
    return area - _area_inside(spec.room.outline, box) > TOLERANCE * max(box.x1 - box.x0, box.y1 - box.y0)


def _check_outline(spec: SceneSpec) -> list[Problem]:
    outline = spec.room.outline
    n = len(outline)
    edges = [(outline[k], outline[(k + 1) % n]) for k in range(n)]
    problems = []
    for k in range(n):
        for m in range(k + 2, n):
            if k == 0 and m == n - 1:
                continue
            if _segments_touch(*edges[k], *edges[m]):
                problems.append(Problem("room.outline", f"edge {k} crosses or touches edge {m}: the outline must be "
                                                        "a simple polygon, corners in order around the room"))
    if not problems and _area(list(outline)) < GRID * GRID:
        problems.append(Problem("room.outline", "the room encloses no floor"))
    return problems


def _segments_touch(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float],
                    d: tuple[float, float]) -> bool:
    # Outline edges are axis-aligned, so two edges meet exactly when their bounding boxes intersect.
    return (min(a[0], b[0]) <= max(c[0], d[0]) and min(c[0], d[0]) <= max(a[0], b[0])
            and min(a[1], b[1]) <= max(c[1], d[1]) and min(c[1], d[1]) <= max(a[1], b[1]))


def _check_references(spec: SceneSpec) -> list[Problem]:
    """Problems that would stop the compiler: dangling ``on``/``in``/``wall`` references."""
    furniture = {f.id: f for f in spec.furniture}
    problems = []
    n = len(spec.room.outline)
    for k, f in enumerate(spec.furniture):
        where = f"furniture[{k}]"
        entry = CATALOGUE[f.kind]
        if entry.placement == "wall" and f.wall is not None:
            if f.wall >= n:
                problems.append(Problem(f"{where}.wall", f"wall {f.wall} does not exist (the outline has {n} edges, "
                                                         f"0 to {n - 1})"))
            elif f.at is not None:
                a, b = spec.room.outline[f.wall], spec.room.outline[(f.wall + 1) % n]
                length = math.dist(a, b)
                if not 0 <= f.at <= length:
                    problems.append(Problem(f"{where}.at", f"at = {f.at:g} m lies off wall {f.wall}, which runs "
                                                           f"{length:g} m from {a} to {b}"))
        if f.on is None:
            continue
        base = furniture.get(f.on)
        if base is None:
            problems.append(Problem(f"{where}.on", f"no furniture with id {f.on!r}"))
        elif base.on is not None:
            problems.append(Problem(f"{where}.on", f"{f.on!r} itself stands on {base.on!r}; stack only one level"))
        elif CATALOGUE[base.kind].openable:
            problems.append(Problem(f"{where}.on", f"{f.on!r} is a {base.kind}: a {f.kind} on it would stand on its "
                                                   "inner floor or shelf, inside it"))
        elif not CATALOGUE[base.kind].receptacle:
            problems.append(Problem(f"{where}.on", f"{f.on!r} is a {base.kind}, which has no surface to stand on"))
    for k, o in enumerate(spec.objects):
        key, target = ("on", o.on) if o.on is not None else ("in", o.inside)
        if target is None:
            continue
        where = f"objects[{k}].{key}"
        base = furniture.get(target)
        if base is None:
            problems.append(Problem(where, f"no furniture with id {target!r}"))
        elif key == "in" and not CATALOGUE[base.kind].openable:
            problems.append(Problem(where, f"{target!r} is a {base.kind}, which nothing goes in "
                                           "(only fridges and cabinets)"))
        elif key == "on" and not CATALOGUE[base.kind].receptacle:
            problems.append(Problem(where, f"{target!r} is a {base.kind}, which nothing goes on"))
    return problems


def _furniture_boxes(spec: SceneSpec) -> dict[str, Box]:
    """World boxes of every piece, placed as the compiler places them (references must be sound)."""
    furniture = {f.id: f for f in spec.furniture}
    boxes: dict[str, Box] = {}

    def place(f: FurnitureSpec) -> Box:
        if f.id in boxes:
            return boxes[f.id]
        entry = CATALOGUE[f.kind]
        w, d, h = f.size
        if entry.placement == "wall":
            (px, py), facing = wall_mount(spec, f.wall or 0, f.at or 0.0)
            fx, fy = _FACING_VECTOR[facing]
            x0, y0, x1, y1 = footprint((px + fx * d / 2, py + fy * d / 2), f.size, facing)
            z = f.height if f.height is not None else (entry.default_height or 0.0)
            z0, z1 = (z - h / 2, z + h / 2) if f.kind == "light_switch" else (z - h, z)
        else:
            x0, y0, x1, y1 = footprint(f.center, f.size, f.facing)
            z0 = 0.0
            if f.on is not None:
                base = furniture[f.on]
                z0 = place(base).z0 + surface_height(base.kind, base.size)
            z1 = z0 + h
        boxes[f.id] = Box(x0, y0, z0, x1, y1, z1)
        return boxes[f.id]

    for f in spec.furniture:
        place(f)
    return boxes


def _door_box(f: FurnitureSpec, box: Box) -> Box:
    fx, fy = _FACING_VECTOR[f.facing]
    reach = DOOR_CLEARANCE
    if fx > 0:
        return box._replace(x0=box.x1, x1=box.x1 + reach)
    if fx < 0:
        return box._replace(x0=box.x0 - reach, x1=box.x0)
    if fy > 0:
        return box._replace(y0=box.y1, y1=box.y1 + reach)
    return box._replace(y0=box.y0 - reach, y1=box.y0)


def _check_furniture(spec: SceneSpec, boxes: Mapping[str, Box]) -> list[Problem]:
    if not boxes:
        return []
    problems = []
    pieces = list(enumerate(spec.furniture))
    for k, f in pieces:
        box = boxes[f.id]
        where = f"furniture[{k}]"
        entry = CATALOGUE[f.kind]
        if entry.placement == "wall":
            edge = spec.room.outline[f.wall or 0], spec.room.outline[((f.wall or 0) + 1) % len(spec.room.outline)]
            length = math.dist(*edge)
            at = f.at or 0.0
            if at - f.size[0] / 2 < -TOLERANCE or at + f.size[0] / 2 > length + TOLERANCE:
                problems.append(Problem(f"{where}.at", f"a {f.kind} {f.size[0]:g} m wide at {at:g} m runs past the "
                                                       f"end of wall {f.wall} ({length:g} m long)"))
            if box.z0 < -TOLERANCE or box.z1 > spec.room.wall_height + TOLERANCE:
                problems.append(Problem(f"{where}.height", f"spans {metres(box.z0)}-{metres(box.z1)} m, "
                                                           f"outside the wall (0-{spec.room.wall_height:g} m high)"))
        elif outside_room(spec, box):
            problems.append(Problem(f"{where}.center", f"footprint {box.xy()} reaches into a wall or outside "
                                                       "the room outline"))
        if f.on is not None and not box.within_xy(boxes[f.on]):
            problems.append(Problem(f"{where}.center", f"footprint {box.xy()} overhangs its support {f.on!r} "
                                                       f"{boxes[f.on].xy()}"))
        if box.z1 > spec.room.wall_height + TOLERANCE and entry.placement != "wall":
            problems.append(Problem(f"{where}.size", f"top at {metres(box.z1)} m is above the walls "
                                                     f"({spec.room.wall_height:g} m)"))
    for a, (k, f) in enumerate(pieces):
        for m, g in pieces[a + 1:]:
            if f.on == g.id or g.on == f.id:
                continue
            if boxes[f.id].overlaps(boxes[g.id]):
                problems.append(Problem(f"furniture[{m}].center", f"{g.id!r} overlaps {f.id!r} (furniture[{k}]): "
                                                                  f"{boxes[g.id].xy()} and {boxes[f.id].xy()}"))
    for k, f in pieces:
        if not CATALOGUE[f.kind].openable:
            continue
        door = _door_box(f, boxes[f.id])
        for m, g in pieces:
            if g.id != f.id and door.overlaps(boxes[g.id]):
                problems.append(Problem(f"furniture[{k}].facing", f"the closed door of {f.id!r} overlaps {g.id!r} "
                                                                  f"(furniture[{m}])"))
        if outside_room(spec, door):
            problems.append(Problem(f"furniture[{k}].facing", f"the door of {f.id!r} faces into a wall"))
    return problems


def _object_half(kind: str) -> tuple[float, float]:
    info = TYPE_INFO[kind]
    if info.shape in ("sphere", "cylinder"):
        return info.size[0] / 2, info.size[0] / 2
    return info.size[0] / 2, info.size[1] / 2


def object_field(spec: SceneSpec, k: int) -> str:
    """The field path that places object ``k``: its ``position``, or its ``at``."""
    return f"objects[{k}].{'position' if spec.objects[k].position is not None else 'at'}"


def _check_objects_in_room(spec: SceneSpec) -> list[Problem]:
    """Objects placed by ``position`` that reach into a wall (the others are checked once compiled)."""
    problems = []
    for k, o in enumerate(spec.objects):
        if o.position is None:
            continue
        x, y = o.position[0], o.position[1]
        hx, hy = _object_half(o.type)
        if outside_room(spec, Box(x - hx, y - hy, 0.0, x + hx, y + hy, 0.0)):
            problems.append(Problem(f"objects[{k}].position",
                                    f"{o.id!r} at ({metres(x)}, {metres(y)}) is inside a wall or outside the room"))
    return problems


def _check_start(spec: SceneSpec) -> list[Problem]:
    x, y = spec.robot.start
    problems = []
    if grid_point(x, y) is None:
        problems.append(Problem("robot.start", f"[{x:g}, {y:g}] is off the {GRID:g} m grid (nearest grid point: "
                                               f"[{snap_to_grid(x):g}, {snap_to_grid(y):g}])"))
    if not point_in_outline(spec.room.outline, x, y):
        problems.append(Problem("robot.start", f"[{x:g}, {y:g}] lies outside the room outline"))
    return problems


def _types_present(spec: SceneSpec) -> set[str]:
    present = {o.type for o in spec.objects}
    for f in spec.furniture:
        if CATALOGUE[f.kind].object_type:
            present.add(CATALOGUE[f.kind].object_type or "")
        if f.kind == "sink":
            present.add("Faucet")
    return present


def _check_task(spec: SceneSpec) -> list[Problem]:
    present = _types_present(spec)
    problems = []
    for k, goal in enumerate(spec.task):
        action = to_action(goal.action)
        needed = CAPABILITY_OF[action].name
        info = TYPE_INFO[goal.object]
        if not info.can(action):
            can = [c.phrase for c in info.abilities()]
            problems.append(Problem(f"task[{k}].action", f"{goal.action} needs a {needed} object, and a {goal.object} "
                                                         f"is not {needed} (a {goal.object} can be "
                                                         f"{' or '.join(can) if can else 'looked at only'})"))
        if goal.object not in present:
            problems.append(Problem(f"task[{k}].object", f"no {goal.object} in the kitchen: add one to [[objects]] or "
                                                         "[[furniture]]"))
    return problems


