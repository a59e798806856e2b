"""The checks of a spec that need its compiled scene loaded into PyBullet.

Objects sunk into or floating above the surface below them, objects overlapping each other, a start
pose in collision, doors whose swing is blocked, and free floor that the robot cannot reach from its
start (a warning).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from kitchen_sim.authoring.catalogue import CATALOGUE
from kitchen_sim.authoring.compiler import OPEN_ANGLE, swing_angles
from kitchen_sim.authoring.spec import Problem, SceneSpec
from kitchen_sim.authoring.static_checks import TOLERANCE, Box, metres, object_field, outside_room
from kitchen_sim.core.cells import cells_inside, connected_parts
from kitchen_sim.core.mdp import GRID
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.world import PARK, KitchenWorld

SINK_TOLERANCE = 0.002
"""Metres an object may penetrate another body before it counts as sunk into it."""
FLOAT_TOLERANCE = 0.005
"""Metres of air under an object before it counts as floating (the compiler leaves 1 mm)."""


def physics_checks(spec: SceneSpec, scene: Path, earlier: Iterable[Problem]) -> list[Problem]:
    """Load the compiled scene and check what needs physics.

    Args:
        spec: The parsed spec.
        scene: Its compiled scene directory.
        earlier: The problems already found; a field reported there is not reported again.

    Returns:
        The problems found.
    """
    earlier_list = list(earlier)
    reported = {p.field for p in earlier_list}
    world = KitchenWorld(scene)
    try:
        c = world.client
        label: dict[int, str] = {world.room: "a wall or the floor", world.robot: "the robot"}
        for f in spec.furniture:
            label[world.uid_of(f.id)] = repr(f.id)
            if f.kind == "sink":
                label[world.uid_of(f"{f.id}-faucet")] = f"the faucet of {f.id!r}"
        object_uid = {o.id: world.uid_of(o.id) for o in spec.objects}
        for o in spec.objects:
            label[object_uid[o.id]] = repr(o.id)
        problems: list[Problem] = []
        problems += _check_placed_objects_in_room(spec, c, object_uid, reported)
        reported |= {p.field for p in problems}
        problems += _check_object_contacts(spec, world, label, object_uid, reported)
        reported |= {p.field for p in problems}
        problems += _check_object_support(spec, c, label, object_uid, reported, PARK)
        problems += _check_start_collision(world, label)
        problems += _check_doors(spec, world, label)
        problems += _check_floor_split(spec, world, [*earlier_list, *problems])
        return problems
    finally:
        world.close()


def _unreported_objects(spec: SceneSpec, reported: set[str]) -> Iterator[tuple[int, Any, str]]:
    """Yield ``(index, object, field path)`` for each object with no problem reported yet."""
    for k, o in enumerate(spec.objects):
        field = object_field(spec, k)
        if field not in reported:
            yield k, o, field


def _check_placed_objects_in_room(spec: SceneSpec, c: int, object_uid: Mapping[str, int],
                                  reported: set[str]) -> list[Problem]:
    """Objects placed ``on``/``in`` a receptacle that the compiler put (partly) inside a wall."""
    problems = []
    for _, o, field in _unreported_objects(spec, reported):
        if o.position is not None:
            continue
        lo, hi = pybullet.getAABB(object_uid[o.id], -1, physicsClientId=c)
        if outside_room(spec, Box(lo[0], lo[1], lo[2], hi[0], hi[1], hi[2])):
            x, y = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
            problems.append(Problem(field, f"{o.id!r} at ({metres(x)}, {metres(y)}) on {o.on or o.inside!r} is "
                                           "inside a wall or outside the room"))
    return problems


def _penetration(c: int, a: int, b: int) -> float:
    points = pybullet.getClosestPoints(a, b, 0.0, physicsClientId=c)
    return min((p[8] for p in points), default=math.inf)


def _check_object_contacts(spec: SceneSpec, world: Any, label: Mapping[int, str], object_uid: Mapping[str, int],
                           reported: set[str]) -> list[Problem]:
    c = world.client
    problems = []
    for k, o, field in _unreported_objects(spec, reported):
        uid = object_uid[o.id]
        lo, hi = pybullet.getAABB(uid, -1, physicsClientId=c)
        near = sorted({b for b, _ in pybullet.getOverlappingObjects(lo, hi, physicsClientId=c) or ()} - {uid})
        for other in near:
            if other == world.robot:
                continue
            depth = _penetration(c, uid, other)
            if depth >= -SINK_TOLERANCE:
                continue
            if other in object_uid.values():
                m = next(j for j, p in enumerate(spec.objects) if object_uid[p.id] == other)
                if m > k:
                    continue
                problems.append(Problem(field, f"{o.id!r} overlaps {spec.objects[m].id!r} (objects[{m}]) by "
                                               f"{metres(-depth)} m"))
            else:
                where = "the floor" if other == world.room else label[other]
                problems.append(Problem(field, f"{o.id!r} is sunk {metres(-depth)} m into {where}"))
    return problems


def _check_object_support(spec: SceneSpec, c: int, label: Mapping[int, str], object_uid: Mapping[str, int],
                          reported: set[str], park: tuple[float, float, float]) -> list[Problem]:
    """Cast a ray down from each object's base, with the object moved out of the way, to find its surface."""
    problems = []
    for _, o, field in _unreported_objects(spec, reported):
        uid = object_uid[o.id]
        pos, quat = pybullet.getBasePositionAndOrientation(uid, physicsClientId=c)
        lo, _ = pybullet.getAABB(uid, -1, physicsClientId=c)
        pybullet.resetBasePositionAndOrientation(uid, park, quat, physicsClientId=c)
        hit = pybullet.rayTestBatch([[pos[0], pos[1], lo[2] + SINK_TOLERANCE]], [[pos[0], pos[1], -1.0]],
                                    physicsClientId=c)[0]
        pybullet.resetBasePositionAndOrientation(uid, pos, quat, physicsClientId=c)
        if hit[0] < 0:
            problems.append(Problem(field, f"{o.id!r} has nothing below it"))
            continue
        gap = lo[2] - hit[3][2]
        if gap > FLOAT_TOLERANCE:
            below = "the floor" if hit[3][2] <= TOLERANCE else label.get(hit[0], "something")
            problems.append(Problem(field, f"{o.id!r} floats {gap:.2f} m above {below} (its base is at "
                                           f"z = {lo[2]:.2f} m, the surface at z = {hit[3][2]:.2f} m)"))
    return problems


