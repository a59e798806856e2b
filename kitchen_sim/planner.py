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
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from kitchen_sim.actions import ACTIONS, Actions
from kitchen_sim.bodies import GROUP_STATIC
from kitchen_sim.bullet import pybullet
from kitchen_sim.env import KitchenEnv
from kitchen_sim.errors import KitchenSimError
from kitchen_sim.sightlines import RAY_OVERSHOOT
from kitchen_sim.visibility import HEADING_VECTORS
from kitchen_sim.world import Pose

DEFAULT_MAX_STATES = 400_000
State = TypeVar("State", bound=Hashable)
Action = TypeVar("Action")


class PlanningError(KitchenSimError, RuntimeError):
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

    def step(self, key: tuple[Any, ...], action: Actions) -> tuple[tuple[Any, ...], bool, bool]:
        self.env.restore_key(key)
        _, _, terminated, _, info = self.env.step(action)
        self._remember()
        return self.env.state_key, terminated, info["failed"]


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
    start = env.state_key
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

    def successors(key: tuple[Any, ...]) -> Iterator[tuple[Actions, tuple[Any, ...], bool]]:
        for action in ACTIONS:
            nxt, terminated, failed = search.step(key, action)
            if not failed:
                yield action, nxt, terminated

    try:
        actions, keys, expanded = shortest_path(start, successors, bound, max_states)
    except PlanningError as exc:
        raise PlanningError(f"{env.world.name}: {exc}") from None
    # The search ends on the step that reached the goal, so the env is left at the plan's end.
    return Plan(env.world.name, tuple(actions), tuple(KitchenEnv.unpack_key(k)[0] for k in keys), expanded)


def shortest_path(start: State, successors: Callable[[State], Iterator[tuple[Action, State, bool]]],
                  bound: Callable[[State], float], max_states: int) -> tuple[list[Action], list[State], int]:
    """A* with unit action costs: a shortest action sequence from a non-terminal state to a terminal one.

    Ties in the bound go to the state reached first, so with a bound of 0 this is breadth-first
    search. The bound need only be admissible (never above the actions left), not consistent: a
    state reached again by a shorter path is expanded again. A state short of a terminal needs at
    least one action, so the bound is taken as at least 1; then the first terminal reached ends the
    search, since it is one action from the state of least bound-plus-depth, and no state left to
    expand can lead to a terminal sooner.

    Args:
        start: The first state; it must not be terminal.
        successors: Per state, ``(action, next state, whether it is terminal)`` for each action
            that does not fail, in the order to try them.
        bound: A lower bound on the actions left from a non-terminal state (``inf`` if none can lead
            to a terminal).
        max_states: Give up after expanding this many states.

    Returns:
        ``(actions, states, expanded)``: the actions, the states with ``start`` first, and how many
        states were expanded.

    Raises:
        PlanningError: If no terminal state can be reached, or the budget runs out first.
    """
    parents: dict[State, tuple[State, Action] | None] = {start: None}
    depth = {start: 0}
    counter = itertools.count()
    frontier = [(max(bound(start), 1), next(counter), 0, start)]
    expanded = 0
    goal: State | None = None
    while frontier and goal is None:
        f, _, d, key = heapq.heappop(frontier)
        if math.isinf(f):
            break
        if d != depth[key]:
            continue  # reached again by a shorter path since it was queued
        expanded += 1
        if expanded > max_states:
            raise PlanningError(f"no plan found within {max_states} states")
        for action, nxt, terminated in successors(key):
            if depth.get(nxt, math.inf) <= d + 1:
                continue
            parents[nxt] = (key, action)
            depth[nxt] = d + 1
            if terminated:
                goal = nxt
                break
            heapq.heappush(frontier, (d + 1 + max(bound(nxt), 1), next(counter), d + 1, nxt))
    if goal is None:
        raise PlanningError("the task cannot be completed from the start pose")
    actions: list[Action] = []
    states = [goal]
    node = goal
    while (link := parents[node]) is not None:
        node, action = link
        actions.append(action)
        states.append(node)
    actions.reverse()
    states.reverse()
    return actions, states, expanded
