"""The optimal planner: a shortest action sequence that completes a kitchen's whole task.

The search runs over the env's own discrete state space (pose, world signature, sub-goal), through
its real transition function and `get_state`/`set_state`, so the plan is optimal for exactly the
MDP that learners see, distractor interactions included. It is A* with unit action costs, which is
breadth-first search ordered by an admissible lower bound: the number of moves and turns to reach a
pose from which the current sub-goal's object could be in reach if nothing movable were in the way,
plus one action per remaining sub-goal. With ``heuristic=False`` it is a plain breadth-first search.
"""

from __future__ import annotations

import heapq
import itertools
import math
import os
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from kitchen_sim.actions import ACTIONS, Actions
from kitchen_sim.bodies import GROUP_STATIC
from kitchen_sim.bullet import pybullet
from kitchen_sim.env import KitchenEnv
from kitchen_sim.sightlines import RAY_OVERSHOOT
from kitchen_sim.visibility import HEADING_VECTORS
from kitchen_sim.world import Pose

DEFAULT_MAX_STATES = 400_000


class PlanningError(RuntimeError):
    """The task cannot be completed, or the search exceeded its state budget."""


@dataclass(frozen=True)
class Plan:
    """A shortest plan.

    Attributes:
        kitchen: The kitchen's name.
        actions: The actions, in order.
        poses: The pose after each action, with the start pose first.
        expanded: How many states the search expanded.
    """

    kitchen: str
    actions: tuple[Actions, ...]
    poses: tuple[Pose, ...]
    expanded: int

    @property
    def length(self) -> int:
        """The number of actions."""
        return len(self.actions)

    def to_json(self) -> dict[str, Any]:
        """Return ``{"kitchen", "actions", "length", "expanded"}``."""
        return {"kitchen": self.kitchen, "actions": [a.name for a in self.actions], "length": self.length,
                "expanded": self.expanded}


class _Searcher:
    """Drives a KitchenEnv to arbitrary states, cheaply when only the pose differs."""

    def __init__(self, env: KitchenEnv) -> None:
        self.env = env
        self.snapshots: dict[int, dict[str, Any]] = {}
        env.reset()
        self._remember()

    def _remember(self) -> None:
        sig = self.env.world.signature
        if sig not in self.snapshots:
            self.snapshots[sig] = self.env.world.get_state()

    def goto(self, key: tuple[Any, ...]) -> None:
        pose, sig, subgoal = KitchenEnv.unpack_key(key)
        env = self.env
        env.world.restore(sig, pose)
        env.subgoal = subgoal
        env._key = key

    def step(self, key: tuple[Any, ...], action: Actions) -> tuple[tuple[Any, ...], bool, bool]:
        self.goto(key)
        _, _, terminated, _, info = self.env.step(action)
        self._remember()
        return self.env._key, terminated, info["failed"]


def _relaxed_goal_poses(env: KitchenEnv, object_type: str) -> set[Pose]:
    """Poses from which an object of a type is in range, in view, and not hidden by static structure."""
    world = env.world
    ids = world.object_ids(object_type)
    points = np.vstack([world.objects[i].samples for i in ids])
    owners = [world.objects[i].uid for i in ids for _ in range(len(world.objects[i].samples))]
    poses = set()
    for cell in world.flood_fill(world.collides_static):
        for heading in range(4):
            pose = Pose(cell[0], cell[1], heading)
            eye = world.eye(pose)
            mask, dist = world.camera.in_view(eye, heading, points)
            mask &= dist <= world.reach_distance
            index = np.flatnonzero(mask)
            if not index.size:
                continue
            ahead = eye + (points[index] - eye) * (1.0 + RAY_OVERSHOOT / dist[index, None])
            rays = pybullet.rayTestBatch([eye.tolist()] * len(index), ahead.tolist(),
                                         collisionFilterMask=GROUP_STATIC, physicsClientId=world.client)
            # Movable things (doors, small objects) are ignored, so a ray that reaches nothing static
            # before the target's sample point counts as clear.
            for k, ray in zip(index, rays, strict=True):
                if ray[0] == owners[k] or ray[0] < 0 or ray[2] >= 1.0 / (1.0 + RAY_OVERSHOOT / dist[k]) - 1e-6:
                    poses.add(pose)
                    break
    return poses


