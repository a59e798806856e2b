"""The one-hot observation of Algorithm 1, and its goal-conditioned extension.

``paper`` mode: ``s = zeros[|O|][|P| + 1]``; for each visible object type ``v``, ``s[v][0] = 1`` if an
object of that type is reachable and ``s[v][1 + p] = 1`` for each property ``p`` it has; the rows are
flattened and the agent's ``[x, y, z]`` is appended. ``goal`` mode appends a heading one-hot, the held
object's type, and the current sub-goal as an interaction-action one-hot and an object-type one-hot.

``egocentric`` mode has no absolute coordinate or heading: everything is in the robot's frame, in
cells ahead and to the left. Per type, the nearest visible object's offset, reachability and
properties; a 5 x 5 occupancy patch from the world's collision answers; the held type; the sub-goal,
and the nearest visible object of its type; and an episode memory (`EgoMemory`): a coarse
egocentric map of cells visited and of where objects of the sub-goal's type were seen, and the
offset of the last one seen; and the last action, whether it failed, and how often the robot has
stood on its cell. `index_table("egocentric")` names every index.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import NamedTuple

import numpy as np

from kitchen_sim.core.actions import ACTIONS, INTERACTION_ACTIONS, Actions
from kitchen_sim.core.mdp import OBS_MODES
from kitchen_sim.core.visibility import HEADING_VECTORS
from kitchen_sim.core.vocabulary import IDX_TO_PROPERTY, IDX_TO_TYPE, OBJECT_TYPES, PROPERTIES, TYPE_TO_IDX

N_TYPES = len(OBJECT_TYPES)
N_PROPS = len(PROPERTIES)
ROW = N_PROPS + 1
PAPER_SIZE = N_TYPES * ROW + 3
"""``|O|(|P|+1) + 3``: 18 types and 13 properties give 255."""
POSITION_BOUND = 100.0
"""Metres: the observation space's bound on the agent's x and y, whatever the kitchen."""
N_HEADINGS = 4
GOAL_EXTRA = N_HEADINGS + N_TYPES + len(INTERACTION_ACTIONS) + N_TYPES
GOAL_SIZE = PAPER_SIZE + GOAL_EXTRA

HEADING_OFFSET = PAPER_SIZE
HELD_OFFSET = HEADING_OFFSET + N_HEADINGS
SUBGOAL_ACTION_OFFSET = HELD_OFFSET + N_TYPES
SUBGOAL_TYPE_OFFSET = SUBGOAL_ACTION_OFFSET + len(INTERACTION_ACTIONS)


# -- egocentric mode ----------------------------------------------------------------------------

EGO_RANGE = 8.0
"""Cells: offsets are clipped to [-8, 8] (the default 2 m visibility distance is 8 cells)."""
EGO_TYPE_ROW = 4 + N_PROPS
"""Per type: visible, reachable, ahead, left (cells), then the properties."""
EGO_PATCH = 2
"""The occupancy patch spans -2..2 cells ahead and -2..2 cells left: 5 x 5 collision answers."""
EGO_PATCH_SIDE = 2 * EGO_PATCH + 1
MEMORY_BLOCK = 3
"""Cells per side of one coarse memory block."""
MEMORY_SIDE = 7
"""Blocks per side of the coarse memory map: 21 x 21 cells centred on the robot; farther cells clip to the border."""
MEMORY_RANGE = 16.0
"""Cells: the remembered sub-goal object's offset is clipped to [-16, 16]."""

