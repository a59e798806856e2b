"""Compile a scene spec into URDF files, trimesh meshes and a JSON manifest.

The same spec always gives byte-identical files: numbers are printed at fixed precision and
files are written in a fixed order. A build goes to a temporary directory first and is renamed
into place, so a failed build leaves nothing half-written.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kitchen_sim.authoring.catalogue import CATALOGUE, FACING_YAW, Part, body_parts, door_part, surface_height
from kitchen_sim.authoring.spec import FurnitureSpec, SceneSpec, load_spec
from kitchen_sim.core.errors import SpecError
from kitchen_sim.core.files import ordinary_mode, output_error
from kitchen_sim.core.manifest import MANIFEST, MANIFEST_VERSION
from kitchen_sim.core.mdp import GRID
from kitchen_sim.core.vocabulary import TYPE_INFO

if TYPE_CHECKING:
    import trimesh

OPEN_ANGLE = math.pi / 2
"""How far an openable's door swings when opened, in radians."""
SWING_STEPS = 10
"""Door angles checked for contacts as a door swings, the last being where it stops."""


def swing_angles(start: float, end: float) -> list[float]:
    """Return the angles a door is checked at while it swings from ``start`` to ``end``.

    The world checks them when a door opens or closes, and `scene validate` when it warns of a door
    that cannot swing fully open, so both see the same swing.

    Args:
        start: The angle it swings from, radians.
        end: The angle it swings to, radians.

    Returns:
        `SWING_STEPS` evenly spaced angles after ``start``, ending at ``end``.
    """
    return [start + (end - start) * k / SWING_STEPS for k in range(1, SWING_STEPS + 1)]
OBJECT_MASS = 0.2
FAUCET_SIZE = (0.06, 0.06, 0.25)


def _f(value: float) -> str:
    text = f"{value:.5f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _v(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(_f(v) for v in values)


@dataclass
class BodyPlan:
    """One body to write: its URDF parts and its manifest entry."""

    id: str
    kind: str
    object_type: str | None
    position: tuple[float, float, float]
    yaw: float
    parts: list[Part]
    rgba: tuple[float, float, float, float]
    mass: float = 0.0
    door: tuple[tuple[float, float, float], Part, int] | None = None
    states: dict[str, bool] = field(default_factory=dict)
    surface_z: float | None = None
    receptacle: str | None = None


def _yaw_rotate(x: float, y: float, yaw_deg: float) -> tuple[float, float]:
    c, s = round(math.cos(math.radians(yaw_deg))), round(math.sin(math.radians(yaw_deg)))
    return c * x - s * y, s * x + c * y


def footprint(plan_center: tuple[float, float], size: tuple[float, float, float], facing: str) -> tuple[float, ...]:
    """Return the world-axis footprint (xmin, ymin, xmax, ymax) of a piece.

    Args:
        plan_center: Centre of the footprint (x, y).
        size: Width, depth, height.
        facing: The facing direction.

    Returns:
        The footprint rectangle.
    """
    w, d = size[0], size[1]
    if facing in ("east", "west"):
        w, d = d, w
    x, y = plan_center
    return (x - w / 2, y - d / 2, x + w / 2, y + d / 2)


def _signed_area(outline: tuple[tuple[float, float], ...]) -> float:
    return 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(outline, outline[1:] + outline[:1], strict=True))


def wall_mount(spec: SceneSpec, edge: int, at: float) -> tuple[tuple[float, float], str]:
    """Return the point on an outline edge and the facing pointing into the room.

    Args:
        spec: The scene spec.
        edge: Outline edge index.
        at: Distance in metres from the edge's first corner.

    Returns:
        The (x, y) point on the wall surface and the inward facing.

    Raises:
        ValueError: If the edge index is out of range or ``at`` lies off the edge.
    """
    outline = spec.room.outline
    if not 0 <= edge < len(outline):
        raise ValueError(f"wall {edge} does not exist (the outline has {len(outline)} edges)")
    a, b = outline[edge], outline[(edge + 1) % len(outline)]
    length = math.dist(a, b)
    if not 0 <= at <= length:
        raise ValueError(f"at={at} lies off wall {edge}, which is {length:g} m long")
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    sign = 1.0 if _signed_area(outline) > 0 else -1.0
    nx, ny = -uy * sign, ux * sign
    facing = {(0, 1): "north", (1, 0): "east", (0, -1): "south", (-1, 0): "west"}[(round(nx), round(ny))]
    return (a[0] + ux * at, a[1] + uy * at), facing


