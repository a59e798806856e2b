"""Regions of space that a physics answer can depend on, for keying caches by what is nearby.

A collision check, a visibility query or a drop only involves bodies inside a bounded region: the
robot's footprint, the camera's view volume (its pyramid, cut to the longest ray), the column
below the release point. A movable body whose bounding box misses that region cannot change the
answer, so caches key an answer by the region's movable bodies alone, and a ball dropped across
the room does not make every other pose a new question for PyBullet. Every region here is
conservative: it contains the true one.
"""

from __future__ import annotations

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


def in_view_volume(bodies: tuple[tuple[int, Box], ...], eye: tuple[float, float, float],
                   normals: tuple[tuple[float, float, float], ...], reach: float) -> tuple[int, ...]:
    """Return the tokens of the bodies whose boxes may meet a camera's view volume.

    The volume is the pyramid with its apex at the eye, bounded by planes through the eye with the
    given inward normals, cut to the ball of radius ``reach``: it holds every ray of that length the
    camera casts. A box is dropped only when it lies wholly outside one plane or out of reach, so the
    test is conservative (a box near an edge of the pyramid may be kept).

    Args:
        bodies: ``(token, box)`` per body.
        eye: Camera position.
        normals: Inward normals of the pyramid's side planes.
        reach: Longest ray, metres.

    Returns:
        The tokens, in the order given.
    """
    ex, ey, ez = eye
    m = MARGIN
    limit = (reach + m) ** 2
    kept = []
    for token, ((x0, y0, z0), (x1, y1, z1)) in bodies:
        # The box relative to the eye, grown by the margin.
        x0, y0, z0, x1, y1, z1 = x0 - ex - m, y0 - ey - m, z0 - ez - m, x1 - ex + m, y1 - ey + m, z1 - ez + m
        dx = x0 if x0 > 0 else -x1 if x1 < 0 else 0.0
        dy = y0 if y0 > 0 else -y1 if y1 < 0 else 0.0
        dz = z0 if z0 > 0 else -z1 if z1 < 0 else 0.0
        if dx * dx + dy * dy + dz * dz > limit:
            continue
        for nx, ny, nz in normals:
            # The corner furthest along the normal: if even it is behind the plane, the box is.
            if nx * (x1 if nx > 0 else x0) + ny * (y1 if ny > 0 else y0) + nz * (z1 if nz > 0 else z0) < 0:
                break
        else:
            kept.append(token)
    return tuple(kept)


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