EGO_TYPES_OFFSET = 0
EGO_PATCH_OFFSET = N_TYPES * EGO_TYPE_ROW
EGO_HELD_OFFSET = EGO_PATCH_OFFSET + EGO_PATCH_SIDE ** 2
EGO_SUBGOAL_ACTION_OFFSET = EGO_HELD_OFFSET + N_TYPES
EGO_SUBGOAL_TYPE_OFFSET = EGO_SUBGOAL_ACTION_OFFSET + len(INTERACTION_ACTIONS)
EGO_GOAL_OFFSET = EGO_SUBGOAL_TYPE_OFFSET + N_TYPES
"""The nearest visible object of the sub-goal's type: visible, reachable, ahead, left, targeted."""
EGO_GOAL_SIZE = 5
EGO_MARKOV_SIZE = EGO_GOAL_OFFSET + EGO_GOAL_SIZE
"""The part that is a function of the state (the env caches it); the memory follows it."""
EGO_VISITED_OFFSET = EGO_MARKOV_SIZE
EGO_SEEN_OFFSET = EGO_VISITED_OFFSET + MEMORY_SIDE ** 2
EGO_LAST_GOAL_OFFSET = EGO_SEEN_OFFSET + MEMORY_SIDE ** 2
"""Remembered sub-goal object: seen this episode, ahead, left (cells, from where it was last seen)."""
EGO_LAST_ACTION_OFFSET = EGO_LAST_GOAL_OFFSET + 3
"""The episode's last action, one-hot (all 0 before the first), then whether it failed."""
EGO_VISITS_OFFSET = EGO_LAST_ACTION_OFFSET + len(ACTIONS) + 1
"""How often the robot has stood on its cell this episode, this step included, over `MEMORY_VISITS`."""
MEMORY_VISITS = 4
"""Visits of a cell are counted up to this many."""
EGO_SIZE = EGO_VISITS_OFFSET + 1


class EgoSighting(NamedTuple):
    """One visible object in the robot's frame.

    Attributes:
        object_type: Its type.
        reachable: Whether it is within reach.
        states: Its properties.
        ahead: Cells ahead of the robot to its centre (negative: behind).
        left: Cells to the robot's left (negative: right).
        distance: Metres from the camera, to pick the nearest of a type.
    """

    object_type: str
    reachable: bool
    states: Mapping[str, bool]
    ahead: float
    left: float
    distance: float


def robot_frame(dx: float, dy: float, heading: int) -> tuple[float, float]:
    """Turn a world offset (cells along +x, +y) into (ahead, left) cells for a heading.

    Args:
        dx: Cells along +x.
        dy: Cells along +y.
        heading: Heading index (0 = +x, 1 = +y, 2 = -x, 3 = -y).

    Returns:
        ``(ahead, left)``.
    """
    fx, fy = HEADING_VECTORS[heading]
    return dx * fx + dy * fy, dy * fx - dx * fy


def world_offset(ahead: int, left: int, heading: int) -> tuple[int, int]:
    """Turn (ahead, left) cells into a world cell offset (di, dj) for a heading (`robot_frame`'s inverse)."""
    fx, fy = HEADING_VECTORS[heading]
    return ahead * fx - left * fy, ahead * fy + left * fx


def _cells(value: float, bound: float) -> float:
    # Rounded, so that float noise in an object's centre (a whole layout translated) does not show.
    return float(np.clip(round(value, 2), -bound, bound))


