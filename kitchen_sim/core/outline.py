"""Room outlines: the floor polygon a kitchen's walls stand on."""

from __future__ import annotations

from collections.abc import Sequence


def point_in_outline(outline: Sequence[Sequence[float]], x: float, y: float) -> bool:
    """Return whether a point lies inside a simple polygon (even-odd rule).

    Args:
        outline: The polygon's corners, in order, without repeating the first.
        x: The point's x, metres.
        y: The point's y, metres.

    Returns:
        True strictly inside; a point exactly on an edge may fall either way.
    """
    corners = list(outline)
    inside = False
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return inside