def _check_start_collision(world: Any, label: Mapping[int, str]) -> list[Problem]:
    c = world.client
    world.sync_robot()
    hits = []
    for uid in sorted(label):
        if uid != world.robot and pybullet.getClosestPoints(world.robot, uid, 0.0, physicsClientId=c):
            hits.append(label[uid])
    if not hits:
        return []
    x, y = world.cell_xy(world.start_pose.cell)
    return [Problem("robot.start", f"the robot (radius 0.2 m) at [{x:g}, {y:g}] collides with {', '.join(hits)}")]


def _check_doors(spec: SceneSpec, world: Any, label: Mapping[int, str]) -> list[Problem]:
    """Warn about doors that cannot swing fully open, whatever the robot does."""
    c = world.client
    problems = []
    for k, f in enumerate(spec.furniture):
        if not CATALOGUE[f.kind].openable:
            continue
        obj = world.objects[f.id]
        start = pybullet.getJointState(obj.uid, obj.door_joint, physicsClientId=c)[0]
        blocked: set[str] = set()
        for angle in swing_angles(0.0, OPEN_ANGLE):
            pybullet.resetJointState(obj.uid, obj.door_joint, angle, physicsClientId=c)
            lo, hi = pybullet.getAABB(obj.uid, obj.door_joint, physicsClientId=c)
            for other, _ in pybullet.getOverlappingObjects(lo, hi, physicsClientId=c) or ():
                if other in (obj.uid, world.robot) or other not in label:
                    continue
                points = pybullet.getClosestPoints(obj.uid, other, 0.0, linkIndexA=obj.door_joint, physicsClientId=c)
                if any(p[8] < -SINK_TOLERANCE for p in points):
                    blocked.add("a wall" if other == world.room else label[other])
        pybullet.resetJointState(obj.uid, obj.door_joint, start, physicsClientId=c)
        if blocked:
            other_side = "left" if f.hinge == "right" else "right"
            problems.append(Problem(f"furniture[{k}].hinge", f"the door of {f.id!r} cannot swing fully open: it hits "
                                                             f"{', '.join(sorted(blocked))} (try hinge = "
                                                             f"{other_side!r} or move it)", "warning"))
    return problems


def _check_floor_split(spec: SceneSpec, world: Any, earlier: list[Problem]) -> list[Problem]:
    # A start outside the room would flood-fill the unbounded outside, so it is not attempted.
    if any(p.field == "robot.start" for p in earlier):
        return []
    free = {cell for cell in cells_inside(spec.room.outline) if not world.collides_static(cell)}
    stranded = free - world.flood_fill(world.collides_static)
    problems = []
    for part in connected_parts(stranded):
        cx = sum(i for i, _ in part) / len(part) * GRID
        cy = sum(j for _, j in part) / len(part) * GRID
        problems.append(Problem("room", f"the floor is split: {len(part)} free cell{'s' if len(part) > 1 else ''} "
                                        f"around ({metres(cx)}, {metres(cy)}) cannot be reached from robot.start",
                                "warning"))
    return problems