def encode_egocentric(
    sightings: Iterable[EgoSighting],
    blocked: Iterable[bool],
    held_type: str | None,
    subgoal: tuple[Actions, str] | None,
    targeted: bool,
) -> np.ndarray:
    """Encode the Markov part of an ``egocentric`` observation (length `EGO_MARKOV_SIZE`).

    Args:
        sightings: The visible objects but the held one, in the robot's frame.
        blocked: For each patch cell, ahead from +2 to -2 and, within that, left from +2 to -2:
            whether the robot would collide there (the world's collision answer).
        held_type: The held object's type, or None.
        subgoal: The current sub-goal's action and type, or None once the task is done.
        targeted: Whether the sub-goal's action would act on an object of its type now.

    Returns:
        A float32 vector.
    """
    out = np.zeros(EGO_MARKOV_SIZE, dtype=np.float32)
    nearest: dict[str, EgoSighting] = {}
    for s in sightings:
        known = nearest.get(s.object_type)
        if known is None or (s.distance, s.ahead, s.left) < (known.distance, known.ahead, known.left):
            nearest[s.object_type] = s
    for otype, s in nearest.items():
        base = EGO_TYPES_OFFSET + TYPE_TO_IDX[otype] * EGO_TYPE_ROW
        out[base:base + 4] = (1.0, float(s.reachable), _cells(s.ahead, EGO_RANGE), _cells(s.left, EGO_RANGE))
        for p, name in IDX_TO_PROPERTY.items():
            if s.states[name]:
                out[base + 4 + p] = 1.0
    out[EGO_PATCH_OFFSET:EGO_HELD_OFFSET] = np.fromiter(blocked, dtype=np.float32, count=EGO_PATCH_SIDE ** 2)
    if held_type is not None:
        out[EGO_HELD_OFFSET + TYPE_TO_IDX[held_type]] = 1.0
    if subgoal is not None:
        out[EGO_SUBGOAL_ACTION_OFFSET + INTERACTION_ACTIONS.index(subgoal[0])] = 1.0
        out[EGO_SUBGOAL_TYPE_OFFSET + TYPE_TO_IDX[subgoal[1]]] = 1.0
        goal = nearest.get(subgoal[1])
        if goal is not None:
            out[EGO_GOAL_OFFSET:EGO_MARKOV_SIZE] = (1.0, float(goal.reachable), _cells(goal.ahead, EGO_RANGE),
                                                    _cells(goal.left, EGO_RANGE), float(targeted))
    return out


def patch_offsets() -> list[tuple[int, int]]:
    """Return the patch's (ahead, left) cells in index order: ahead from +2 to -2, then left from +2 to -2."""
    return [(a, b) for a in range(EGO_PATCH, -EGO_PATCH - 1, -1) for b in range(EGO_PATCH, -EGO_PATCH - 1, -1)]