def _pose_distances(env: KitchenEnv, targets: set[Pose]) -> dict[Pose, int]:
    """Moves-and-turns distance from every pose to the nearest target pose, over the statically free cells."""
    cells = env.world.flood_fill(env.world.collides_static)
    dist: dict[Pose, int] = {p: 0 for p in targets}
    queue = deque(targets)
    while queue:
        pose = queue.popleft()
        d = dist[pose] + 1
        neighbours = [Pose(pose.i, pose.j, (pose.heading + t) % 4) for t in (1, 3)]
        for di, dj in HEADING_VECTORS:
            if (pose.i + di, pose.j + dj) in cells:
                neighbours.append(Pose(pose.i + di, pose.j + dj, pose.heading))
        for nxt in neighbours:
            if nxt not in dist:
                dist[nxt] = d
                queue.append(nxt)
    return dist


def plan(
    kitchen: str | os.PathLike[str] | KitchenEnv,
    *,
    heuristic: bool = True,
    max_states: int = DEFAULT_MAX_STATES,
) -> Plan:
    """Find a shortest action sequence that completes a kitchen's whole task.

    Args:
        kitchen: A kitchen name or spec path, or a `KitchenEnv` (its state is left at the plan's end).
        heuristic: Order the search by the admissible bound (A*); False gives plain breadth-first search.
        max_states: Give up after expanding this many states.

    Returns:
        The plan.

    Raises:
        PlanningError: If no plan exists within the state budget.
    """
    env = kitchen if isinstance(kitchen, KitchenEnv) else KitchenEnv(kitchen)
    if env.interaction_target != "nearest":
        raise ValueError("the planner needs interaction_target='nearest', whose transitions are deterministic")
    search = _Searcher(env)
    start = env._key
    if heuristic:
        bounds = [_pose_distances(env, _relaxed_goal_poses(env, g.object_type)) for g in env.task]
        initial = search.snapshots[KitchenEnv.unpack_key(start)[1]]["bodies"]
        moved: dict[tuple[int, int], bool] = {}

    def goal_moved(sig: int, subgoal: int) -> bool:
        """Whether the sub-goal's objects left their start poses, which voids the distance bound."""
        if (sig, subgoal) not in moved:
            bodies = search.snapshots[sig]["bodies"]
            ids = env.world.object_ids(env.task[subgoal].object_type)
            moved[(sig, subgoal)] = any(bodies[i] != initial[i] for i in ids if i in bodies)
        return moved[(sig, subgoal)]
    parents: dict[tuple[Any, ...], tuple[tuple[Any, ...], Actions] | None] = {start: None}
    depth = {start: 0}
    counter = itertools.count()

    def bound(key: tuple[Any, ...]) -> float:
        if not heuristic:
            return 0
        pose, sig, subgoal = KitchenEnv.unpack_key(key)
        remaining = len(env.task) - subgoal
        if not remaining:
            return 0
        if goal_moved(sig, subgoal):
            return remaining
        return bounds[subgoal].get(pose, math.inf) + remaining

    frontier = [(bound(start), next(counter), start)]
    expanded = 0
    goal: tuple[Any, ...] | None = None
    while frontier and goal is None:
        f, _, key = heapq.heappop(frontier)
        if math.isinf(f):
            break
        expanded += 1
        if expanded > max_states:
            raise PlanningError(f"{env.world.name}: no plan found within {max_states} states")
        for action in ACTIONS:
            nxt, terminated, failed = search.step(key, action)
            if failed or nxt in parents:
                continue
            parents[nxt] = (key, action)
            depth[nxt] = depth[key] + 1
            if terminated:
                goal = nxt
                break
            heapq.heappush(frontier, (depth[nxt] + bound(nxt), next(counter), nxt))
    if goal is None:
        raise PlanningError(f"{env.world.name}: the task cannot be completed from the start pose")
    actions: list[Actions] = []
    keys = [goal]
    node = goal
    while parents[node] is not None:
        node, action = parents[node]  # type: ignore[misc]
        actions.append(action)
        keys.append(node)
    actions.reverse()
    keys.reverse()
    return Plan(env.world.name, tuple(actions), tuple(KitchenEnv.unpack_key(k)[0] for k in keys), expanded)
