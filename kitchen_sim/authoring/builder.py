"""Scripted authoring: build a scene spec in Python, and write it as the TOML a person would write.

A `Kitchen` collects the same tables a hand-written spec holds, so ``Kitchen(...).to_toml()`` read
back with `kitchen_sim.authoring.spec.load_spec` gives the spec that the builder describes::

    from kitchen_sim.authoring.builder import Kitchen

    kitchen = (
        Kitchen("my-kitchen", "Pick up the apple.")
        .room([(0, 0), (4, 0), (4, 3.5), (0, 3.5)])
        .counter(center=(1.0, 3.2), size=(2.0, 0.6, 0.9), facing="south", id="counter")
        .object("Apple", on="counter", at=(0.3, 0.0))
        .robot(start=(2.0, 1.5), heading=90)
        .task("PickupObject", "Apple")
    )
    kitchen.save("my-kitchen.toml")

Only the fields given are written, so defaults stay defaults (see ``docs/scene-spec.md``). Nothing
is checked until `spec`, `save` or `build`, so a script can assemble a kitchen in any
order.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from kitchen_sim.authoring.compiler import compile_files, write_atomically
from kitchen_sim.authoring.spec import SPEC_VERSION, SceneSpec, spec_from_dict
from kitchen_sim.core.files import write_text_atomically

Point = tuple[float, float]


class Kitchen:
    """A scene spec under construction; every method but the exporters returns the kitchen, for chaining.

    Args:
        name: The kitchen's name.
        description: One line saying what the task is.
    """

    def __init__(self, name: str, description: str = "") -> None:
        self.name = name
        self.description = description
        self._room: dict[str, Any] | None = None
        self._robot: dict[str, Any] | None = None
        self._task: list[dict[str, Any]] = []
        self._furniture: list[dict[str, Any]] = []
        self._objects: list[dict[str, Any]] = []
        self._comments: dict[tuple[str, int], str] = {}

    # -- the room, the robot and the task ------------------------------------------------------

    def room(self, outline: Iterable[Sequence[float]], *, wall_height: float | None = None,
             wall_thickness: float | None = None) -> Kitchen:
        """Set the room outline.

        Args:
            outline: Corner points (x, y) in metres, in order around the room; edges must be axis-aligned.
                Edge k runs from corner k to corner k + 1; wall-mounted pieces name their edge by k.
            wall_height: Wall height in metres (default 2.5).
            wall_thickness: Wall thickness in metres, built outside the outline (default 0.1).

        Returns:
            The kitchen.
        """
        room: dict[str, Any] = {"outline": [list(p) for p in outline]}
        _put(room, "wall_height", wall_height)
        _put(room, "wall_thickness", wall_thickness)
        self._room = room
        return self

    def robot(self, start: Sequence[float], heading: int | None = None) -> Kitchen:
        """Set the robot's start pose.

        Args:
            start: Start (x, y) in metres, on the 0.25 m grid.
            heading: Degrees, a multiple of 90: 0 faces +x (east), 90 faces +y (north). Default 0.

        Returns:
            The kitchen.
        """
        robot: dict[str, Any] = {"start": list(start)}
        _put(robot, "heading", heading)
        self._robot = robot
        return self

    def task(self, action: str, object_type: str) -> Kitchen:
        """Append a sub-goal to the task.

        Args:
            action: An interaction action name, such as ``OpenObject``.
            object_type: The object type it acts on, such as ``Fridge``.

        Returns:
            The kitchen.
        """
        self._task.append({"action": action, "object": object_type})
        return self

    # -- furniture -----------------------------------------------------------------------------

    def furniture(self, kind: str, *, id: str | None = None, center: Sequence[float] | None = None,
                  size: Sequence[float] | None = None, facing: str | None = None, hinge: str | None = None,
                  on: str | None = None, wall: int | None = None, at: float | None = None,
                  height: float | None = None, states: Mapping[str, bool] | None = None,
                  comment: str | None = None) -> Kitchen:
        """Add a piece of furniture of any catalogue kind.

        Args:
            kind: Catalogue kind, such as ``counter``.
            id: Unique id; ``<kind>-<n>`` (the n-th of its kind) if None.
            center: Footprint centre (x, y) in metres (floor and surface kinds).
            size: Width, depth, height in metres, before rotation by ``facing``; the catalogue default if None.
            facing: ``north``, ``east``, ``south`` or ``west``: the side its front faces (default north).
            hinge: ``left`` or ``right`` seen from the front (openable kinds; default right).
            on: Id of the furniture an appliance stands on.
            wall: Outline edge index (wall-mounted kinds).
            at: Metres along the wall edge from its first corner (wall-mounted kinds).
            height: Mounting height of the centre in metres (wall-mounted kinds).
            states: Initial property values, such as ``{"isToggled": False}``.
            comment: A comment line written above the table in the TOML.

        Returns:
            The kitchen.
        """
        if id is None:
            n = 1 + sum(f["kind"] == kind for f in self._furniture)
            id = f"{kind.replace('_', '-')}-{n}"
        table: dict[str, Any] = {"id": id, "kind": kind}
        for key, value in (("center", center), ("size", size), ("facing", facing), ("hinge", hinge), ("on", on),
                           ("wall", wall), ("at", at), ("height", height)):
            _put(table, key, list(value) if isinstance(value, tuple | list) else value)
        if states:
            table["states"] = dict(states)
        if comment:
            self._comments[("furniture", len(self._furniture))] = comment
        self._furniture.append(table)
        return self

    def counter(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a counter (a receptacle); see `furniture` for the fields."""
        return self.furniture("counter", center=center, **fields)

    def island(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a kitchen island (a receptacle); see `furniture`."""
        return self.furniture("island", center=center, **fields)

    def table(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a table (a receptacle on legs); see `furniture`."""
        return self.furniture("table", center=center, **fields)

    def chair(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a chair; see `furniture`."""
        return self.furniture("chair", center=center, **fields)

    def cabinet(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a floor cabinet (a Cabinet: openable, holds objects ``in`` and ``on`` it); see `furniture`."""
        return self.furniture("cabinet", center=center, **fields)

    def fridge(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a fridge (a Fridge: openable, with a shelf for objects ``in`` it); see `furniture`."""
        return self.furniture("fridge", center=center, **fields)

    def stove(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a stove (a receptacle); see `furniture`."""
        return self.furniture("stove", center=center, **fields)

    def sink(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a sink (a Sink, with a toggleable Faucet added at its back); see `furniture`."""
        return self.furniture("sink", center=center, **fields)

    def garbage_can(self, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a garbage can (a GarbageCan); see `furniture`."""
        return self.furniture("garbage_can", center=center, **fields)

    def coffee_machine(self, on: str, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a coffee machine (a toggleable CoffeeMachine) standing on another piece; see `furniture`."""
        return self.furniture("coffee_machine", on=on, center=center, **fields)

    def toaster(self, on: str, center: Sequence[float], **fields: Any) -> Kitchen:
        """Add a toaster (a toggleable Toaster) standing on another piece; see `furniture`."""
        return self.furniture("toaster", on=on, center=center, **fields)

    def wall_shelf(self, wall: int, at: float, **fields: Any) -> Kitchen:
        """Add a shelf on outline edge ``wall``, ``at`` metres from its first corner; see `furniture`."""
        return self.furniture("wall_shelf", wall=wall, at=at, **fields)

    def light_switch(self, wall: int, at: float, **fields: Any) -> Kitchen:
        """Add a light switch (a toggleable LightSwitch, on by default) on outline edge ``wall``; see `furniture`."""
        return self.furniture("light_switch", wall=wall, at=at, **fields)

    # -- small objects -------------------------------------------------------------------------

    def object(self, type: str, *, id: str | None = None, on: str | None = None,
               inside: str | None = None, at: Sequence[float] | None = None,
               position: Sequence[float] | None = None, states: Mapping[str, bool] | None = None,
               comment: str | None = None) -> Kitchen:
        """Add a small object, on or in a receptacle or at an absolute position (give exactly one).

        Args:
            type: Seed object type, such as ``Apple``.
            id: Unique id; the type in kebab case plus a number (``apple-1``) if None.
            on: Id of the receptacle it rests on.
            inside: Id of the fridge or cabinet it rests in (``in`` in the file).
            at: Offset (dx, dy) in metres from the receptacle's centre (default (0, 0)).
            position: Absolute (x, y, z) of its bottom centre in metres.
            states: Initial property values.
            comment: A comment line written above the table in the TOML.

        Returns:
            The kitchen.
        """
        if id is None:
            stem = re.sub(r"(?<!^)(?=[A-Z])", "-", type).lower()
            id = f"{stem}-{1 + sum(o['type'] == type for o in self._objects)}"
        table: dict[str, Any] = {"id": id, "type": type}
        _put(table, "on", on)
        _put(table, "in", inside)
        _put(table, "at", list(at) if at is not None else None)
        _put(table, "position", list(position) if position is not None else None)
        if states:
            table["states"] = dict(states)
        if comment:
            self._comments[("objects", len(self._objects))] = comment
        self._objects.append(table)
        return self

    # -- export --------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """Return the spec as the data a TOML or JSON file would parse to.

        Returns:
            A fresh dict; changing it does not change the kitchen.
        """
        data: dict[str, Any] = {"version": SPEC_VERSION, "name": self.name}
        if self.description:
            data["description"] = self.description
        if self._room is not None:
            data["room"] = self._room
        if self._robot is not None:
            data["robot"] = self._robot
        data["task"] = self._task
        if self._furniture:
            data["furniture"] = self._furniture
        if self._objects:
            data["objects"] = self._objects
        return json.loads(json.dumps(data))

    def spec(self, source: str | None = None) -> SceneSpec:
        """Parse the kitchen into a `SceneSpec`, as `load_spec` would parse its TOML.

        Args:
            source: A file name for error messages.

        Returns:
            The spec.

        Raises:
            SpecError: Listing every structural problem in ``problems``.
        """
        return spec_from_dict(self.to_dict(), source=source)

    def to_toml(self, header: str | None = None) -> str:
        """Return the spec as commented TOML.

        Args:
            header: Comment text for the top of the file; a line naming the kitchen if None.

        Returns:
            The TOML text.
        """
        return to_toml(self.to_dict(), header=header if header is not None else f"{self.name}: written by "
                       "kitchen_sim.authoring.builder", comments=self._comments)

    def save(self, path: str | Path, *, header: str | None = None, overwrite: bool = True) -> Path:
        """Check the spec's structure, then write it as TOML (``.toml``) or JSON (``.json``), atomically.

        Args:
            path: The file to write.
            header: Comment text for the top of a TOML file.
            overwrite: Whether an existing file may be replaced.

        Returns:
            The path written.

        Raises:
            SpecError: If the spec is malformed (nothing is written).
            FileExistsError: If the file exists and ``overwrite`` is false.
        """
        path = Path(path)
        self.spec(source=str(path))
        if path.suffix == ".json":
            text = json.dumps(self.to_dict(), indent=2) + "\n"
        else:
            text = self.to_toml(header)
        return write_text_atomically(path, text, overwrite=overwrite)

    def build(self, out_dir: str | Path, *, overwrite: bool = True) -> Path:
        """Compile the kitchen into a scene directory (URDFs, meshes, ``scene.json``), atomically.

        The manifest hashes the TOML that `to_toml` writes, so the build matches ``scene build`` on
        the saved file.

        Args:
            out_dir: The scene directory.
            overwrite: Whether an existing directory may be replaced.

        Returns:
            The scene directory.

        Raises:
            SpecError: If the spec is malformed.
        """
        return write_atomically(compile_files(self.spec(), self.to_toml().encode()), out_dir, overwrite)

    @classmethod
    def from_spec(cls, spec: SceneSpec) -> Kitchen:
        """Make a builder holding a parsed spec, every field written out, to derive variations from.

        Args:
            spec: A parsed spec.

        Returns:
            The kitchen.
        """
        kitchen = cls(spec.name, spec.description)
        kitchen.room(spec.room.outline, wall_height=spec.room.wall_height, wall_thickness=spec.room.wall_thickness)
        kitchen.robot(spec.robot.start, spec.robot.heading)
        for goal in spec.task:
            kitchen.task(goal.action, goal.object)
        for f in spec.furniture:
            wall_kind = f.wall is not None
            kitchen.furniture(f.kind, id=f.id, center=None if wall_kind else f.center, size=f.size,
                              facing=None if wall_kind else f.facing, hinge=f.hinge, on=f.on, wall=f.wall, at=f.at,
                              height=f.height, states=f.states)
        for o in spec.objects:
            kitchen.object(o.type, id=o.id, on=o.on, inside=o.inside, at=None if o.position else o.at,
                           position=o.position, states=o.states)
        return kitchen


def _put(table: dict[str, Any], key: str, value: Any) -> None:
    if value is not None:
        table[key] = value


# -- the TOML writer -----------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_ORDER = ("version", "name", "description", "room", "robot", "task", "furniture", "objects")


def _string(text: str) -> str:
    """A TOML basic string: backslash, quote and control characters escaped, the rest kept as is."""
    out = []
    for ch in text:
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _string(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"TOML specs hold finite numbers only, got {value!r}")
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(str(k))} = {_value(v)}" for k, v in value.items()) + "}"
    raise ValueError(f"cannot write {type(value).__name__} {value!r} to TOML")


def _comment(text: str) -> list[str]:
    return [f"# {line}".rstrip() for line in text.splitlines()]


def to_toml(data: Mapping[str, Any], *, header: str | None = None,
            comments: Mapping[tuple[str, int], str] | None = None) -> str:
    """Write spec data as TOML in the layout of a hand-written spec: top-level keys, tables, arrays of tables.

    Args:
        data: Spec data, as `Kitchen.to_dict` returns or `tomllib` parses.
        header: Comment text for the top of the file.
        comments: Comment text to write above ``[[furniture]]``/``[[objects]]`` tables, keyed by
            (array name, index).

    Returns:
        The TOML text; `tomllib.loads` on it gives back ``data``.

    Raises:
        ValueError: For a value TOML cannot hold (such as NaN or None).
    """
    comments = comments or {}
    lines = _comment(header) if header else []
    keys = sorted(data, key=lambda k: (_ORDER.index(k) if k in _ORDER else len(_ORDER), k))
    scalars = [k for k in keys if not isinstance(data[k], Mapping) and not _is_table_array(data[k])]
    for key in scalars:
        lines.append(f"{_key(key)} = {_value(data[key])}")
    for key in keys:
        if key in scalars:
            continue
        value = data[key]
        if isinstance(value, Mapping):
            lines += ["", f"[{_key(key)}]"]
            lines += [f"{_key(str(k))} = {_value(v)}" for k, v in value.items()]
            continue
        for index, table in enumerate(value):
            lines.append("")
            if (key, index) in comments:
                lines += _comment(comments[(key, index)])
            lines.append(f"[[{_key(key)}]]")
            lines += [f"{_key(str(k))} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


# -- the template for ``kitchen-sim scene new`` ---------------------------------------------------

NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

TEMPLATE = """\
# {name}: a kitchen spec for kitchen_sim. Every field is documented, with its default and unit,
# in docs/scene-spec.md. Lengths are metres, angles degrees; x runs east, y north, z up.
#   kitchen-sim scene validate {name}.toml        report every problem, with its field path
#   kitchen-sim scene show {name}.toml --out {name}.png
#   kitchen-sim plan {name}.toml                  the optimal action sequence
version = 1
name = "{name}"
description = "Pick up the apple on the counter."

# The room: corners [x, y] in order around the floor, every edge axis-aligned. Edge k runs from
# corner k to corner k + 1 (edge 0 here is the south wall, 1 east, 2 north, 3 west). Walls are
# wall_thickness thick, outside the outline, and wall_height high.
[room]
outline = [[0, 0], [4.5, 0], [4.5, 4.0], [0, 4.0]]
wall_height = 2.5
wall_thickness = 0.1

# The robot starts on the 0.25 m grid; heading 0 faces +x (east), 90 faces +y (north).
[robot]
start = [2.5, 1.5]
heading = 90

# The task: sub-goals in order, each an interaction action on an object type.
# Add more [[task]] tables for more sub-goals, such as OpenObject on a Fridge, then PickupObject on
# an Apple inside it. Actions: PickupObject, DropHandObject, OpenObject, CloseObject,
# ToggleObjectOn, ToggleObjectOff.
[[task]]
action = "PickupObject"
object = "Apple"

# Furniture: kind, a unique id, the centre of its footprint, its size [width, depth, height]
# before rotation, and facing, the side its front (and door) faces.
[[furniture]]
id = "counter-1"
kind = "counter"
center = [1.2, 3.7]
size = [2.4, 0.6, 0.9]
facing = "south"

# Appliances stand on another piece: "on" names it, and center must lie on its top.
[[furniture]]
id = "coffee-machine"
kind = "coffee_machine"
on = "counter-1"
center = [0.4, 3.7]
facing = "south"

# Openable kinds (fridge, cabinet) swing a door on the hinge side, seen from the front.
[[furniture]]
id = "fridge"
kind = "fridge"
center = [3.9, 3.6]
size = [0.8, 0.7, 1.8]
facing = "south"
hinge = "left"

# Wall-mounted kinds sit on outline edge "wall", "at" metres from its first corner, centred at
# "height" metres. A light switch starts on (isToggled = true).
[[furniture]]
id = "light-switch"
kind = "light_switch"
wall = 3
at = 2.0
height = 1.2

[[furniture]]
id = "table"
kind = "table"
center = [1.25, 1.0]

# Small objects of the seed types rest "on" a receptacle, "in" a fridge or cabinet, or at an
# absolute "position" [x, y, z] of their bottom centre. "at" offsets them from the receptacle's centre.
[[objects]]
id = "apple"
type = "Apple"
on = "counter-1"
at = [0.6, 0.05]

[[objects]]
id = "egg"
type = "Egg"
in = "fridge"

[[objects]]
id = "bowl"
type = "Bowl"
position = [1.45, 1.0, 0.75]
"""


def template(name: str) -> str:
    """Return the commented template spec that ``kitchen-sim scene new NAME`` writes.

    Args:
        name: The kitchen name: letters, digits, ``-``, ``_`` and ``.``, starting with a letter or digit.

    Returns:
        The TOML text, a kitchen that validates and that the planner solves.

    Raises:
        ValueError: If the name has other characters.
    """
    if not NAME_PATTERN.match(name):
        raise ValueError(f"kitchen name {name!r}: use letters, digits, '-', '_' and '.', starting with a letter or "
                         "digit")
    return TEMPLATE.format(name=name)