class EgoMemory:
    """What the robot remembers of one episode, in world cells; `encode` turns it into the robot's frame.

    It remembers the cells it stood on and how often, per type the cells where it saw objects of
    that type and the last such object seen (the nearest of its type at the last step one was in
    view), and the last action and whether it failed. The last two let a policy tell a step that
    undoes the one before, or repeats a failure, from a first try: without them a greedy policy can
    swing between two cells, or repeat a failed action, for the rest of the episode.
    """

    def __init__(self) -> None:
        self.visited: dict[tuple[int, int], int] = {}
        self.seen: dict[str, set[tuple[int, int]]] = {}
        self.last_seen: dict[str, tuple[float, float]] = {}
        self.last_action: int | None = None
        self.last_failed = False

    def clear(self) -> None:
        """Forget the episode."""
        self.visited.clear()
        self.seen.clear()
        self.last_seen.clear()
        self.last_action = None
        self.last_failed = False

    def acted(self, action: int, failed: bool) -> None:
        """Remember the action just taken and whether it failed.

        Args:
            action: Its index.
            failed: Whether it failed.
        """
        self.last_action = action
        self.last_failed = failed

    def observe(self, cell: tuple[int, int], seen: Iterable[tuple[str, float, float, float]]) -> None:
        """Remember a step: the robot's cell and the objects in view.

        Args:
            cell: The robot's cell.
            seen: For each visible object (the held one left out): its type, its centre in (fractional)
                world cells, and its distance in metres.
        """
        self.visited[cell] = self.visited.get(cell, 0) + 1
        nearest: dict[str, tuple[float, float, float]] = {}
        for otype, ci, cj, distance in seen:
            self.seen.setdefault(otype, set()).add((_nearest_cell(ci), _nearest_cell(cj)))
            if otype not in nearest or (distance, ci, cj) < nearest[otype]:
                nearest[otype] = (distance, ci, cj)
        for otype, (_, ci, cj) in nearest.items():
            self.last_seen[otype] = (ci, cj)

    def encode(self, cell: tuple[int, int], heading: int, goal_type: str | None) -> np.ndarray:
        """Return the memory part of an ``egocentric`` observation (length ``EGO_SIZE - EGO_MARKOV_SIZE``).

        Args:
            cell: The robot's cell.
            heading: Its heading.
            goal_type: The current sub-goal's type, or None once the task is done.

        Returns:
            A float32 vector: the visited map, the sub-goal-type map (both `MEMORY_SIDE` squared, rows
            from far ahead to far behind, columns from far left to far right), the remembered sub-goal
            object, the last action and its failure, and the visits of ``cell``.
        """
        out = np.zeros(EGO_SIZE - EGO_MARKOV_SIZE, dtype=np.float32)
        side = MEMORY_SIDE ** 2
        self._mark(out, 0, self.visited, cell, heading)
        if goal_type is not None:
            self._mark(out, side, self.seen.get(goal_type, ()), cell, heading)
            last = self.last_seen.get(goal_type)
            if last is not None:
                ahead, left = robot_frame(last[0] - cell[0], last[1] - cell[1], heading)
                out[2 * side:2 * side + 3] = (1.0, _cells(ahead, MEMORY_RANGE), _cells(left, MEMORY_RANGE))
        base = EGO_LAST_ACTION_OFFSET - EGO_MARKOV_SIZE
        if self.last_action is not None:
            out[base + self.last_action] = 1.0
        out[base + len(ACTIONS)] = float(self.last_failed)
        out[-1] = min(self.visited.get(cell, 0), MEMORY_VISITS) / MEMORY_VISITS
        return out

    @staticmethod
    def _mark(out: np.ndarray, base: int, cells: Iterable[tuple[int, int]], cell: tuple[int, int],
              heading: int) -> None:
        half = MEMORY_SIDE // 2
        for i, j in cells:
            ahead, left = robot_frame(i - cell[0], j - cell[1], heading)
            # Block 0 is centred on the robot: cells -1..1 with blocks of 3.
            row = half - min(max(_block(ahead), -half), half)
            col = half - min(max(_block(left), -half), half)
            out[base + row * MEMORY_SIDE + col] = 1.0


