"""CachedWorld: a `KitchenWorld` that answers repeated questions from bounded caches.

The physics is `KitchenWorld`'s; this layer only decides when PyBullet need not be asked again. An
answer is kept under what it can depend on (`kitchen_sim.core.regions`): the doors, and the movable
bodies whose boxes meet the query's region, each standing by a *token* for one body in one place.
A world that differs only by an object moved elsewhere, or held, asks PyBullet nothing new.

- ``percepts``: a percept, by pose and geometry signature.
- ``percepts_in_view``: a percept without the held object, by pose, doors and the bodies that may be in
  view; it is given a token (`kitchen_sim.core.visibility.Percept.token`), so an env can cache what
  it derives from the percept under that token.
- ``static_lines``: the sight lines to the objects that never move, per pose
  (`kitchen_sim.sim.sightlines`); a percept that must be recomputed builds only the lines to the
  movable objects in view.
- ``collisions``: whether the robot collides at a cell, by cell, doors and the bodies in its footprint.
- ``geometry``: what a geometry's bodies give the queries above (tokens, boxes, sample points).
- ``reachable``: the reachable cells, by geometry.

Every cache is a `kitchen_sim.sim.cache.BoundedCache` in the world's `caches`, which
`KitchenWorld.invalidate_caches` clears; `docs/performance.md` gives what each is worth.
"""

from __future__ import annotations

import itertools
from typing import Any

from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.regions import in_view_volume, overlapping, shifted
from kitchen_sim.core.visibility import Percept
from kitchen_sim.sim.bodies import RAY_MASK
from kitchen_sim.sim.sightlines import RAY_OVERSHOOT, SightLines, TargetSet, cast_rays, sight_lines
from kitchen_sim.sim.world import ORDER, KitchenWorld

LIMITS = {
    "percepts": 200_000,
    "percepts_in_view": 200_000,
    "static_lines": 20_000,
    "collisions": 200_000,
    "geometry": 50_000,
    "reachable": 1_000,
}
"""Each cache's most entries: far above what a long random run on a bundled kitchen fills."""


