"""Regions of space that a physics answer can depend on, for keying caches by what is nearby.

A collision check, a visibility query or a drop only involves bodies inside a bounded region: the
robot's footprint, the camera's view volume, the column below the release point. A movable body
whose bounding box misses that region cannot change the answer, so caches key an answer by the
region's movable bodies alone, and a ball dropped across the room does not make every other pose
a new question for PyBullet. Every region here is conservative: it contains the true one.
"""

from __future__ import annotations

from kitchen_sim.visibility import HEADING_VECTORS

Box = tuple[tuple[float, float, float], tuple[float, float, float]]
"""An axis-aligned box: its lower and upper corners."""

MARGIN = 0.01
"""Metres added on every side of a region, so rounding never drops a body that touches it."""


def box_around(x: float, y: float, half: float, z_lo: float, z_hi: float) -> Box:
    """Return a vertical box centred on (x, y).

    Args:
        x: Centre x, metres.
        y: Centre y, metres.
        half: Half the side, metres, before the margin.
        z_lo: Bottom, metres.
        z_hi: Top, metres.

    Returns:
        The box.
    """
    h = half + MARGIN
    return ((x - h, y - h, z_lo - MARGIN), (x + h, y + h, z_hi + MARGIN))


def shifted(box: Box, dx: float, dy: float) -> Box:
    """Return a box moved horizontally, with the margin added.

    Args:
        box: The box.
        dx: Shift along x, metres.
        dy: Shift along y, metres.

    Returns:
        The moved box.
    """
    (x0, y0, z0), (x1, y1, z1) = box
    m = MARGIN
    return ((x0 + dx - m, y0 + dy - m, z0 - m), (x1 + dx + m, y1 + dy + m, z1 + m))


def view_box(eye: tuple[float, float, float], heading: int, reach: float, front_only: bool) -> Box:
    """Return a box holding every ray the camera casts from a pose.

    Rays end at most ``reach`` from the eye: the view lies in the cube of that half-side around it,
    and, when every direction in the field of view points forward along the heading, in the cube's
    front half.

    Args:
        eye: Camera position.
        heading: Heading index.
        reach: Longest ray, metres.
        front_only: Whether every viewing direction has a positive component along the heading.

    Returns:
        The box.
    """
    fx, fy = HEADING_VECTORS[heading]
    r = reach + MARGIN
    back = 0.0 if front_only else -1.0
    ends = [(eye[0] + r * (fx * a - fy * b), eye[1] + r * (fy * a + fx * b)) for a in (back, 1.0) for b in (-1.0, 1.0)]
    xs, ys = [p[0] for p in ends], [p[1] for p in ends]
    return ((min(xs) - MARGIN, min(ys) - MARGIN, eye[2] - r), (max(xs) + MARGIN, max(ys) + MARGIN, eye[2] + r))


def overlapping(bodies: tuple[tuple[int, Box], ...], region: Box) -> tuple[int, ...]:
    """Return the tokens of the bodies whose boxes overlap a region.

    Args:
        bodies: ``(token, box)`` per body.
        region: The region.

    Returns:
        The tokens, in the order given.
    """
    (x0, y0, z0), (x1, y1, z1) = region
    return tuple(token for token, ((a0, b0, c0), (a1, b1, c1)) in bodies
                 if a0 <= x1 and a1 >= x0 and b0 <= y1 and b1 >= y0 and c0 <= z1 and c1 >= z0)