def _block(offset: float) -> int:
    return int(np.floor((offset + MEMORY_BLOCK // 2) / MEMORY_BLOCK))


def obs_bounds(mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Return the observation space's ``(low, high)`` of a mode, the same for every kitchen.

    Args:
        mode: One of `OBS_MODES`.

    Returns:
        Two float32 vectors of length `obs_size(mode)`.
    """
    size = obs_size(mode)
    low, high = np.zeros(size, dtype=np.float32), np.ones(size, dtype=np.float32)
    if mode == "egocentric":
        for t in range(N_TYPES):
            base = EGO_TYPES_OFFSET + t * EGO_TYPE_ROW
            low[base + 2:base + 4], high[base + 2:base + 4] = -EGO_RANGE, EGO_RANGE
        low[EGO_GOAL_OFFSET + 2:EGO_GOAL_OFFSET + 4] = -EGO_RANGE
        high[EGO_GOAL_OFFSET + 2:EGO_GOAL_OFFSET + 4] = EGO_RANGE
        low[EGO_LAST_GOAL_OFFSET + 1:EGO_LAST_GOAL_OFFSET + 3] = -MEMORY_RANGE
        high[EGO_LAST_GOAL_OFFSET + 1:EGO_LAST_GOAL_OFFSET + 3] = MEMORY_RANGE
    else:
        low[PAPER_SIZE - 3:PAPER_SIZE] = (-POSITION_BOUND, -POSITION_BOUND, 0.0)
        high[PAPER_SIZE - 3:PAPER_SIZE] = (POSITION_BOUND, POSITION_BOUND, 3.0)
    return low, high


def obs_size(mode: str) -> int:
    """Return the observation length of a mode.

    Args:
        mode: ``paper``, ``goal`` or ``egocentric``.

    Returns:
        The vector length.

    Raises:
        ValueError: If the mode is unknown.
    """
    if mode == "paper":
        return PAPER_SIZE
    if mode == "goal":
        return GOAL_SIZE
    if mode == "egocentric":
        return EGO_SIZE
    raise ValueError(f"Unknown obs_mode: {mode!r} (expected one of {', '.join(OBS_MODES)})")


def encode(
    mode: str,
    visible: Iterable[tuple[str, bool, Mapping[str, bool]]],
    position: tuple[float, float, float],
    heading: int = 0,
    held_type: str | None = None,
    subgoal: tuple[Actions, str] | None = None,
) -> np.ndarray:
    """Encode one observation.

    Args:
        mode: ``paper`` or ``goal``.
        visible: For each visible object: its type, whether it is reachable, and its properties.
        position: The agent's ``[x, y, z]`` in metres.
        heading: Heading index (``goal`` mode).
        held_type: Type of the held object, or None (``goal`` mode).
        subgoal: Current sub-goal action and object type, or None when the task is done (``goal`` mode).

    Returns:
        A float32 vector of length `obs_size(mode)`.
    """
    out = np.zeros(obs_size(mode), dtype=np.float32)
    for otype, reachable, states in visible:
        base = TYPE_TO_IDX[otype] * ROW
        if reachable:
            out[base] = 1.0
        for p, name in IDX_TO_PROPERTY.items():
            if states[name]:
                out[base + 1 + p] = 1.0
    out[PAPER_SIZE - 3:PAPER_SIZE] = position
    if mode == "goal":
        out[HEADING_OFFSET + heading] = 1.0
        if held_type is not None:
            out[HELD_OFFSET + TYPE_TO_IDX[held_type]] = 1.0
        if subgoal is not None:
            out[SUBGOAL_ACTION_OFFSET + INTERACTION_ACTIONS.index(subgoal[0])] = 1.0
            out[SUBGOAL_TYPE_OFFSET + TYPE_TO_IDX[subgoal[1]]] = 1.0
    return out


def decode_visible(obs: np.ndarray) -> dict[str, dict[str, bool]]:
    """Read back which types an observation shows, with their reachable bit and set properties.

    Args:
        obs: An observation in either mode.

    Returns:
        Type name to ``{"reachable": bool, <property>: True, ...}`` for each visible type.
    """
    out: dict[str, dict[str, bool]] = {}
    for t, name in IDX_TO_TYPE.items():
        row = obs[t * ROW:(t + 1) * ROW]
        if row.any():
            entry = {"reachable": bool(row[0])}
            entry.update({IDX_TO_PROPERTY[p]: True for p in range(N_PROPS) if row[1 + p]})
            out[name] = entry
    return out


def index_table(mode: str) -> list[tuple[int, str]]:
    """Return what each index of an observation means, for documentation and debugging.

    Args:
        mode: ``paper``, ``goal`` or ``egocentric``.

    Returns:
        (index, meaning) pairs, one per index, in order.
    """
    if mode == "egocentric":
        return _egocentric_table()
    rows = []
    for t, name in IDX_TO_TYPE.items():
        rows.append((t * ROW, f"{name}: reachable"))
        rows.extend((t * ROW + 1 + p, f"{name}: {prop}") for p, prop in IDX_TO_PROPERTY.items())
    rows.extend((PAPER_SIZE - 3 + k, f"agent {axis} (m)") for k, axis in enumerate("xyz"))
    if mode == "goal":
        rows.extend((HEADING_OFFSET + h, f"heading {90 * h} deg") for h in range(N_HEADINGS))
        rows.extend((HELD_OFFSET + t, f"holding {name}") for t, name in IDX_TO_TYPE.items())
        rows.extend((SUBGOAL_ACTION_OFFSET + k, f"sub-goal action {a.name}") for k, a in enumerate(INTERACTION_ACTIONS))
        rows.extend((SUBGOAL_TYPE_OFFSET + t, f"sub-goal object {name}") for t, name in IDX_TO_TYPE.items())
    return rows


def _egocentric_table() -> list[tuple[int, str]]:
    rows = []
    for t, name in IDX_TO_TYPE.items():
        base = EGO_TYPES_OFFSET + t * EGO_TYPE_ROW
        rows += [(base, f"{name}: one is visible"), (base + 1, f"{name}: the nearest visible is reachable"),
                 (base + 2, f"{name}: nearest visible, cells ahead (clipped to +-8)"),
                 (base + 3, f"{name}: nearest visible, cells left (clipped to +-8)")]
        rows.extend((base + 4 + p, f"{name}: nearest visible has {prop}") for p, prop in IDX_TO_PROPERTY.items())
    rows.extend((EGO_PATCH_OFFSET + k, f"blocked at {a:+d} ahead, {b:+d} left") for k, (a, b) in
                enumerate(patch_offsets()))
    rows.extend((EGO_HELD_OFFSET + t, f"holding {name}") for t, name in IDX_TO_TYPE.items())
    rows.extend((EGO_SUBGOAL_ACTION_OFFSET + k, f"sub-goal action {a.name}") for k, a in enumerate(INTERACTION_ACTIONS))
    rows.extend((EGO_SUBGOAL_TYPE_OFFSET + t, f"sub-goal object {name}") for t, name in IDX_TO_TYPE.items())
    rows += [(EGO_GOAL_OFFSET, "sub-goal object: one is visible"),
             (EGO_GOAL_OFFSET + 1, "sub-goal object: the nearest visible is reachable"),
             (EGO_GOAL_OFFSET + 2, "sub-goal object: nearest visible, cells ahead (clipped to +-8)"),
             (EGO_GOAL_OFFSET + 3, "sub-goal object: nearest visible, cells left (clipped to +-8)"),
             (EGO_GOAL_OFFSET + 4, "sub-goal object: the sub-goal's action would act on one now")]
    half = MEMORY_SIDE // 2
    for base, what in ((EGO_VISITED_OFFSET, "visited this episode"),
                       (EGO_SEEN_OFFSET, "a sub-goal-type object seen this episode")):
        for r in range(MEMORY_SIDE):
            for c in range(MEMORY_SIDE):
                rows.append((base + r * MEMORY_SIDE + c, f"memory: {what}, block {half - r:+d} ahead, {half - c:+d} "
                             f"left (blocks of {MEMORY_BLOCK} cells; the border takes everything beyond)"))
    rows += [(EGO_LAST_GOAL_OFFSET, "memory: a sub-goal-type object seen this episode"),
             (EGO_LAST_GOAL_OFFSET + 1, "memory: last seen sub-goal object, cells ahead (clipped to +-16)"),
             (EGO_LAST_GOAL_OFFSET + 2, "memory: last seen sub-goal object, cells left (clipped to +-16)")]
    rows.extend((EGO_LAST_ACTION_OFFSET + k, f"memory: the last action was {a.name}") for k, a in enumerate(ACTIONS))
    rows += [(EGO_LAST_ACTION_OFFSET + len(ACTIONS), "memory: the last action failed"),
             (EGO_VISITS_OFFSET, f"memory: visits of the robot's cell this episode, over {MEMORY_VISITS} "
              f"(counted up to {MEMORY_VISITS})")]
    return rows


def _nearest_cell(coordinate: float) -> int:
    """The cell nearest a fractional cell coordinate, halves rounded up.

    Not `round`, which rounds halves to even: an object on a half cell would then land a cell
    nearer or farther from the robot depending on where the whole layout sits. Six decimals absorb
    the float noise of a body's pose, so a layout shifted by whole cells bins the same way.
    """
    return math.floor(round(coordinate, 6) + 0.5)
