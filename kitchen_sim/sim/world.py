"""KitchenWorld: a kitchen loaded into its own headless PyBullet client, answering physics questions.

Every answer comes from PyBullet geometry queries against the kitchen's URDFs: closest-point queries
for collisions and door swings, `rayTestBatch` for visibility (`kitchen_sim.sim.sightlines`), joint
states for doors, and a short fixed-step simulation for dropped objects (`kitchen_sim.sim.settling`).
This world asks PyBullet every question it is asked; `kitchen_sim.sim.cached_world.CachedWorld`
answers repeated ones from caches.

Each world state has a *signature*, an int standing for the doors' angles, the movable bodies' poses,
the held object, the switches and the `KitchenWorld.epoch`: equal signatures mean equal states, and
`KitchenWorld.restore` returns to any state seen before by its signature.
"""

from __future__ import annotations

import math
import operator
import os
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kitchen_sim.authoring.compiler import OPEN_ANGLE, grid_point, swing_angles
from kitchen_sim.core.actions import Actions
from kitchen_sim.core.errors import SceneError
from kitchen_sim.core.manifest import MANIFEST, read_manifest
from kitchen_sim.core.mdp import GRID, Pose
from kitchen_sim.core.outline import point_in_outline
from kitchen_sim.core.regions import Box, box_around, overlapping
from kitchen_sim.core.visibility import HEADING_VECTORS, Camera, Percept, Sighting, sample_points
from kitchen_sim.core.vocabulary import CAPABILITY_OF, DYNAMIC_PROPERTIES, PROPERTIES, TYPE_INFO, Capable
from kitchen_sim.scenes import resolve_scene
from kitchen_sim.sim.bodies import DOOR_LINK, RAY_MASK, ROBOT_HOVER, load_scene
from kitchen_sim.sim.bullet import connect, pybullet
from kitchen_sim.sim.cache import CacheSet
from kitchen_sim.sim.settling import PARK, BodyPose, SettlingClient, settle
from kitchen_sim.sim.sightlines import SightLines, Target, TargetSet, cast_rays, sight_lines
from kitchen_sim.sim.snapshots import ROUND, parse_snapshot

ROBOT_RADIUS = 0.2
DROP_AHEAD = 0.45
"""Metres in front of the robot's centre where a dropped object is released."""
DROP_REGION = 0.5
"""Half-side in metres of the column around a release point that a drop can touch while it settles."""
QUERY_KINDS = ("percept", "collision", "drop")
"""The kinds of PyBullet query that `KitchenWorld.queries` counts."""


@dataclass(frozen=True)
class Outcome:
    """The result of a world action.

    Attributes:
        ok: Whether the action succeeded.
        reason: Why it failed, or "" on success.
        target: The id of the object acted on, if any.
    """

    ok: bool
    reason: str = ""
    target: str | None = None


ORDER = operator.attrgetter("order")
"""Sorts sight lines and targets into id order."""

# The robot's orientation at each heading, as PyBullet computes it (every collision query places the robot twice).
_HEADING_QUATERNIONS = tuple(pybullet.getQuaternionFromEuler((0.0, 0.0, h * math.pi / 2)) for h in range(4))
# Moves and turns are most steps; outcomes are immutable, so these two are shared.
_DONE = Outcome(True)
_BLOCKED = Outcome(False, "collision")
_PARKED = (0.0, 0.0, 0.0, 1.0)

Release = tuple[str, BodyPose | None]
"""What releasing the held object gives: ``(why not, None)``, or ``("", where it settled)``."""


@dataclass
class WorldObject(Capable):
    """An object of the seed vocabulary in the world: a piece of furniture, an appliance or a small item.

    Attributes:
        id: Unique id from the spec.
        type: Seed object type.
        uid: PyBullet body id.
        pickupable: Whether it can be picked up.
        openable: Whether it has a door joint.
        toggleable: Whether it can be switched on and off.
        states: Current value of every property.
        door_joint: The door's joint index, for openable objects.
        samples: Current world sample points (9, 3) for visibility.
        center: Current centre of its bounding box.
    """

    id: str
    type: str
    uid: int
    pickupable: bool
    openable: bool
    toggleable: bool
    states: dict[str, bool]
    door_joint: int = -1
    samples: np.ndarray = field(default_factory=lambda: np.zeros((9, 3)))
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))


