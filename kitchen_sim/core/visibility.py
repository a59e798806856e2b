"""Camera geometry and ray-tested visibility.

An object is visible when one of its sample points lies within the visibility distance of the
camera, inside the (square) field of view, and a ray from the camera to that point hits the object
before anything else. Sampling several points means a partly hidden object still counts.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

#: Headings in 90-degree steps: index 0 faces +x (east), 1 faces +y (north), and so on.
HEADING_VECTORS: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (-1, 0), (0, -1))

SAMPLE_SPREAD = 0.35
"""Sample points sit at this fraction of the half-extent from the box centre, inside the object."""


class Sighting(NamedTuple):
    """One visible object, as the camera sees it (a named tuple: percepts build many of them).

    Attributes:
        object_id: The object's id.
        distance: Metres from the camera to the nearest visible sample point.
        angle: Radians between the view direction and the direction to the object's centre.
    """

    object_id: str
    distance: float
    angle: float


@dataclass(frozen=True)
class Percept:
    """What the robot sees from one pose.

    Attributes:
        visible: Visible objects, sorted by id.
        reachable: Ids of visible objects within reach, sorted.
        token: Set by a caching world: equal tokens mean the same pose, doors, held object and movable
            bodies in view, so anything derived from the percept and the switches can be cached under
            it. -1 when uncached.
    """

    visible: tuple[Sighting, ...]
    reachable: tuple[str, ...]
    token: int = field(default=-1, compare=False)


#: The centre, then the eight corner directions.
_SAMPLE_SIGNS = np.array([[0, 0, 0]] + [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                         dtype=float)


def sample_points(aabb_min: np.ndarray, aabb_max: np.ndarray) -> np.ndarray:
    """Return 9 points inside a box, or inside each of a stack of boxes: the centre and 8 towards the corners.

    Args:
        aabb_min: Lower corner (3,), or corners (M, 3).
        aabb_max: Upper corner (3,), or corners (M, 3).

    Returns:
        Points, shape (9, 3), or (M, 9, 3).
    """
    centre = (aabb_min + aabb_max) / 2
    half = (aabb_max - aabb_min) / 2 * SAMPLE_SPREAD
    return centre[..., None, :] + _SAMPLE_SIGNS * half[..., None, :]


@dataclass(frozen=True)
class Camera:
    """A pinhole camera's placement and limits.

    Attributes:
        fov_deg: Field of view in degrees, both horizontally and vertically.
        visibility_distance: Metres.
        height: Camera height above the floor, metres.
        pitch_deg: Downward tilt in degrees, so that the floor in front of the robot is in view (a level
            camera at 1.2 m could never see an object within reach on the floor).
    """

    fov_deg: float = 90.0
    visibility_distance: float = 2.0
    height: float = 1.2
    pitch_deg: float = 30.0

    def axes(self, heading: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the camera's forward, left and up unit vectors at a heading.

        Args:
            heading: Heading index.

        Returns:
            Three (3,) vectors.
        """
        fx, fy = HEADING_VECTORS[heading]
        c, s = math.cos(math.radians(self.pitch_deg)), math.sin(math.radians(self.pitch_deg))
        return (np.array([fx * c, fy * c, -s]), np.array([-fy, fx, 0.0]), np.array([fx * s, fy * s, c]))

    def side_normals(self, heading: int) -> tuple[tuple[float, float, float], ...]:
        """Return the inward normals of the four planes through the eye that bound the field of view.

        A direction is in the field of view when it lies on the inner side of all four.

        Args:
            heading: Heading index.

        Returns:
            Four (x, y, z) normals, as floats (region tests run in plain Python).
        """
        return self._side_normals[heading]

    @functools.cached_property
    def _side_normals(self) -> tuple[tuple[tuple[float, float, float], ...], ...]:
        normals = []
        for heading in range(len(HEADING_VECTORS)):
            forward, left, up = self.axes(heading)
            ahead = forward * self._tan_half
            planes = (ahead - left, ahead + left, ahead - up, ahead + up)
            normals.append(tuple((float(n[0]), float(n[1]), float(n[2])) for n in planes))
        return tuple(normals)

    def in_view(self, eye: np.ndarray, heading: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return which points lie in the field of view and range, and their distances.

        The arithmetic is element-wise and written out term by term, never a matrix product or a
        reduction, whose rounding depends on the BLAS kernel and on how many rows there are: plain
        Python doing the same operations in the same order (`kitchen_sim.sim.sightlines`) gets the same
        bits, on any machine.

        Args:
            eye: Camera position (3,).
            heading: Heading index.
            points: Points (N, 3).

        Returns:
            A boolean mask (N,) and the distances (N,).
        """
        d = points - eye
        dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
        (f0, f1, f2), (l0, l1, l2), (u0, u1, u2) = self.frame(heading)
        forward = dx * f0 + dy * f1 + dz * f2
        left = dx * l0 + dy * l1 + dz * l2
        up = dx * u0 + dy * u1 + dz * u2
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        limit = forward * self._tan_half
        mask = (forward > 1e-6) & (np.abs(left) <= limit) & (np.abs(up) <= limit) & (dist <= self.visibility_distance)
        return mask, dist

    def frame(self, heading: int) -> tuple[tuple[float, float, float], ...]:
        """Return the forward, left and up unit vectors at a heading, as plain floats.

        Args:
            heading: Heading index.

        Returns:
            Three (x, y, z) tuples.
        """
        return self._float_frames[heading]

    @functools.cached_property
    def _float_frames(self) -> tuple[tuple[tuple[float, float, float], ...], ...]:
        return tuple(tuple((float(a[0]), float(a[1]), float(a[2])) for a in self.axes(h))
                     for h in range(len(HEADING_VECTORS)))

    @property
    def tan_half_fov(self) -> float:
        """The tangent of half the field of view.

        A direction is in view when its sideways and upward parts are at most this times its forward part.
        """
        return self._tan_half

    @functools.cached_property
    def _tan_half(self) -> float:
        return math.tan(math.radians(self.fov_deg) / 2)

    def angle_to(self, eye: np.ndarray, heading: int, point: np.ndarray) -> float:
        """Return the angle between the view direction and the direction to a point.

        Args:
            eye: Camera position (3,).
            heading: Heading index.
            point: The point (3,).

        Returns:
            Radians in [0, pi].
        """
        (px, py, pz), (ex, ey, ez) = point.tolist(), eye.tolist()
        if (px, py, pz) == (ex, ey, ez):
            return 0.0
        return view_angle(px - ex, py - ey, pz - ez, self.frame(heading)[0])


def view_angle(dx: float, dy: float, dz: float, forward: tuple[float, float, float]) -> float:
    """Return the angle between a view direction and an offset from the eye.

    Plain floats, term by term, so every caller gets the same bits (see `Camera.in_view`).

    Args:
        dx: Offset along x, metres.
        dy: Offset along y, metres.
        dz: Offset along z, metres.
        forward: The unit view direction.

    Returns:
        Radians in [0, pi] (pi / 2 for a zero offset).
    """
    norm = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-12)
    cosine = (dx * forward[0] + dy * forward[1] + dz * forward[2]) / norm
    return math.acos(max(-1.0, min(1.0, cosine)))