def _room_parts(spec: SceneSpec) -> tuple[list[Part], list[Part]]:
    outline = spec.room.outline
    t, h = spec.room.wall_thickness, spec.room.wall_height
    xs = [p[0] for p in outline]
    ys = [p[1] for p in outline]
    floor = [Part("box", ((min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2, -0.05),
                  (max(xs) - min(xs) + 2 * t, max(ys) - min(ys) + 2 * t, 0.1))]
    sign = 1.0 if _signed_area(outline) > 0 else -1.0
    walls = []
    n = len(outline)
    for k in range(n):
        prev, a, b, nxt = outline[k - 1], outline[k], outline[(k + 1) % n], outline[(k + 2) % n]
        length = math.dist(a, b)
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        ox, oy = uy * sign, -ux * sign

        def convex(p: tuple[float, float], q: tuple[float, float], r: tuple[float, float]) -> bool:
            return ((q[0] - p[0]) * (r[1] - q[1]) - (q[1] - p[1]) * (r[0] - q[0])) * sign > 0

        start_ext = t if convex(prev, a, b) else 0.0
        end_ext = t if convex(a, b, nxt) else 0.0
        mid = (length + end_ext - start_ext) / 2
        cx = a[0] + ux * mid + ox * t / 2
        cy = a[1] + uy * mid + oy * t / 2
        along = length + start_ext + end_ext
        size = (abs(ux) * along + abs(ox) * t, abs(uy) * along + abs(oy) * t, h)
        walls.append(Part("box", (cx, cy, h / 2), size))
    return floor, walls


def _top(support: BodyPlan, piece: FurnitureSpec) -> float:
    """Height of the surface on top of a piece: its lid for openable kinds, whose surface_z is inside."""
    if CATALOGUE[piece.kind].openable:
        return support.position[2] + piece.size[2]
    return support.surface_z or 0.0


def _plan_bodies(spec: SceneSpec) -> list[BodyPlan]:
    furniture = {f.id: f for f in spec.furniture}
    plans: dict[str, BodyPlan] = {}

    def place(f: FurnitureSpec, k: int) -> BodyPlan:
        if f.id in plans:
            return plans[f.id]
        entry = CATALOGUE[f.kind]
        facing, center, z = f.facing, f.center, 0.0
        if entry.placement == "wall":
            try:
                center, facing = wall_mount(spec, f.wall or 0, f.at or 0.0)
            except ValueError as exc:
                raise SpecError(str(exc), path=spec.source, field=f"furniture[{k}].wall") from None
            z = f.height if f.height is not None else (entry.default_height or 0.0)
        elif f.on is not None:
            if f.on not in furniture:
                raise SpecError(f"no furniture with id {f.on!r}", path=spec.source, field=f"furniture[{k}].on")
            base = furniture[f.on]
            if base.on is not None:
                raise SpecError(f"{f.on!r} itself stands on something", path=spec.source,
                                field=f"furniture[{k}].on")
            support = place(base, spec.furniture.index(base))
            if support.surface_z is None:
                raise SpecError(f"{f.on!r} has no surface", path=spec.source, field=f"furniture[{k}].on")
            z = _top(support, base)
        info = TYPE_INFO[entry.object_type] if entry.object_type else None
        states = dict(f.states)
        if entry.object_type == "LightSwitch":
            states.setdefault("isToggled", True)
        rgba = info.rgba if info else _STRUCTURE_RGBA.get(f.kind, (0.75, 0.72, 0.68, 1.0))
        plan = BodyPlan(
            f.id, f.kind, entry.object_type, (center[0], center[1], z), FACING_YAW[facing],
            body_parts(f.kind, f.size), rgba,
            door=door_part(f.size, f.hinge) if entry.openable else None, states=states,
            surface_z=z + surface_height(f.kind, f.size) if entry.receptacle or entry.openable else None,
        )
        plans[f.id] = plan
        return plan

    for k, f in enumerate(spec.furniture):
        place(f, k)
        if f.kind == "sink":
            sink = plans[f.id]
            dx, dy = _yaw_rotate(0.0, -f.size[1] / 2 + 0.08, sink.yaw)
            plans[f"{f.id}-faucet"] = BodyPlan(
                f"{f.id}-faucet", "faucet", "Faucet",
                (sink.position[0] + dx, sink.position[1] + dy, sink.surface_z or 0.0), sink.yaw,
                [Part("box", (0, 0, FAUCET_SIZE[2] / 2), FAUCET_SIZE)], TYPE_INFO["Faucet"].rgba,
            )
    ordered = [plans[key] for key in plans]
    for k, obj in enumerate(spec.objects):
        info = TYPE_INFO[obj.type]
        where = f"objects[{k}]"
        receptacle = obj.on or obj.inside
        if obj.position is not None:
            x, y, z = obj.position
        else:
            if receptacle not in furniture:
                raise SpecError(f"no furniture with id {receptacle!r}", path=spec.source,
                                field=f"{where}.{'on' if obj.on else 'in'}")
            support = plans[receptacle]
            kind = CATALOGUE[furniture[receptacle].kind]
            if obj.inside is not None and not kind.openable:
                raise SpecError(f"{receptacle!r} is a {furniture[receptacle].kind}, which nothing goes in",
                                path=spec.source, field=f"{where}.in")
            if obj.on is not None and not kind.receptacle:
                raise SpecError(f"{receptacle!r} is a {furniture[receptacle].kind}, which nothing goes on",
                                path=spec.source, field=f"{where}.on")
            top = _top(support, furniture[receptacle]) if obj.on is not None else (support.surface_z or 0.0)
            # A wall-mounted receptacle's origin is on the wall; its surface centre lies half its depth out.
            dx, dy = _yaw_rotate(0.0, furniture[receptacle].size[1] / 2, support.yaw) if kind.placement == "wall" \
                else (0.0, 0.0)
            x, y, z = support.position[0] + dx + obj.at[0], support.position[1] + dy + obj.at[1], top
        shape = info.shape
        sx, sy, sz = info.size
        if shape == "sphere":
            part = Part("sphere", (0, 0, 0), (sx / 2, sx / 2, sx / 2))
            sz = sx
        elif shape == "cylinder":
            part = Part("cylinder", (0, 0, 0), (sx / 2, sx / 2, sz))
        else:
            part = Part("box", (0, 0, 0), (sx, sy, sz))
        ordered.append(BodyPlan(obj.id, "object", obj.type, (x, y, z + sz / 2 + 0.001), 0.0, [part], info.rgba,
                                mass=OBJECT_MASS, states=dict(obj.states), receptacle=receptacle))
    return ordered


_STRUCTURE_RGBA = {
    "counter": (0.82, 0.78, 0.7, 1.0),
    "island": (0.78, 0.74, 0.66, 1.0),
    "table": (0.55, 0.38, 0.22, 1.0),
    "chair": (0.45, 0.3, 0.18, 1.0),
    "wall_shelf": (0.6, 0.45, 0.3, 1.0),
    "stove": (0.35, 0.35, 0.38, 1.0),
}


def _mesh(parts: list[Part]) -> trimesh.Trimesh:
    # Imported here, not at the top: trimesh pulls in scipy and networkx, which every env would then
    # import (the world reads this module's constants) for a second of start-up and a heap three
    # times the size for the garbage collector to walk.
    import trimesh

    meshes = []
    for part in parts:
        if part.shape == "box":
            mesh = trimesh.creation.box(extents=part.size)
        elif part.shape == "cylinder":
            mesh = trimesh.creation.cylinder(radius=part.size[0], height=part.size[2], sections=24)
        else:
            mesh = trimesh.creation.icosphere(subdivisions=2, radius=part.size[0])
        mesh.apply_translation(part.center)
        meshes.append(mesh)
    return trimesh.util.concatenate(meshes)


def _geometry(part: Part) -> str:
    if part.shape == "box":
        return f'<box size="{_v(part.size)}"/>'
    if part.shape == "cylinder":
        return f'<cylinder radius="{_f(part.size[0])}" length="{_f(part.size[2])}"/>'
    return f'<sphere radius="{_f(part.size[0])}"/>'


def _link(name: str, parts: list[Part], mesh_file: str, rgba: tuple[float, ...], mass: float) -> str:
    lines = [f'  <link name="{name}">']
    inertia = "0.0002" if mass > 0 else "0"
    lines.append(f'    <inertial><mass value="{_f(mass)}"/><inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" '
                 f'iyz="0" izz="{inertia}"/></inertial>')
    lines.append(f'    <visual><geometry><mesh filename="{mesh_file}"/></geometry>'
                 f'<material name="{name}-colour"><color rgba="{_v(rgba)}"/></material></visual>')
    for part in parts:
        lines.append(f'    <collision><origin xyz="{_v(part.center)}"/>'
                     f'<geometry>{_geometry(part)}</geometry></collision>')
    lines.append("  </link>")
    return "\n".join(lines)


def _urdf(plan: BodyPlan, mesh_base: str) -> str:
    lines = ['<?xml version="1.0"?>', f'<robot name="{plan.id}">',
             _link("base", plan.parts, f"meshes/{mesh_base}.obj", plan.rgba, plan.mass)]
    if plan.door is not None:
        hinge, door, axis = plan.door
        lines.append(_link("door", [door], f"meshes/{mesh_base}-door.obj",
                           tuple(min(1.0, c * 0.93) for c in plan.rgba[:3]) + (1.0,), 0.0))
        lines.append(f'  <joint name="door" type="revolute"><parent link="base"/><child link="door"/>'
                     f'<origin xyz="{_v(hinge)}"/><axis xyz="0 0 {axis}"/>'
                     f'<limit lower="0" upper="{_f(OPEN_ANGLE)}" effort="10" velocity="1"/></joint>')
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _export(mesh: trimesh.Trimesh) -> bytes:
    # Imported here to defer trimesh (see `_box_mesh`).
    import trimesh

    return trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False,
                                           include_texture=False).encode()


