"""Choosing a start pose: the free floor of a loaded kitchen, and an estimate of each pose's optimum.

The estimate walks the env's pose graph (a move to any of the four neighbouring free cells, keeping
the heading, or a quarter turn) through the sub-goals in order. Sub-goal k is done at a pose where
the interaction's target (the capable, reachable object nearest the view's centre, as the env
chooses it) has the goal's type, in the kitchen as it starts; a pickup with an object already held
costs one drop more. A pickup whose type cannot be seen anywhere at the start (an object inside a
closed door) is taken to be done where the sub-goal before it (opening that door) was. The planner
has the last word: the estimate only picks the start poses worth planning from.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from kitchen_sim.core.actions import Actions
from kitchen_sim.core.cells import Cell, cells_inside, connected_parts
from kitchen_sim.core.mdp import GRID, Pose
from kitchen_sim.core.visibility import HEADING_VECTORS, Percept
from kitchen_sim.core.vocabulary import CAPABILITY_OF
from kitchen_sim.sim.world import KitchenWorld

NEAR_MARGIN = 0.5
"""Metres beyond the reach distance within which a pose is tried as one to act from (the eye can sit
ahead of the cell's centre)."""


def floor_parts(world: KitchenWorld) -> list[frozenset[Cell]]:
    """The free cells of a kitchen's floor, split into the parts the robot can move between.

    Args:
        world: The kitchen, at its start state.

    Returns:
        The connected parts, largest first (ties by their least cell).
    """
    free = [cell for cell in cells_inside(world.manifest["outline"]) if not world.collides(cell)]
    parts = connected_parts(free)
    return sorted(parts, key=lambda p: (-len(p), min(p)))


def _poses_near(world: KitchenWorld, cells: Iterable[Cell], object_type: str) -> list[Pose]:
    """The poses on cells near enough to an object of a type to act on it: the only ones worth a percept."""
    points = [world.objects[i].samples[:, :2] for i in world.object_ids(object_type)]
    if not points:
        return []
    near = np.vstack(points)
    reach = world.reach_distance + NEAR_MARGIN
    return [Pose(i, j, h) for i, j in sorted(cells)
            if np.min(np.hypot(near[:, 0] - i * GRID, near[:, 1] - j * GRID)) <= reach for h in range(4)]


def _target_type(world: KitchenWorld, percept: Percept, action: Actions) -> str | None:
    """The type of the object an interaction acts on from a percept, as the env's ``nearest`` rule picks it."""
    capability = CAPABILITY_OF[action].name
    reachable = set(percept.reachable)
    fits = [s for s in percept.visible if s.object_id in reachable and getattr(world.objects[s.object_id], capability)]
    if not fits:
        return None
    return world.objects[min(fits, key=lambda s: (s.angle, s.distance, s.object_id)).object_id].type


def _spread(cells: frozenset[Cell], seeds: Mapping[Pose, int]) -> dict[Pose, int]:
    """Least seed cost plus moves and turns from every pose to a seed (Dijkstra over the pose graph)."""
    cost = dict(seeds)
    heap = [(c, p) for p, c in sorted(seeds.items())]
    heapq.heapify(heap)
    while heap:
        c, pose = heapq.heappop(heap)
        if c > cost[pose]:
            continue
        i, j, h = pose
        neighbours = [Pose(i, j, (h + 1) % 4), Pose(i, j, (h + 3) % 4)]
        neighbours += [Pose(i + di, j + dj, h) for di, dj in HEADING_VECTORS if (i + di, j + dj) in cells]
        for nxt in neighbours:
            if c + 1 < cost.get(nxt, c + 2):
                cost[nxt] = c + 1
                heapq.heappush(heap, (c + 1, nxt))
    return cost


def estimates(world: KitchenWorld, cells: frozenset[Cell], task: Sequence[tuple[str, str]]) -> dict[Pose, int]:
    """The estimated optimum from every pose on the floor part ``cells``.

    Args:
        world: The kitchen, at its start state.
        cells: One part of its free floor.
        task: The sub-goals, as (action, object type).

    Returns:
        The estimate by pose; poses from which the task looks impossible are left out.
    """
    actions = [Actions[action] for action, _ in task]
    goal_sets: list[set[Pose]] = []
    for k, (action, (_, object_type)) in enumerate(zip(actions, task, strict=True)):
        poses = {p for p in _poses_near(world, cells, object_type)
                 if _target_type(world, world.percept(p), action) == object_type}
        if not poses and k and action is Actions.PickupObject:
            poses = goal_sets[-1]
        goal_sets.append(poses)
    after: dict[Pose, int] | None = None
    for k in reversed(range(len(task))):
        drop = int(actions[k] is Actions.PickupObject and Actions.PickupObject in actions[:k])
        seeds = {p: 1 + drop + (0 if after is None else after[p]) for p in goal_sets[k]
                 if after is None or p in after}
        after = _spread(cells, seeds)
    return after or {}


def out_of_sight(world: KitchenWorld, percept: Percept, types: Iterable[str]) -> bool:
    """Whether no object of the given types is in view.

    Args:
        world: The kitchen.
        percept: A percept of it.
        types: Object types.

    Returns:
        True if none of them is visible.
    """
    wanted = set(types)
    return not any(world.objects[s.object_id].type in wanted for s in percept.visible)
