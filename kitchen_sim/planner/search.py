"""The optimal planner: a shortest action sequence that completes a kitchen's whole task.

The search runs over the env's own discrete state space (pose, world signature, sub-goal), through
its real transition function and `get_state`/`set_state`, so the plan is optimal for exactly the
MDP that learners see, distractor interactions included. It is A* with unit action costs: breadth-
first search ordered by an admissible lower bound on the actions left. With ``heuristic=False`` it
is a plain breadth-first search.

The bound. For each object type of the task, its *relaxed goal set* G(t) holds the poses from which
an object of that type, where it starts, is in view and within reach, with static structure the only
thing that can hide it (doors and movable objects are ignored, so they can only hide more). d(p, G)
counts the moves and turns from pose p to the nearest pose of G on the statically free cells (the
floor with doors and movable objects taken away, a superset of every floor the robot can meet), and
gap(A, B) is the least d(p, B) over p in A. For the sub-goals still to do, the bound is

    one action per sub-goal left
    + 1 if the hands are full and a pickup sub-goal comes before any drop sub-goal
    + the fewest moves and turns through the waypoints below, in an order that fits their rules.

Waypoints, and why each is a true lower bound:

- A sub-goal whose type has no movable (pickupable) object is done on an object that never leaves
  its start, so the robot then stands in G(t): a waypoint that comes *after the waypoints of every
  earlier sub-goal*, since sub-goals are completed strictly in order.
- A sub-goal whose type has movable objects, all still at their starts in this state, is done on an
  object either still at its start (the robot stands in G(t)) or moved since; an object moves only
  when it is picked up (a drop settles only the object dropped, and a door swing that would touch
  anything is refused), which it can be only from G(t), since it is still at its start then. Either
  way the robot stands in G(t) at some time *before the sub-goal is done*, but possibly before
  earlier sub-goals are, when the object is picked up as a distractor and carried ahead (drops
  land anywhere). So this waypoint may come anywhere before the waypoints of later sub-goals.
- A sub-goal whose type has a movable object away from its start (or held) gives no waypoint.

Any trajectory visits its waypoints in some order allowed by these rules; between consecutive visits
the robot makes at least gap(A, B) moves and turns, and from its pose at least d(p, first), since
its real moves are a subset of those on the relaxed floor. Interactions are not moves or turns, each
sub-goal is completed by its own interaction, and with full hands a pickup needs a drop first, one
that completes no sub-goal when no drop sub-goal comes before the pickup. The sum is therefore never
above the actions left. (Ordering every waypoint by its sub-goal would not be: with a cup beside the
start, a far switch and a machine beside the switch, "switch, then the cup, then the machine" is
cheaper done by carrying the cup to the machine first.)
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
import os
from collections import deque
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from kitchen_sim.core.actions import ACTIONS, Actions
from kitchen_sim.core.errors import KitchenSimError
from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.visibility import HEADING_VECTORS
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import is_spec_path
from kitchen_sim.sim.bodies import GROUP_STATIC
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.sightlines import RAY_OVERSHOOT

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
        env.reset(options={"start": "fixed"})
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


class _TaskBound:
    """The admissible bound of the module docstring, for any state key of the search.

    Args:
        env: The env being searched, at the kitchen's initial state.
        snapshots: The searcher's world snapshots by signature; each state's signature is in it
            by the time its bound is asked for.
    """

    def __init__(self, env: KitchenEnv, snapshots: dict[int, dict[str, Any]]) -> None:
        world = env.world
        self._task = env.task
        self._snapshots = snapshots
        self._initial = snapshots[world.signature]["bodies"]
        types = sorted({goal.object_type for goal in env.task})
        goal_poses = {t: _relaxed_goal_poses(env, t) for t in types}
        self._distances = {t: _pose_distances(env, goal_poses[t]) for t in types}
        self._gaps = {(a, b): min((self._distances[b].get(p, math.inf) for p in goal_poses[a]), default=math.inf)
                      for a in types for b in types}
        self._movable = {t: tuple(i for i in world.object_ids(t) if world.objects[i].pickupable) for t in types}
        # Whether, from sub-goal k on, a pickup comes before any drop: then full hands must be
        # emptied by a drop that completes no sub-goal.
        self._pickup_first: list[bool] = []
        for k in range(len(self._task)):
            actions = [g.action for g in self._task[k:] if g.action in (Actions.PickupObject, Actions.DropHandObject)]
            self._pickup_first.append(bool(actions) and actions[0] is Actions.PickupObject)
        self._facts: dict[int, tuple[frozenset[str], bool]] = {}
        self._tables: dict[tuple[int, frozenset[str]], dict[tuple[int, int, int], float] | None] = {}

    def __call__(self, key: tuple[int, ...]) -> float:
        """Return the bound on the actions left from a state."""
        signature, subgoal = key[3], key[4]
        remaining = len(self._task) - subgoal
        if not remaining:
            return 0
        moved, held = self._world_facts(signature)
        table = self._walks(subgoal, moved)
        walk = 0 if table is None else table.get(key[:3], math.inf)
        return walk + remaining + (held and self._pickup_first[subgoal])

    def _world_facts(self, signature: int) -> tuple[frozenset[str], bool]:
        """The task's types with a movable object away from its start pose, and whether the hands are full."""
        facts = self._facts.get(signature)
        if facts is None:
            snapshot = self._snapshots[signature]
            bodies = snapshot["bodies"]
            moved = frozenset(t for t, ids in self._movable.items() if any(bodies[i] != self._initial[i] for i in ids))
            facts = self._facts[signature] = (moved, snapshot["held"] is not None)
        return facts

    def _walks(self, subgoal: int, moved: frozenset[str]) -> dict[tuple[int, int, int], float] | None:
        """Per pose, the fewest moves and turns through the waypoints of the sub-goals left (None: no waypoint).

        A sub-goal whose type has no movable object is done at a pose of its relaxed goal set, after
        the sub-goals before it; one whose type has movable objects, all still where they started,
        needs a visit to its set at any time before it is done. Every order of the waypoints that
        fits these rules is tried, over the distances between the sets.
        """
        cached = (subgoal, moved)
        if cached in self._tables:
            return self._tables[cached]
        types = [g.object_type for g in self._task]
        waypoints = tuple(m for m in range(subgoal, len(types)) if types[m] not in moved)
        fixed = {m: not self._movable[types[m]] for m in waypoints}
        before = {m: frozenset(w for w in waypoints if w < m) if fixed[m] else frozenset() for m in waypoints}

        @functools.cache
        def rest(done: frozenset[int], last: int) -> float:
            options = [self._gaps[types[last], types[m]] + rest(done | {m}, m)
                       for m in waypoints if m not in done and before[m] <= done]
            return min(options, default=0)

        table: dict[tuple[int, int, int], float] | None = None
        for first in waypoints:
            if before[first]:
                continue
            after = rest(frozenset({first}), first)
            table = table if table is not None else {}
            for pose, d in self._distances[types[first]].items():
                if d + after < table.get(pose, math.inf):
                    table[pose] = d + after
        self._tables[cached] = table
        return table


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
    bound: Callable[[tuple[int, ...]], float] = _TaskBound(env, search.snapshots) if heuristic else _no_bound

    def successors(key: tuple[Any, ...]) -> Iterator[tuple[Actions, tuple[Any, ...], bool]]:
        for action in ACTIONS:
            nxt, terminated, failed = search.step(key, action)
            if not failed:
                yield action, nxt, terminated

    try:
        actions, keys, expanded = shortest_path(start, successors, bound, max_states)
    except PlanningError as exc:
        scene = env.config.scene
        if is_spec_path(scene):
            # A spec loads with only its outline, task and start checked; a placement problem (furniture
            # walling the goal off, an object inside a body) shows up here first.
            hint = f"`kitchen-sim scene validate {scene}` checks the placements"
            raise PlanningError(f"{scene}: {exc} ({hint})") from None
        raise PlanningError(f"{env.world.name}: {exc}") from None
    # The search ends on the step that reached the goal, so the env is left at the plan's end.
    return Plan(env.world.name, tuple(actions), tuple(KitchenEnv.unpack_key(k)[0] for k in keys), expanded)


