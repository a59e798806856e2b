"""Sight lines: the rays from a camera to one object's sample points in view, and what they hit.

An object is seen when a ray from the eye to one of its sample points in the field of view reaches
it before anything else, and it is seen at the distance of the nearest such point. That answer is a
function of the object alone and of whatever lies in the box around the eye and the rays' ends, so
`kitchen_sim.sim.cached_world.CachedWorld` caches it per object, keyed by the object's place and the
movable bodies in that box: moving one object re-casts only the rays it can block or that lead to it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from kitchen_sim.core.regions import MARGIN, Box
from kitchen_sim.core.visibility import Camera, view_angle
from kitchen_sim.sim.bullet import pybullet

RAY_OVERSHOOT = 0.02
"""Metres a visibility ray runs past its sample point, so a point on a surface counts as hit."""
SCALAR_TARGETS = 2
"""Up to this many objects, sight lines are drawn in plain Python rather than with numpy."""


class SightLines(NamedTuple):
    """The rays from one pose to one object's sample points in view.

    Attributes:
        order: The object's place in id order, so percepts list objects sorted by id.
        object_id: The object's id.
        uid: Its PyBullet body id: a ray sees the object when this is the first body it hits.
        key: What places the object: its id if it never moves, else its body's pose token.
        distances: Metres to the sample points in view, nearest first.
        ends: The rays' ends, in the same order (each a little past its point).
        box: A box around the eye and every end, grown by the region margin.
        angle: Radians between the view direction and the direction to the object's centre.
    """

    order: int
    object_id: str
    uid: int
    key: str | int
    distances: tuple[float, ...]
    ends: tuple[tuple[float, float, float], ...]
    box: Box
    angle: float


class Target(NamedTuple):
    """An object whose sight lines may be drawn: what `sight_lines` needs to know of it.

    Attributes:
        order: The object's place in id order.
        object_id: Its id.
        uid: Its PyBullet body id.
        key: Its id if it never moves, else its body's pose token.
        samples: Its sample points (9, 3); the first is the centre of its box.
    """

    order: int
    object_id: str
    uid: int
    key: str | int
    samples: np.ndarray


class TargetSet:
    """Objects to draw sight lines to, with their sample points stacked, once, for numpy.

    Args:
        targets: The objects, in any order.

    Attributes:
        targets: The objects.
    """

    __slots__ = ("targets", "_stacked")

    def __init__(self, targets: Sequence[Target]) -> None:
        self.targets = tuple(targets)
        self._stacked: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        """Return the number of objects."""
        return len(self.targets)

    def stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return every sample point (N, 3), the index of its object (N,), and the objects' centres (M, 3).

        Stacked on first use only: the sets drawn in plain Python never need it.
        """
        if self._stacked is None:
            samples = [t.samples for t in self.targets]
            self._stacked = (np.vstack(samples), np.repeat(np.arange(len(samples)), [len(p) for p in samples]),
                             np.array([p[0] for p in samples]))
        return self._stacked


def sight_lines(camera: Camera, eye: np.ndarray, heading: int, targets: TargetSet) -> list[SightLines | None]:
    """Return each target's sight lines from a pose, or None where none of its points is in view.

    Args:
        camera: The camera.
        eye: Camera position (3,).
        heading: Heading index.
        targets: The objects.

    Returns:
        One entry per target, in the order given.
    """
    if len(targets) <= SCALAR_TARGETS:
        return [_scalar_lines(camera, eye, heading, t) for t in targets.targets]
    return _vector_lines(camera, eye, heading, targets)