def compile_files(spec: SceneSpec, spec_bytes: bytes) -> dict[str, bytes]:
    """Compile a spec into the files of a scene directory, in memory.

    Args:
        spec: The parsed spec.
        spec_bytes: The spec file's bytes, hashed into the manifest.

    Returns:
        Relative file path to content.

    Raises:
        SpecError: If a reference (``on``, ``in``, ``wall``) cannot be resolved.
    """
    files: dict[str, bytes] = {}
    floor, walls = _room_parts(spec)
    files["meshes/room.obj"] = _export(_mesh(floor + walls))
    room = BodyPlan("room", "room", None, (0.0, 0.0, 0.0), 0.0, floor + walls, (0.9, 0.88, 0.84, 1.0))
    files["room.urdf"] = _urdf(room, "room").encode()
    bodies: list[dict[str, Any]] = []
    for plan in _plan_bodies(spec):
        files[f"meshes/{plan.id}.obj"] = _export(_mesh(plan.parts))
        if plan.door is not None:
            files[f"meshes/{plan.id}-door.obj"] = _export(_mesh([plan.door[1]]))
        files[f"{plan.id}.urdf"] = _urdf(plan, plan.id).encode()
        info = TYPE_INFO.get(plan.object_type or "")
        bodies.append({
            "id": plan.id,
            "kind": plan.kind,
            "type": plan.object_type,
            "urdf": f"{plan.id}.urdf",
            "position": [round(v, 6) for v in plan.position],
            "yaw": plan.yaw,
            "pickupable": bool(info and info.pickupable),
            "openable": plan.door is not None,
            "toggleable": bool(info and info.toggleable),
            "states": dict(sorted(plan.states.items())),
            "receptacle": plan.receptacle,
        })
    x0, y0 = spec.robot.start
    manifest = {
        "format": MANIFEST_VERSION,
        "name": spec.name,
        "description": spec.description,
        "spec_sha256": hashlib.sha256(spec_bytes).hexdigest(),
        "grid": GRID,
        "outline": [list(p) for p in spec.room.outline],
        "wall_height": spec.room.wall_height,
        "robot": {"start": [x0, y0], "heading": spec.robot.heading},
        "task": [{"action": g.action, "object": g.object} for g in spec.task],
        "bodies": bodies,
    }
    files[MANIFEST] = (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()
    return dict(sorted(files.items()))


def write_atomically(files: dict[str, bytes], out_dir: str | Path, overwrite: bool = True) -> Path:
    """Write a file set as a directory that appears whole or not at all.

    Args:
        files: Relative path to content.
        out_dir: The directory to create or replace.
        overwrite: Whether an existing directory may be replaced.

    Returns:
        The output directory.

    Raises:
        FileExistsError: If the directory exists and ``overwrite`` is false.
    """
    out = Path(out_dir)
    if out.exists() and not overwrite:
        raise FileExistsError(f"{out} exists (pass overwrite to replace it)")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    except OSError as exc:
        raise output_error(out, exc) from None
    try:
        ordinary_mode(tmp)
        for rel, data in files.items():
            target = tmp / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        if out.exists():
            old = out.with_name(f".{out.name}.old.{os.getpid()}")
            os.replace(out, old)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise output_error(out, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def build(spec_path: str | Path, out_dir: str | Path, overwrite: bool = True) -> Path:
    """Compile a spec file into a scene directory.

    Args:
        spec_path: The ``.toml`` or ``.json`` spec.
        out_dir: The scene directory to write.
        overwrite: Whether an existing directory may be replaced.

    Returns:
        The scene directory.

    Raises:
        SpecError: If the spec is malformed.
    """
    spec = load_spec(spec_path)
    return write_atomically(compile_files(spec, Path(spec_path).read_bytes()), out_dir, overwrite)


def grid_point(x: float, y: float) -> tuple[int, int] | None:
    """Return the grid cell of a point, or None if it is off the 0.25 m grid.

    Args:
        x: Metres.
        y: Metres.

    Returns:
        The (i, j) cell, or None.
    """
    i, j = x / GRID, y / GRID
    if abs(i - round(i)) > 1e-6 or abs(j - round(j)) > 1e-6:
        return None
    return round(i), round(j)