class KitchenWorld:
    """A kitchen in a headless PyBullet client, asking PyBullet every question it is asked.

    Args:
        kitchen: A bundled kitchen name, a spec path, or a compiled scene directory.
        fov: Field of view in degrees.
        visibility_distance: Metres within which objects can be seen.
        reach_distance: Metres within which visible objects can be acted on.

    Attributes:
        queries: How many times PyBullet has been asked, by kind (`QUERY_KINDS`).
        signature: The world-state signature (see the module docstring). A plain attribute, since
            every env step reads it; only the world sets it.
        epoch: How many times `invalidate_caches` was called; part of every signature made since.
        caches: The caches layered over this world's answers (a `CachedWorld`'s, an env's
            transitions), all cleared by `invalidate_caches`; empty here.
    """

    def __init__(self, kitchen: str | os.PathLike[str], *, fov: float = 90.0, visibility_distance: float = 2.0,
                 reach_distance: float = 1.5) -> None:
        if not 0 < fov < 180:
            raise ValueError(f"fov must lie in (0, 180) degrees, got {fov}")
        if visibility_distance <= 0 or reach_distance <= 0:
            raise ValueError("visibility_distance and reach_distance must be positive")
        self.scene_dir = resolve_scene(kitchen)
        self.manifest = read_manifest(self.scene_dir)
        self.name: str = self.manifest["name"]
        self.camera = Camera(fov, visibility_distance)
        self.reach_distance = reach_distance
        self.queries: Counter[str] = Counter()
        self.epoch = 0
        self.caches = CacheSet()
        self._make_caches()
        self._client = connect()
        # Drops settle in clients of their own (`kitchen_sim.sim.settling`), one without the openable
        # bodies and one with them, by whether an openable body can be reached; each is made at its
        # first drop. Keyed by that choice; None marks one that cannot be used (the scene files are
        # gone, or bodies were moved through PyBullet: `invalidate_caches`).
        self._settlers: dict[bool, SettlingClient | None] = {}
        # Signatures, and what each stands for, for as long as the world lives: `restore` can return
        # to any state seen.
        self._interned: dict[tuple[Any, ...], int] = {}
        self._records: dict[int, tuple[Any, ...]] = {}
        # One `Pose` object per pose, made at its first use: an env's transitions hold poses for as
        # long as it lives, and the garbage collector tracks every named tuple.
        self._poses: dict[tuple[int, int, int], Pose] = {}
        self.objects: dict[str, WorldObject] = {}
        self.held: str | None = None
        self._uid_to_object: dict[int, str] = {}
        self._uid_to_name: dict[int, str] = {}
        self._load()
        start = self.manifest["robot"]
        cell = grid_point(*start["start"])
        if cell is None:
            raise SceneError(f"{self.scene_dir / MANIFEST}: robot.start {start['start']} is off the {GRID} m grid")
        self.start_pose = Pose(cell[0], cell[1], (int(start["heading"]) // 90) % 4)
        self.pose = self.start_pose
        self._read_static_objects()
        self._changed()
        self._initial_signature = self.signature

    def _make_caches(self) -> None:
        """Make the caches of a world that caches answers in `caches`, before it loads; none here."""

    def _load(self) -> None:
        c = self._client
        scene = load_scene(c, self.scene_dir, self.manifest)
        self.robot, self.room = scene.robot, scene.room
        lo, hi = pybullet.getAABB(self.robot, -1, physicsClientId=c)
        # The footprint's box relative to the cell centre (collision checks place it at heading 0).
        self._robot_box: Box = (tuple(lo), tuple(hi))
        self._uid_to_name[self.room] = "wall"
        self._movable: list[str] = []
        # Poses of movable bodies as the world last set them: the exact values snapshots carry, since
        # PyBullet's read-back of a quaternion can differ from what was set in the last bit.
        self._body_poses: dict[str, BodyPose] = {}
        self._joints: dict[str, float] = {}
        # Every field read here was checked by `kitchen_sim.core.manifest.read_manifest`.
        for body in self.manifest["bodies"]:
            ident, otype = body["id"], body["type"]
            uid = scene.uids[ident]
            self._uid_to_name[uid] = ident
            if body["pickupable"]:
                # Start from the rounded pose that snapshots carry, so a restored start is the same bits.
                self._set_body_pose(ident, *pybullet.getBasePositionAndOrientation(uid, physicsClientId=c))
                self._movable.append(ident)
            if otype is None:
                continue
            states = {p: p in TYPE_INFO[otype].fixed_properties for p in PROPERTIES}
            states.update(body.get("states", {}))
            obj = WorldObject(ident, otype, uid, body["pickupable"], body["openable"], body["toggleable"], states)
            if obj.openable:
                obj.door_joint = DOOR_LINK
                self._set_joint(ident, OPEN_ANGLE if states["isOpen"] else 0.0, obj)
            self.objects[ident] = obj
            self._uid_to_object[uid] = ident
        self._order = tuple(sorted(self.objects))
        self._openable = tuple(k for k in self._order if self.objects[k].openable)
        self._ordered = tuple(self.objects[k] for k in self._order)
        self._by_type: dict[str, tuple[str, ...]] = {}
        for k in self._order:
            self._by_type[self.objects[k].type] = (*self._by_type.get(self.objects[k].type, ()), k)

    def close(self) -> None:
        """Disconnect the physics client, and those that settle drops."""
        for settler in self._settlers.values():
            if settler is not None:
                settler.close()
        if self._client >= 0:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = -1

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown may have torn pybullet down already
            pass

    @property
    def client(self) -> int:
        """The PyBullet client id, for callers that render or probe the scene."""
        return self._client

    def uid_of(self, name: str) -> int:
        """The PyBullet body id of a named object or furniture piece (``"<id>-faucet"`` for a sink's faucet)."""
        if name in self.objects:
            return self.objects[name].uid
        return next(uid for uid, n in self._uid_to_name.items() if n == name)

    def object_ids(self, object_type: str) -> tuple[str, ...]:
        """Return the ids of the objects of a type.

        Args:
            object_type: A seed object type.

        Returns:
            Sorted ids.
        """
        return self._by_type.get(object_type, ())

    # -- geometry -------------------------------------------------------------------------------

    @staticmethod
    def cell_xy(cell: tuple[int, int]) -> tuple[float, float]:
        """Return the world position of a grid cell's centre.

        Args:
            cell: The (i, j) cell.

        Returns:
            (x, y) in metres.
        """
        return (cell[0] * GRID, cell[1] * GRID)

    def eye(self, pose: Pose) -> np.ndarray:
        """Return the camera position at a pose.

        Args:
            pose: The pose.

        Returns:
            (3,) position in metres.
        """
        x, y = self.cell_xy(pose.cell)
        return np.array([x, y, self.camera.height])

    def _robot_pose(self, cell: tuple[int, int], heading: int) -> BodyPose:
        x, y = self.cell_xy(cell)
        return (x, y, ROBOT_HOVER), _HEADING_QUATERNIONS[heading % 4]

    def _place_robot(self, cell: tuple[int, int], heading: int = 0) -> None:
        pybullet.resetBasePositionAndOrientation(self.robot, *self._robot_pose(cell, heading),
                                                 physicsClientId=self._client)

    def sync_robot(self) -> None:
        """Move the robot's PyBullet body to its current pose (it is moved lazily, only for queries)."""
        self._place_robot(self.pose.cell, self.pose.heading)

    def _set_body_pose(self, name: str, pos: tuple[float, ...], quat: tuple[float, ...]) -> None:
        pos = tuple(round(float(v), ROUND) for v in pos)
        quat = tuple(round(float(v), ROUND) for v in quat)
        self._body_poses[name] = (pos, quat)
        pybullet.resetBasePositionAndOrientation(self.uid_of(name), pos, quat, physicsClientId=self._client)

    def _set_joint(self, name: str, angle: float, obj: WorldObject | None = None) -> None:
        obj = obj or self.objects[name]
        angle = round(float(angle), ROUND)
        self._joints[name] = angle
        pybullet.resetJointState(obj.uid, obj.door_joint, angle, physicsClientId=self._client)

    def _sample(self, objects: list[WorldObject]) -> list[Any]:
        """Read each object's box from PyBullet and set its sample points; return the boxes."""
        c = self._client
        boxes = [pybullet.getAABB(obj.uid, -1, physicsClientId=c) for obj in objects]
        if objects:
            corners = np.array(boxes, dtype=float)
            for obj, points in zip(objects, sample_points(corners[:, 0], corners[:, 1]), strict=True):
                obj.samples, obj.center = points, points[0]
        return boxes

    def _target(self, obj: WorldObject, key: str | int) -> Target:
        """What sight lines to an object are drawn from: its place in id order, body and samples."""
        return Target(self._order.index(obj.id), obj.id, obj.uid, key, obj.samples)

    def _read_static_objects(self) -> None:
        """Sample the objects that never move, and forget where the movable ones were sampled."""
        static = [obj for obj in self._ordered if obj.id not in self._movable]
        self._sample(static)
        self._static_targets = TargetSet([self._target(obj, obj.id) for obj in static])
        self._sampled_at: dict[str, BodyPose] = {}
        self._last_percept: tuple[Any, ...] = (None, None, None)

    def _geometry_changed(self) -> None:
        """Sample the movable bodies moved since they were last sampled, and list what sight lines go to.

        Called whenever the doors, the movable bodies or the held object may have changed.
        """
        moved = [self.objects[name] for name in self._movable if self._sampled_at.get(name) != self._body_poses[name]]
        self._sample(moved)
        for obj in moved:
            self._sampled_at[obj.id] = self._body_poses[obj.id]
        movable = sorted((self._target(self.objects[name], name) for name in self._movable if name != self.held),
                         key=ORDER)
        self._targets = TargetSet(self._static_targets.targets + tuple(movable))

    # -- signatures ----------------------------------------------------------------------------

    def _intern(self, kind: str, value: tuple[Any, ...]) -> int:
        """Map a (large) signature tuple to a small int, so keys hash fast."""
        return self._interned.setdefault((kind, value), len(self._interned))

    def _changed(self) -> None:
        """Recompute the signatures after a change, and what depends on the geometry."""
        positions = tuple(self._body_poses[name] for name in self._movable)
        joints = tuple(self._joints[k] for k in self._openable)
        self._geom_sig = self._intern("geometry", (joints, self.held, positions))
        self._geometry_changed()
        self._update_switches()

    def _update_switches(self) -> None:
        self._state_sig = self._intern("switches", tuple(self.objects[k].states["isToggled"] for k in self._order))
        self.signature = self._intern("world", (self._geom_sig, self._state_sig, self.epoch))
        if self.signature not in self._records:
            self._records[self.signature] = (
                self._geom_sig, self._state_sig, self.held, dict(self._body_poses), dict(self._joints),
                tuple((o.states["isOpen"], o.states["isPickedUp"], o.states["isToggled"]) for o in self._ordered),
                self.epoch)

    @property
    def geometry(self) -> int:
        """An id for the geometry alone (doors, movable bodies' poses, held object), within one world."""
        return self._geom_sig

    @property
    def switches(self) -> int:
        """An id for the switch states alone; equal ids mean equal switches, within one world."""
        return self._state_sig

    def restore(self, signature: int, pose: Pose) -> None:
        """Return to a world state seen before, by its signature, and a pose: the fast `set_state`.

        Only what differs from the current state is touched in PyBullet.

        Args:
            signature: A value `signature` had earlier in this world.
            pose: The robot pose to take.

        Raises:
            KeyError: If this world never had that signature.
        """
        if signature != self.signature:
            geom, switches, held, bodies, joints, dynamic, epoch = self._records[signature]
            for name, body_pose in bodies.items():
                if self._body_poses[name] != body_pose:
                    self._set_body_pose(name, *body_pose)
            for name, angle in joints.items():
                if self._joints[name] != angle:
                    self._set_joint(name, angle)
            for obj, (is_open, picked, toggled) in zip(self._ordered, dynamic, strict=True):
                states = obj.states
                states["isOpen"], states["isPickedUp"], states["isToggled"] = is_open, picked, toggled
            self.held = held
            if epoch != self.epoch:
                # A state from before `invalidate_caches`: it takes a signature of this epoch, so
                # nothing keyed by the old one (an env's transitions, a drawn map) is reused.
                self.pose = pose
                self._changed()
                return
            self._geom_sig, self._state_sig, self.signature = geom, switches, signature
            self._geometry_changed()
        self.pose = pose

    # -- queries -------------------------------------------------------------------------------

    def collides(self, cell: tuple[int, int]) -> bool:
        """Return whether the robot's footprint at a cell touches anything.

        Args:
            cell: The (i, j) cell.

        Returns:
            True if a closest-point query finds contact with any body.
        """
        self.queries["collision"] += 1
        self._place_robot(cell)
        result = bool(self._contacts(self.robot, -1))
        self._place_robot(self.pose.cell, self.pose.heading)
        return result

    def _contacts(self, uid: int, link: int) -> list[int]:
        """Return the bodies that a body (or one of its links) touches or penetrates."""
        c = self._client
        lo, hi = pybullet.getAABB(uid, link, physicsClientId=c)
        candidates = pybullet.getOverlappingObjects(lo, hi, physicsClientId=c) or ()
        return [other for other in sorted({b for b, _ in candidates} - {uid})
                if pybullet.getClosestPoints(uid, other, 0.0, linkIndexA=link, physicsClientId=c)]

    def collides_static(self, cell: tuple[int, int]) -> bool:
        """Return whether the footprint at a cell touches static structure, ignoring doors and small objects.

        Args:
            cell: The (i, j) cell.

        Returns:
            True on contact with a wall, furniture or an openable's body.
        """
        c = self._client
        self._place_robot(cell)
        lo, hi = pybullet.getAABB(self.robot, -1, physicsClientId=c)
        candidates = {b for b, _ in pybullet.getOverlappingObjects(lo, hi, physicsClientId=c) or ()}
        movable = {self.uid_of(name) for name in self._movable}
        hit = any(pybullet.getClosestPoints(self.robot, uid, 0.0, linkIndexB=-1, physicsClientId=c)
                  for uid in sorted(candidates - movable - {self.robot}))
        self._place_robot(self.pose.cell, self.pose.heading)
        return hit

    def flood_fill(self, blocked: Callable[[tuple[int, int]], bool]) -> frozenset[tuple[int, int]]:
        """Return the cells connected to the start cell through cells that are not blocked.

        Args:
            blocked: Whether a cell is blocked.

        Returns:
            The connected free cells (empty if the start itself is blocked).
        """
        xs = [p[0] for p in self.manifest["outline"]]
        ys = [p[1] for p in self.manifest["outline"]]
        # Bounded by the outline's box, so a start outside the room cannot flood forever.
        lo_i, hi_i = math.floor(min(xs) / GRID), math.ceil(max(xs) / GRID)
        lo_j, hi_j = math.floor(min(ys) / GRID), math.ceil(max(ys) / GRID)
        start = self.start_pose.cell
        inside = lo_i <= start[0] <= hi_i and lo_j <= start[1] <= hi_j
        seen = {start} if inside and not blocked(start) else set()
        queue = deque(seen)
        while queue:
            i, j = queue.popleft()
            for di, dj in HEADING_VECTORS:
                nxt = (i + di, j + dj)
                if lo_i <= nxt[0] <= hi_i and lo_j <= nxt[1] <= hi_j and nxt not in seen and not blocked(nxt):
                    seen.add(nxt)
                    queue.append(nxt)
        return frozenset(seen)

    def reachable_cells(self) -> frozenset[tuple[int, int]]:
        """Return the free cells flood-filled from the start pose, like AI2-THOR's GetReachablePositions.

        Returns:
            The set of (i, j) cells.
        """
        return self.flood_fill(self.collides)

    def percept(self, pose: Pose | None = None) -> Percept:
        """Return the visible and reachable objects from a pose.

        Args:
            pose: The pose; the robot's current pose if None.

        Returns:
            The percept.
        """
        pose = pose or self.pose
        # One step asks for the percept of the state it is in several times (to choose a target, in
        # the action, for the reward), and physics answers it once.
        last_pose, last_geom, last = self._last_percept
        if pose == last_pose and self._geom_sig == last_geom:
            return last
        eye = self.eye(pose)
        lines = sorted((line for line in sight_lines(self.camera, eye, pose.heading, self._targets)
                        if line is not None), key=ORDER)
        self.queries["percept"] += bool(lines)
        percept = self._with_held(self._sighted(lines, cast_rays(self._client, eye, lines, RAY_MASK)), -1)
        self._last_percept = (pose, self._geom_sig, percept)
        return percept

    def _sighted(self, lines: list[SightLines], seen: list[float | None]) -> Percept:
        """The percept of the objects whose sight lines saw them at the distances given (None: not seen)."""
        sightings = tuple(Sighting(line.object_id, round(d, 6), line.angle)
                          for line, d in zip(lines, seen, strict=True) if d is not None)
        return Percept(sightings, tuple(s.object_id for s in sightings if s.distance <= self.reach_distance))

    def _with_held(self, percept: Percept, token: int) -> Percept:
        """Add the held object, seen at distance 0, to a percept computed without it.

        The held object waits at `PARK`, outside every view, so nothing else in the percept changes.
        """
        if self.held is None:
            return percept
        visible = tuple(sorted((*percept.visible, Sighting(self.held, 0.0, 0.0)), key=lambda s: s.object_id))
        return Percept(visible, tuple(s.object_id for s in visible if s.distance <= self.reach_distance), token)

    # -- actions -------------------------------------------------------------------------------

    def move(self, di: int, dj: int) -> Outcome:
        """Move one cell by a world-axis offset, unless the robot would collide there.

        Args:
            di: Cell offset along x.
            dj: Cell offset along y.

        Returns:
            The outcome; on failure the pose is unchanged.
        """
        target = (self.pose.i + di, self.pose.j + dj)
        if self.collides(target):
            return _BLOCKED
        self.pose = self._pose(target[0], target[1], self.pose.heading)
        return _DONE

    def rotate(self, turns: int) -> Outcome:
        """Turn in place by 90-degree steps (positive is counter-clockwise).

        Args:
            turns: Number of quarter turns.

        Returns:
            A successful outcome.
        """
        self.pose = self._pose(self.pose.i, self.pose.j, (self.pose.heading + turns) % 4)
        return _DONE

    def _pose(self, i: int, j: int, heading: int) -> Pose:
        pose = self._poses.get((i, j, heading))
        if pose is None:
            pose = self._poses[i, j, heading] = Pose(i, j, heading)
        return pose

    def pickup(self, object_id: str) -> Outcome:
        """Pick up a reachable pickupable object with empty hands.

        Args:
            object_id: The object.

        Returns:
            The outcome.
        """
        obj = self.objects[object_id]
        if self.held is not None:
            return Outcome(False, f"hands full (holding {self.held})", object_id)
        if not obj.can(Actions.PickupObject):
            return Outcome(False, f"{object_id} is not pickupable", object_id)
        if object_id not in self.percept().reachable:
            return Outcome(False, f"{object_id} is not reachable", object_id)
        self._set_body_pose(object_id, PARK, _PARKED)
        pybullet.performCollisionDetection(physicsClientId=self._client)
        obj.states["isPickedUp"] = True
        self.held = object_id
        self._changed()
        return Outcome(True, target=object_id)

    def drop(self) -> Outcome:
        """Release the held object in front of the robot and let it settle.

        The release point lies `DROP_AHEAD` in front of the robot. It must be inside the room's
        outline, and the way to it at the camera's height must be clear (no wall, closed door or
        carcass between); the object is then placed just above the first surface below that point,
        checked for free space, and simulated for a bounded number of fixed time steps.

        Returns:
            The outcome; it fails when nothing is held, the way in front is blocked, or there is no
            free space in front.
        """
        if self.held is None:
            return Outcome(False, "nothing held")
        obj = self.objects[self.held]
        fx, fy = HEADING_VECTORS[self.pose.heading]
        x, y = self.cell_xy(self.pose.cell)
        tx, ty = x + fx * DROP_AHEAD, y + fy * DROP_AHEAD
        why_not, settled = self._release(obj, tx, ty, box_around(tx, ty, DROP_REGION, -1.0, 3.0))
        if settled is None:
            return Outcome(False, why_not, obj.id)
        self._set_body_pose(obj.id, *settled)
        obj.states["isPickedUp"] = False
        self.held = None
        self._changed()
        return Outcome(True, target=obj.id)

    def _release(self, obj: WorldObject, tx: float, ty: float, region: Box) -> Release:
        """Release the held object at (tx, ty) in PyBullet, and return where it settles, or why it cannot.

        ``region`` is the column the falling object can touch (`DROP_REGION` around the release point).
        The object is parked again before returning: `drop` places it where it settled.
        """
        self.queries["drop"] += 1
        c = self._client
        self._place_robot(self.pose.cell, self.pose.heading)
        if not point_in_outline(self.manifest["outline"], tx, ty):
            return ("the way in front is blocked", None)
        # The object is carried at the camera's height out to the release column, then lowered: a wall,
        # a closed door or a carcass between the robot and that column stops the drop, and the vertical
        # ray below would otherwise start beyond it (inside a closed fridge, or past the outline).
        top = self.camera.height
        way, down = pybullet.rayTestBatch([self.eye(self.pose).tolist(), [tx, ty, top]],
                                          [[tx, ty, top], [tx, ty, -0.05]], collisionFilterMask=RAY_MASK,
                                          physicsClientId=c)
        if way[0] >= 0:
            return ("the way in front is blocked", None)
        if down[0] < 0 or down[4][2] < 0.7:
            return ("no free space in front", None)
        lo, hi = pybullet.getAABB(obj.uid, -1, physicsClientId=c)
        half = (hi[2] - lo[2]) / 2
        self._set_body_pose(obj.id, (tx, ty, down[3][2] + half + 0.002), _PARKED)
        if self._contacts(obj.uid, -1):
            self._set_body_pose(obj.id, PARK, _PARKED)
            pybullet.performCollisionDetection(physicsClientId=c)
            return ("no free space in front", None)
        self._set_body_pose(obj.id, *self._settle(obj.id, region))
        return ("", self._body_poses[obj.id])

    def _settle(self, name: str, region: Box) -> BodyPose:
        """Settle a body released where `_body_poses` has it, in the settling client that fits the region.

        Kitchens without openable bodies settle in the world's own client, which is then as good as
        a door-free one; so does a kitchen whose scene files are gone since it loaded, or whose
        bodies may have been moved through PyBullet (`invalidate_caches`).
        """
        release = self._body_poses[name]
        settler = self._settler(bool(overlapping(self._door_boxes(), region))) if self._openable else None
        if settler is not None:
            try:
                return settler.settle(name, release, self._body_poses,
                                      self._robot_pose(self.pose.cell, self.pose.heading), self._joints)
            except SceneError:
                self._settlers[settler.fresh] = None
        return settle(self._client, self.uid_of(name), release)

    def settled_drops(self) -> dict[bool, int]:
        """How many drops each settling client has settled so far, keyed by whether it settles beside the doors.

        Returns:
            One entry per settling client made so far (none for a kitchen without openable bodies).
        """
        return {beside: settler.drops for beside, settler in self._settlers.items() if settler is not None}

    def _settler(self, beside: bool) -> SettlingClient | None:
        """The settling client for drops beside the doors or away from them, made at its first use."""
        if beside not in self._settlers:
            try:
                self._settlers[beside] = SettlingClient(self.scene_dir, self.manifest, fresh=beside)
            except SceneError:
                # The scene's files are gone since the world loaded them: settle in the world's own
                # client, which gives the same bits, but for the rare drop onto a carcass after others.
                self._settlers[beside] = None
        return self._settlers[beside]

    def _door_boxes(self) -> tuple[tuple[int, Box], ...]:
        """The boxes of every openable body's parts (carcass and door) at the doors' current angles."""
        c = self._client
        parts = [(obj.uid, link) for obj in (self.objects[k] for k in self._openable)
                 for link in range(-1, pybullet.getNumJoints(obj.uid, physicsClientId=c))]
        return tuple((uid, tuple(tuple(corner) for corner in pybullet.getAABB(uid, link, physicsClientId=c)))
                     for uid, link in parts)

    def set_door(self, object_id: str, open_: bool) -> Outcome:
        """Swing an openable object's door open or closed, unless the swing would hit something.

        Args:
            object_id: The openable object.
            open_: True to open, False to close.

        Returns:
            The outcome; on failure the door stays where it was.
        """
        refusal = self._refusal(object_id, Actions.OpenObject if open_ else Actions.CloseObject, open_,
                               ("closed", "open"))
        if refusal is not None:
            return refusal
        obj = self.objects[object_id]
        c = self._client
        start, end = (0.0, OPEN_ANGLE) if open_ else (OPEN_ANGLE, 0.0)
        self._place_robot(self.pose.cell, self.pose.heading)
        for angle in swing_angles(start, end):
            pybullet.resetJointState(obj.uid, obj.door_joint, angle, physicsClientId=c)
            hits = self._contacts(obj.uid, obj.door_joint)
            if hits:
                self._set_joint(object_id, start, obj)
                names = ", ".join("robot" if h == self.robot else self._uid_to_name.get(h, str(h)) for h in hits)
                return Outcome(False, f"door swing blocked by {names}", object_id)
        self._set_joint(object_id, end, obj)
        obj.states["isOpen"] = open_
        self._changed()
        return Outcome(True, target=object_id)

    def _refusal(self, object_id: str, action: Actions, wanted: bool, words: tuple[str, str]) -> Outcome | None:
        """Why an open/close or toggle cannot start: wrong kind, already in that state, or out of reach."""
        obj = self.objects[object_id]
        capability = CAPABILITY_OF[action]
        if not obj.can(action):
            return Outcome(False, f"{object_id} is not {capability.name}", object_id)
        if obj.states[capability.state] == wanted:
            return Outcome(False, f"{object_id} is already {words[wanted]}", object_id)
        if object_id not in self.percept().reachable:
            return Outcome(False, f"{object_id} is not reachable", object_id)
        return None

    def toggle(self, object_id: str, on: bool) -> Outcome:
        """Switch a toggleable object on or off.

        Args:
            object_id: The toggleable object.
            on: The state to switch to.

        Returns:
            The outcome; it fails when the object is already in that state.
        """
        refusal = self._refusal(object_id, Actions.ToggleObjectOn if on else Actions.ToggleObjectOff, on,
                               ("off", "on"))
        if refusal is not None:
            return refusal
        self.objects[object_id].states["isToggled"] = on
        self._update_switches()
        return Outcome(True, target=object_id)

    # -- snapshots -----------------------------------------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """Return a JSON-serialisable snapshot of everything that can change.

        Returns:
            ``{"pose": [i, j, heading], "held", "joints", "bodies", "states"}``.
        """
        bodies = {name: {"position": list(pos), "orientation": list(quat)}
                  for name, (pos, quat) in self._body_poses.items()}
        return {
            "pose": [self.pose.i, self.pose.j, self.pose.heading],
            "held": self.held,
            "joints": dict(sorted(self._joints.items())),
            "bodies": bodies,
            "states": {k: {p: o.states[p] for p in sorted(DYNAMIC_PROPERTIES)}
                       for k, o in sorted(self.objects.items())},
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot taken by `get_state`.

        Args:
            state: The snapshot.

        Raises:
            ValueError: If the snapshot does not fit this kitchen or disagrees with itself
                (`kitchen_sim.sim.snapshots.parse_snapshot`); the world is then left as it was.
        """
        try:
            snapshot = parse_snapshot(state, self.objects, self._body_poses, self._joints)
        except ValueError as exc:
            raise ValueError(f"snapshot does not fit kitchen {self.name}: {exc}") from None
        # Only bodies that differ are moved: a snapshot often changes one body.
        for name, body_pose in snapshot.bodies.items():
            if self._body_poses[name] != body_pose:
                self._set_body_pose(name, *body_pose)
        for name, angle in snapshot.joints.items():
            if self._joints[name] != angle:
                self._set_joint(name, angle)
        for name, props in snapshot.states.items():
            self.objects[name].states.update(props)
        self.pose = self._pose(*snapshot.pose)
        self.held = snapshot.held
        self._changed()

    def reset(self) -> None:
        """Restore the kitchen's initial state (cheaply, when only the pose has changed)."""
        self.restore(self._initial_signature, self.start_pose)
        self._initial_signature = self.signature  # of this epoch, once `invalidate_caches` has run

    def invalidate_caches(self) -> None:
        """Read the world back from PyBullet and clear `caches`: call after moving bodies directly through PyBullet.

        The movable bodies' poses and the doors' angles are read back, so snapshots and signatures
        describe the world as it now is: a door at any angle but 0 is open, and a held object moved
        away from where held objects wait is let go. States recorded before stay restorable. Every
        signature from now on is new (`epoch` counts the calls), so nothing keyed by an old one is
        reused. Drops settle in the world's own client from now on: the settling clients load the
        scene's files, which know nothing of what was moved here.
        """
        c = self._client
        for name in self._movable:
            self._set_body_pose(name, *pybullet.getBasePositionAndOrientation(self.uid_of(name), physicsClientId=c))
        for name in self._openable:
            obj = self.objects[name]
            self._set_joint(name, pybullet.getJointState(obj.uid, obj.door_joint, physicsClientId=c)[0], obj)
            obj.states["isOpen"] = self._joints[name] != 0.0
        if self.held is not None and self._body_poses[self.held][0] != PARK:
            self.objects[self.held].states["isPickedUp"] = False
            self.held = None
        for settler in self._settlers.values():
            if settler is not None:
                settler.close()
        self._settlers = {False: None, True: None}
        self.epoch += 1
        self.caches.clear()
        self._read_static_objects()
        self._changed()