def _no_bound(key: tuple[int, ...]) -> float:
    """The zero bound, which makes the search breadth-first."""
    return 0


def shortest_path(start: State, successors: Callable[[State], Iterator[tuple[Action, State, bool]]],
                  bound: Callable[[State], float], max_states: int) -> tuple[list[Action], list[State], int]:
    """A* with unit action costs: a shortest action sequence from a non-terminal state to a terminal one.

    Ties in bound-plus-depth go to the deeper state, then to the state reached first: on a plateau
    of equal estimates the deeper state has more of its way behind it, and with a bound of 0 (where
    every state of a depth has the same estimate) this is breadth-first search. The bound need only
    be admissible (never above the actions left), not consistent: a state reached again by a
    shorter path is expanded again. A state short of a terminal needs at least one action, so the
    bound is taken as at least 1; then the first terminal reached ends the search, since it is one
    action from the state of least bound-plus-depth, and no state left to expand can lead to a
    terminal sooner. Which state of equal estimate goes first does not touch that argument.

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
    frontier = [(max(bound(start), 1), 0, next(counter), 0, start)]
    expanded = 0
    goal: State | None = None
    while frontier and goal is None:
        f, _, _, d, key = heapq.heappop(frontier)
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
            heapq.heappush(frontier, (d + 1 + max(bound(nxt), 1), -d - 1, next(counter), d + 1, nxt))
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
