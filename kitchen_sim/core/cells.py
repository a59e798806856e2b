"""The grid cells of a room: those inside its outline, and how a set of cells splits into connected parts."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence

from kitchen_sim.core.mdp import GRID
from kitchen_sim.core.outline import point_in_outline

Cell = tuple[int, int]
"""A grid cell (i, j): the point (i * GRID, j * GRID) in metres."""


def cells_inside(outline: Sequence[tuple[float, float]]) -> list[Cell]:
    """The grid cells whose centre lies inside a room's outline.

    Args:
        outline: The room's corners in metres.

    Returns:
        The cells, in (i, j) order.
    """
    xs, ys = [p[0] for p in outline], [p[1] for p in outline]
    return [(i, j) for i in range(math.floor(min(xs) / GRID), math.ceil(max(xs) / GRID) + 1)
            for j in range(math.floor(min(ys) / GRID), math.ceil(max(ys) / GRID) + 1)
            if point_in_outline(outline, i * GRID, j * GRID)]


def connected_parts(cells: Iterable[Cell]) -> list[frozenset[Cell]]:
    """Split cells into the parts a robot moving one cell along x or y can travel within.

    Args:
        cells: The cells.

    Returns:
        The parts, in the order of their least cell.
    """
    left = set(cells)
    parts = []
    while left:
        seed = min(left)
        part = {seed}
        queue = deque([seed])
        while queue:
            i, j = queue.popleft()
            for step in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
                if step in left and step not in part:
                    part.add(step)
                    queue.append(step)
        left -= part
        parts.append(frozenset(part))
    return parts