class CachedWorld(KitchenWorld):
    """A `KitchenWorld` whose percepts, collisions and reachable cells are cached (module docstring).

    Args:
        kitchen: A bundled kitchen name, a spec path, or a compiled scene directory.
        fov: Field of view in degrees.
        visibility_distance: Metres within which objects can be seen.
        reach_distance: Metres within which visible objects can be acted on.
    """

    def _make_caches(self) -> None:
        new = self.caches.new
        self._percepts = new("percepts", LIMITS["percepts"])
        self._percepts_in_view = new("percepts_in_view", LIMITS["percepts_in_view"])
        self._static_lines = new("static_lines", LIMITS["static_lines"])
        self._collisions = new("collisions", LIMITS["collisions"])
        self._geometry = new("geometry", LIMITS["geometry"])
        self._reachable = new("reachable", LIMITS["reachable"])
        # Never reset, so a token is never reused for another percept, even across invalidate_caches.
        self._tokens = itertools.count()

    # -- geometry -------------------------------------------------------------------------------

    def _geometry_changed(self) -> None:
        derived = self._geometry.get(self._geom_sig)
        if derived is None:
            derived = self._geometry.put(self._geom_sig, self._derive())
        samples, self._movable_targets, self._bodies, self._doors_sig = derived
        for name, points in zip(self._movable, samples, strict=True):
            obj = self.objects[name]
            obj.samples, obj.center = points, points[0]

    def _derive(self) -> tuple[Any, ...]:
        """What the current geometry gives the queries: samples, sight-line targets, bodies and doors.

        That is each movable body's samples, the targets of sight lines but the held object, each
        body's ``(token, box)``, and the doors' id. A body's token stands for it in one place.
        """
        movable = [self.objects[name] for name in self._movable]
        boxes = self._sample(movable)
        tokens = [self._intern("body", (obj.id, self._body_poses[obj.id])) for obj in movable]
        targets = tuple(sorted((self._target(obj, token) for obj, token in zip(movable, tokens, strict=True)
                                if obj.id != self.held), key=ORDER))
        bodies = tuple(zip(tokens, boxes, strict=True))
        doors = self._intern("doors", tuple(self._joints[k] for k in self._openable))
        return tuple(obj.samples for obj in movable), targets, bodies, doors

    # -- queries -------------------------------------------------------------------------------

    def collides(self, cell: tuple[int, int]) -> bool:
        """Return whether the robot's footprint at a cell touches anything (`KitchenWorld.collides`), cached.

        Args:
            cell: The (i, j) cell.

        Returns:
            True if a closest-point query finds contact with any body.
        """
        footprint = overlapping(self._bodies, shifted(self._robot_box, *self.cell_xy(cell)))
        key = (cell, self._doors_sig, footprint)
        hit = self._collisions.get(key)
        if hit is None:
            hit = self._collisions.put(key, super().collides(cell))
        return hit

    def reachable_cells(self) -> frozenset[tuple[int, int]]:
        """Return the free cells flood-filled from the start pose (`KitchenWorld.reachable_cells`), cached.

        Returns:
            The set of (i, j) cells.
        """
        hit = self._reachable.get(self._geom_sig)
        if hit is None:
            hit = self._reachable.put(self._geom_sig, super().reachable_cells())
        return hit

    def percept(self, pose: Pose | None = None) -> Percept:
        """Return the visible and reachable objects from a pose (`KitchenWorld.percept`), cached.

        Args:
            pose: The pose; the robot's current pose if None.

        Returns:
            The percept, with a token.
        """
        pose = pose or self.pose
        # Keys hold a pose as a plain tuple: the garbage collector stops tracking plain tuples of
        # numbers, never named ones, and the caches hold many keys.
        at = tuple(pose)
        key = (at, self._geom_sig)
        hit = self._percepts.get(key)
        if hit is None:
            hit = self._percepts.put(key, self._percept_in_view(pose, at))
        return hit

    def _percept_in_view(self, pose: Pose, at: tuple[int, ...]) -> Percept:
        """The percept from the cache keyed by what may be in view: the doors and the movable bodies there.

        The held object waits outside every view, so holding it only adds its own sighting.
        """
        camera = self.camera
        in_view = in_view_volume(self._bodies, (*self.cell_xy(pose.cell), camera.height),
                                 camera.side_normals(pose.heading), camera.visibility_distance + RAY_OVERSHOOT)
        key = (at, self._doors_sig, in_view)
        base = self._percepts_in_view.get(key)
        if base is None:
            found = self._sightings_from(pose, at, in_view)
            base = self._percepts_in_view.put(key, Percept(found.visible, found.reachable, next(self._tokens)))
        return base if self.held is None else self._with_held(base, next(self._tokens))

    def _sightings_from(self, pose: Pose, at: tuple[int, ...], near: tuple[int, ...]) -> Percept:
        """What is visible from a pose, leaving out the held object.

        ``near`` holds the tokens of the movable bodies that may be in view; no other body can meet a
        ray. A query is counted when PyBullet casts at least one ray.
        """
        eye = self.eye(pose)
        lines = self._lines_from(pose, at, eye, near)
        seen: list[Any] = []
        if lines:
            self.queries["percept"] += 1
            seen = list(cast_rays(self._client, eye, lines, RAY_MASK))
        return self._sighted(lines, seen)

    def _lines_from(self, pose: Pose, at: tuple[int, ...], eye: Any, near: tuple[int, ...]) -> list[SightLines]:
        """The sight lines from a pose to the objects that may be seen, in id order.

        That is every object but the held one and the movable bodies out of view (not in ``near``).
        Lines to the objects that never move are cached per pose.
        """
        camera, heading = self.camera, pose.heading
        static = self._static_lines.get(at)
        if static is None:
            found = sight_lines(camera, eye, heading, self._static_targets)
            static = self._static_lines.put(at, tuple(line for line in found if line is not None))
        targets = TargetSet([t for t in self._movable_targets if t.key in near])
        lines = [line for line in sight_lines(camera, eye, heading, targets) if line is not None]
        return sorted((*static, *lines), key=ORDER) if lines else list(static)