def _vector_lines(camera: Camera, eye: np.ndarray, heading: int, targets: TargetSet) -> list[SightLines | None]:
    """`sight_lines` with numpy, for many objects at once."""
    points, owners, centres = targets.stacked()
    mask, dist = camera.in_view(eye, heading, points)
    index = np.flatnonzero(mask)
    found: list[SightLines | None] = [None] * len(targets)
    if not index.size:
        return found
    # By owner, then nearest first (a stable sort: ties keep the sample order).
    index = index[np.lexsort((dist[index], owners[index]))]
    owner = owners[index]
    starts = np.flatnonzero(np.diff(owner, prepend=-1))
    seen = owner[starts]
    ends = eye + (points[index] - eye) * (1.0 + RAY_OVERSHOOT / dist[index, None])
    lo = np.minimum(np.minimum.reduceat(ends, starts), eye) - MARGIN
    hi = np.maximum(np.maximum.reduceat(ends, starts), eye) + MARGIN
    ex, ey, ez = eye.tolist()
    forward = camera.frame(heading)[0]
    angles = [_angle(cx - ex, cy - ey, cz - ez, forward) for cx, cy, cz in centres[seen].tolist()]
    all_ends = [tuple(p) for p in ends.tolist()]
    distances = dist[index].tolist()
    bounds = [*starts.tolist(), len(index)]
    for k, (target, angle, low, high) in enumerate(zip(seen.tolist(), angles, lo.tolist(), hi.tolist(), strict=True)):
        t = targets.targets[target]
        a, b = bounds[k], bounds[k + 1]
        found[target] = SightLines(t.order, t.object_id, t.uid, t.key, tuple(distances[a:b]), tuple(all_ends[a:b]),
                                   (tuple(low), tuple(high)), angle)
    return found


def _scalar_lines(camera: Camera, eye: np.ndarray, heading: int, target: Target) -> SightLines | None:
    """`sight_lines` for one object in plain Python, which beats numpy's call overhead on nine points.

    The arithmetic is `Camera.in_view`'s, operation for operation, so both paths give the same bits.
    """
    ex, ey, ez = eye.tolist()
    (f0, f1, f2), (l0, l1, l2), (u0, u1, u2) = camera.frame(heading)
    tan_half, reach = camera.tan_half_fov, camera.visibility_distance
    points = target.samples.tolist()
    rows = []
    for k, (px, py, pz) in enumerate(points):
        dx, dy, dz = px - ex, py - ey, pz - ez
        forward = dx * f0 + dy * f1 + dz * f2
        limit = forward * tan_half
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        if (forward > 1e-6 and abs(dx * l0 + dy * l1 + dz * l2) <= limit
                and abs(dx * u0 + dy * u1 + dz * u2) <= limit and dist <= reach):
            rows.append((dist, k, dx, dy, dz))
    if not rows:
        return None
    rows.sort()
    ends = []
    for dist, _, dx, dy, dz in rows:
        scale = 1.0 + RAY_OVERSHOOT / dist
        ends.append((ex + dx * scale, ey + dy * scale, ez + dz * scale))
    xs, ys, zs = zip(*ends, strict=True)
    box = ((min(*xs, ex) - MARGIN, min(*ys, ey) - MARGIN, min(*zs, ez) - MARGIN),
           (max(*xs, ex) + MARGIN, max(*ys, ey) + MARGIN, max(*zs, ez) + MARGIN))
    (cx, cy, cz) = points[0]
    angle = _angle(cx - ex, cy - ey, cz - ez, (f0, f1, f2))
    return SightLines(target.order, target.object_id, target.uid, target.key, tuple(r[0] for r in rows),
                      tuple(ends), box, angle)


def _angle(dx: float, dy: float, dz: float, forward: tuple[float, float, float]) -> float:
    """Radians, rounded as percepts keep them, between the view direction and an offset from the eye."""
    return round(view_angle(dx, dy, dz, forward), 6)


def cast_rays(client: int, eye: np.ndarray, lines: Sequence[SightLines], mask: int) -> list[float | None]:
    """Cast the rays of some sight lines and return, per object, the distance it is seen at.

    The nearest point of every object is tried first; only the objects it does not settle cast their
    other rays, so an object in plain view costs one ray.

    Args:
        client: The PyBullet client.
        eye: Camera position (3,).
        lines: The objects' sight lines.
        mask: Collision filter mask of the rays.

    Returns:
        Per object, the distance of its nearest point whose ray hits it first, or None if no ray does.
    """
    best: list[float | None] = [None] * len(lines)
    start = eye.tolist()

    def shoot(rays: list[tuple[int, int]]) -> None:
        if not rays:
            return
        hits = pybullet.rayTestBatch([start] * len(rays), [lines[k].ends[r] for k, r in rays],
                                     collisionFilterMask=mask, physicsClientId=client)
        for (k, r), hit in zip(rays, hits, strict=True):
            d, current = lines[k].distances[r], best[k]
            if hit[0] == lines[k].uid and (current is None or d < current):
                best[k] = d

    shoot([(k, 0) for k in range(len(lines))])
    shoot([(k, r) for k, line in enumerate(lines) if best[k] is None for r in range(1, len(line.ends))])
    return best
