"""KitchenEnv: the discretising adapter that turns a KitchenWorld into the paper's MDP."""

from __future__ import annotations

import dataclasses
import operator
import os
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium
import numpy as np
from gymnasium import spaces

from kitchen_sim.core.actions import ACTIONS, Actions, to_action
from kitchen_sim.core.mdp import GRID, START_MODES, Pose
from kitchen_sim.core.visibility import HEADING_VECTORS, Percept, Sighting
from kitchen_sim.core.vocabulary import CAPABILITY_OF
from kitchen_sim.env.config import RENDER_MODES, EnvConfig
from kitchen_sim.env.encoding import (
    POSITION_BOUND,
    EgoMemory,
    EgoSighting,
    encode,
    encode_egocentric,
    obs_bounds,
    patch_offsets,
    robot_frame,
    world_offset,
)
from kitchen_sim.sim.cached_world import CachedWorld
from kitchen_sim.sim.camera import camera_frame
from kitchen_sim.sim.world import KitchenWorld, Outcome

__all__ = ["POSITION_BOUND", "KitchenEnv", "SubGoal"]
STATE_VERSION = 1
CACHE_LIMITS = {"transitions": 1_000_000, "observations": 200_000}
"""Each of the env's caches' most entries (see `docs/performance.md`): far above what a long random run fills."""


@dataclass(frozen=True)
class SubGoal:
    """One step of a task: an interaction action on an object of a type.

    Attributes:
        action: The interaction action.
        object_type: The seed object type it must act on.
    """

    action: Actions
    object_type: str

    def __str__(self) -> str:
        """Return ``Action(Type)``."""
        return f"{self.action.name}({self.object_type})"


_Step = tuple[tuple[int, ...], Pose, np.ndarray | None, float, bool, dict[str, Any]]
"""A cached transition: the state key it leads to (which holds the world signature), the pose, and the
observation, reward, termination and info `step` returns (the observation is None in ``egocentric``
mode, whose memory part is made at every step). A plain tuple: it is built on every new
transition and unpacked on every repeated one, and a tuple display costs less than calling a
class's ``__init__``."""


class _View(NamedTuple):
    """What a percept means for the current sub-goal: Figure 1's goal term and the info predicates."""

    shaping: float
    goal_visible: bool
    goal_reachable: bool
    visible: tuple[str, ...]
    reachable: tuple[str, ...]


# Keyed by the action's int: hashing an Enum member runs Python code, an int does not.
_ROTATE = {int(Actions.RotateLeft): 1, int(Actions.RotateRight): -1}
_MOVE_SIGN = {int(Actions.MoveAhead): (1, 0), int(Actions.MoveBack): (-1, 0), int(Actions.MoveRight): (0, -1),
              int(Actions.MoveLeft): (0, 1)}
_DROP = int(Actions.DropHandObject)
_SIGNATURE, _SUBGOAL = 3, 4
"""Where a state key (`KitchenEnv._state_key`) holds the world signature and the sub-goal."""
_NAMES = tuple(a.name for a in ACTIONS)
"""Action names by index: an Enum's ``name`` is a Python-level property."""
def _nearest(fits: list[Sighting]) -> str:
    """The ``nearest`` rule: the object nearest the centre of view, then the closest, then by id."""
    return min(fits, key=lambda s: (s.angle, s.distance, s.object_id)).object_id


_VERB = {Actions.PickupObject: "pick up", Actions.OpenObject: "open", Actions.CloseObject: "close",
         Actions.ToggleObjectOn: "toggle on", Actions.ToggleObjectOff: "toggle off"}


class KitchenEnv(gymnasium.Env):
    """A mobile robot in a physics-backed kitchen, doing a sequence of interactions.

    ## Description
    The robot moves on a 0.25 m grid in 90-degree headings. PyBullet answers collisions, visibility
    ray casts and door swings (see `KitchenWorld`). The task is an ordered list of sub-goals, each an
    interaction action on an object type, such as OpenObject(Fridge) then PickupObject(Apple).

    ## Action Space
    `Discrete(12)`, in the order of `Actions`: MoveAhead, MoveBack, MoveRight, MoveLeft, RotateRight,
    RotateLeft, PickupObject, DropHandObject, OpenObject, CloseObject, ToggleObjectOn, ToggleObjectOff.
    An interaction acts on the reachable object that fits the action and lies nearest the centre of
    view (``interaction_target="nearest"``), or, as in the paper's code, on the goal object when it
    fits and a random fitting object otherwise (``interaction_target="goal"``).

    ## Observation Space
    ``obs_mode="paper"`` (Algorithm 1), length 255 = 18 types x (1 + 13 properties) + 3:

    | index | meaning | range |
    |---|---|---|
    | 14 t | an object of type t (vocabulary order) is visible and reachable | {0, 1} |
    | 14 t + 1 + p | a visible object of type t has property p (vocabulary order) | {0, 1} |
    | 252, 253 | agent x, y in metres | [-100, 100] |
    | 254 | camera height z in metres | 1.2 |

    ``obs_mode="goal"`` appends, length 301:

    | index | meaning | range |
    |---|---|---|
    | 255-258 | heading one-hot: 0, 90, 180, 270 degrees | {0, 1} |
    | 259-276 | type of the held object, one-hot (all zero when the hands are empty) | {0, 1} |
    | 277-282 | current sub-goal's action, one-hot over the six interaction actions | {0, 1} |
    | 283-300 | current sub-goal's object type, one-hot | {0, 1} |

    ``obs_mode="egocentric"``, length 493, has no absolute coordinate or heading (the same along an
    action sequence in two kitchens that differ by a translation of the whole layout):

    | index | meaning | range |
    |---|---|---|
    | 17 t | an object of type t is visible (the held one is not counted) | {0, 1} |
    | 17 t + 1 | the nearest visible one is reachable | {0, 1} |
    | 17 t + 2, 17 t + 3 | its centre's offset in cells ahead and left of the robot, clipped | [-8, 8] |
    | 17 t + 4 + p | it has property p | {0, 1} |
    | 306-330 | blocked (the world's collision answer) at -2..2 cells ahead and left | {0, 1} |
    | 331-348 | type of the held object, one-hot | {0, 1} |
    | 349-354, 355-372 | current sub-goal's action and object type, one-hot | {0, 1} |
    | 373-377 | its nearest visible object: visible, reachable, ahead, left, targeted now | {0, 1}, [-8, 8] |
    | 378-426 | memory: 7 x 7 blocks of 3 x 3 cells around the robot, visited this episode | {0, 1} |
    | 427-475 | memory: the blocks where objects of the sub-goal's type were seen this episode | {0, 1} |
    | 476-478 | memory: a sub-goal object seen this episode; the last one's offset ahead, left | {0, 1}, [-16, 16] |
    | 479-490, 491 | memory: the last action, one-hot (all zero before the first); whether it failed | {0, 1} |
    | 492 | memory: visits of the robot's cell this episode (this step included, up to 4), over 4 | [0, 1] |

    The memory is the episode's (``reset`` clears it): the env caches only the rest (see docs/mdp.md).
    `kitchen_sim.env.encoding.index_table(mode)` lists every index by name.

    ## Rewards
    ``reward="paper"`` (default) is Figure 1 of the paper, checked in this order: -1 if the action
    failed (the state is unchanged); 1 if it completed the current sub-goal; 0.5 if an object of the
    current sub-goal's type is reachable; 0.5 / distance if one is visible; 0 otherwise.

    With a discount of 0.99 and truncation that bootstraps, Figure 1 makes lingering beside the goal
    (0.5 a step, worth up to 50) better than completing it (1), so the return-optimal policy never
    finishes. ``reward="potential"`` keeps Figure 1's terms but uses its goal terms as a potential
    (Ng et al., 1999): ``r = task + gamma * phi(s') - phi(s)``, where ``task`` is -1 for a failure and
    1 for a completed sub-goal, ``phi`` is Figure 1's 0.5 / 0.5-over-distance / 0 term, and
    ``phi = 0`` once the task is done. The optimal policy is then the shortest completion, the
    planner's. ``gamma`` should match the learner's discount.

    ## Starting State
    The kitchen's start pose from its spec, with every object as the spec places it. ``reset`` with
    ``options={"start": "random"}`` starts from a random reachable cell and heading instead, drawn
    from the seeded generator; ``start="random"`` at construction makes that the default of every
    ``reset`` without a ``start`` option (for learners such as SB3 that never pass options).
    ``options={"subgoal": k}`` starts at sub-goal ``k`` with the earlier sub-goals already done (each
    by its own action, e.g. the fridge door opened), for curricula.

    ## Episode End
    Termination when the last sub-goal is completed. Truncation after 100 actions, through
    ``max_episode_steps=100`` at registration.

    ## Arguments
    ``scene`` (bundled name, spec path or scene directory), ``obs_mode`` (``paper`` | ``goal`` | ``egocentric``),
    ``interaction_target`` (``nearest`` | ``goal``), ``fov`` (degrees, 90), ``visibility_distance``
    (m, 2.0), ``reach_distance`` (m, 1.5, at least 1), ``cache`` (True), ``task`` (a list of (action, type)
    pairs overriding the spec's task), ``reward`` (``paper`` | ``potential``), ``gamma`` (0.99, for
    the potential), ``start`` (``fixed`` | ``random``, the default start of ``reset``), ``render_mode``
    (None | ``rgb_array``). They are checked, and kept as ``env.config``, by `EnvConfig`;
    ``KitchenEnv.from_config(config)`` builds an env from one.

    ## Version History
    * v0: initial release.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(
        self,
        scene: str | os.PathLike[str] = "grab-apple",
        *,
        obs_mode: str = "paper",
        interaction_target: str = "nearest",
        fov: float = 90.0,
        visibility_distance: float = 2.0,
        reach_distance: float = 1.5,
        cache: bool = True,
        task: list[tuple[str, str]] | None = None,
        reward: str = "paper",
        gamma: float = 0.99,
        start: str = "fixed",
        render_mode: str | None = None,
    ) -> None:
        self.config = config = EnvConfig(scene, obs_mode, interaction_target, fov, visibility_distance,
                                         reach_distance, None if task is None else tuple(map(tuple, task)), reward,
                                         gamma, start, cache, render_mode)
        self.start = config.start
        self.reward_mode = config.reward
        self.gamma = config.gamma
        self.obs_mode = config.obs_mode
        self.world = (CachedWorld if config.cache else KitchenWorld)(
            config.scene, fov=config.fov, visibility_distance=config.visibility_distance,
            reach_distance=config.reach_distance)
        self.interaction_target = config.interaction_target
        self.cache = config.cache
        # Only the deterministic target rule has transitions that can be replayed from a table.
        self._replayable = config.cache and config.interaction_target == "nearest"
        self.render_mode = config.render_mode
        raw_task = config.task or [(g["action"], g["object"]) for g in self.world.manifest["task"]]
        self._task: tuple[SubGoal, ...] = tuple(SubGoal(to_action(a), t) for a, t in raw_task)
        for k, goal in enumerate(self.task):
            ids = self.world.object_ids(goal.object_type)
            if not ids:
                raise ValueError(f"{self.world.name}: the task needs a {goal.object_type}, and the kitchen has none")
            capability = CAPABILITY_OF[goal.action].name
            if not any(self.world.objects[i].can(goal.action) for i in ids):
                raise ValueError(f"task[{k}]: {goal} needs a {capability} {goal.object_type}, and no "
                                 f"{goal.object_type} in {self.world.name} is {capability}")
        self.action_space = spaces.Discrete(len(ACTIONS))
        # One bound for every kitchen, so vector envs and multi-task learners can mix kitchens.
        low, high = obs_bounds(config.obs_mode)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._subgoal = 0
        # In the world's caches, so that `KitchenWorld.invalidate_caches` clears them with its own.
        caches = self.world.caches
        self._subgoal_signatures = caches.new("subgoal_starts", len(self._task))
        # Transitions, by state key and action: a repeated visit replays one (`_replay`).
        self._steps = caches.new("transitions", CACHE_LIMITS["transitions"]) if self._replayable else None
        # Observations, under a percept's token (`CachedWorld`), the switches and the sub-goal; in
        # egocentric mode only the part that is a function of the state, under the state key.
        self._obs = caches.new("observations", CACHE_LIMITS["observations"]) if config.cache else None
        # The egocentric mode's episode memory: not a function of the state, so never cached.
        self._memory = EgoMemory() if self.obs_mode == "egocentric" else None
        self._last_view: tuple[Percept | None, int, _View | None] = (None, -1, None)
        self._sync()

    @classmethod
    def from_config(cls, config: EnvConfig) -> KitchenEnv:
        """Make the env a config describes (``KitchenEnv.from_config(env.config)`` makes its twin).

        Args:
            config: The config.

        Returns:
            The env.
        """
        return cls(**{f.name: getattr(config, f.name) for f in dataclasses.fields(config)})

    # -- state ---------------------------------------------------------------------------------

    def _sync(self) -> None:
        """Take the world's state as the env's."""
        world = self.world
        self._key = self._state_key()
        # The pose object itself: `step` notices a world moved by anything but this env by identity.
        self._at = world.pose

    def restore_key(self, key: tuple[int, ...]) -> None:
        """Return to a state seen before, by its state key: the planner's fast `set_state`.

        Args:
            key: A state key this env built (`unpack_key`).

        Raises:
            KeyError: If the world never had the key's signature.
        """
        pose, signature, subgoal = self.unpack_key(key)
        self.world.restore(signature, pose)
        self._subgoal = subgoal
        self._sync()

    def _state_key(self) -> tuple[int, ...]:
        # Flat ints: the garbage collector stops tracking a plain tuple of ints (not one holding a Pose),
        # and the transition table holds one per transition.
        i, j, heading = self.world.pose
        return (i, j, heading, self.world.signature, self._subgoal)

    @staticmethod
    def unpack_key(key: tuple[int, ...]) -> tuple[Pose, int, int]:
        """Split a state key (the table's, and the planner's) into pose, world signature and sub-goal.

        Args:
            key: A key as the env builds it.

        Returns:
            ``(pose, signature, subgoal)``.
        """
        i, j, heading, signature, subgoal = key
        return Pose(i, j, heading), signature, subgoal

    def get_state(self) -> dict[str, Any]:
        """Return a JSON-serialisable snapshot: the world's, plus the task's progress.

        Returns:
            ``{"version", "world", "subgoal"}``.
        """
        return {"version": STATE_VERSION, "world": self.world.get_state(), "subgoal": self._subgoal}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a snapshot from `get_state`; the same observations follow.

        Args:
            state: The snapshot.

        Raises:
            ValueError: If the snapshot is from another version or kitchen, or malformed or at odds
                with itself (`kitchen_sim.sim.snapshots`); the env is then left as it was.
        """
        if not isinstance(state, dict) or state.get("version") != STATE_VERSION:
            found = state.get("version") if isinstance(state, dict) else state
            raise ValueError(f"unsupported env snapshot version: {found!r}")
        subgoal = state.get("subgoal")
        if not isinstance(subgoal, int) or not 0 <= subgoal <= len(self.task):
            raise ValueError(f"snapshot sub-goal {subgoal!r} does not fit a task of {len(self.task)} sub-goals")
        self.world.set_state(state["world"])
        self._subgoal = subgoal
        self._sync()

    @property
    def task(self) -> tuple[SubGoal, ...]:
        """The sub-goals, in order; fixed at construction, since cached transitions depend on it."""
        return self._task

    @property
    def state_key(self) -> tuple[int, ...]:
        """The current state's key: pose, world signature and sub-goal (`unpack_key`); equal keys, equal states."""
        return self._key

    @property
    def subgoal(self) -> int:
        """How many sub-goals are done: the index of the current one."""
        return self._subgoal

    @property
    def current_subgoal(self) -> SubGoal | None:
        """The sub-goal being worked on, or None when the task is complete."""
        return self._task[self._subgoal] if self._subgoal < len(self._task) else None

    # -- gymnasium API -------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode.

        Args:
            seed: Seeds the generator behind random starts and the ``goal`` target rule.
            options: ``{"start": "fixed" | "random", "subgoal": k}``; ``start`` defaults to the
                constructor's ``start``; ``subgoal`` (default 0) starts at sub-goal ``k`` with the
                effects of sub-goals ``0..k-1`` applied (a training curriculum).

        Returns:
            The first observation and info.
        """
        super().reset(seed=seed)
        start = (options or {}).get("start", self.start)
        if start not in START_MODES:
            raise ValueError(f"Unknown start option: {start!r} (expected one of {START_MODES})")
        subgoal = (options or {}).get("subgoal", 0)
        if not isinstance(subgoal, int) or isinstance(subgoal, bool) or not 0 <= subgoal < len(self.task):
            raise ValueError(f"subgoal option {subgoal!r} does not fit a task of {len(self.task)} sub-goals")
        self.world.reset()
        if subgoal:
            self.world.restore(self._subgoal_signature(subgoal), self.world.start_pose)
        if start == "random":
            cells = sorted(self.world.reachable_cells())
            i, j = cells[int(self.np_random.integers(len(cells)))]
            self.world.pose = Pose(i, j, int(self.np_random.integers(4)))
        self._subgoal = subgoal
        self._sync()
        percept = self.world.percept()
        info = self._info(percept, Outcome(True), None, False)
        if self._memory is not None:
            self._memory.clear()
        return self._observe(percept).copy(), info

    def _subgoal_signature(self, k: int) -> int:
        """Return the world signature once sub-goals ``0..k-1`` are done (cached).

        Each is done by its own action, from the first pose (in sorted cell and heading order) where it
        succeeds on an object of its type.
        """
        known = self._subgoal_signatures.get(k)
        if known is not None:
            return known
        signature = self._subgoal_signature(k - 1) if k > 1 else self.world.signature
        world = self.world
        world.restore(signature, world.start_pose)
        self._subgoal = k - 1
        goal = self.task[k - 1]
        ids = set(world.object_ids(goal.object_type))
        done = False
        for i, j in sorted(world.reachable_cells()):
            for heading in range(4):
                pose = Pose(i, j, heading)
                if not ids & set(world.percept(pose).reachable):
                    continue
                world.restore(signature, pose)
                outcome = self._act(int(goal.action))
                if outcome.ok and self._fits_goal(outcome.target, goal):
                    done = True
                    break
                world.restore(signature, pose)
            if done:
                break
        if not done:
            raise ValueError(f"{world.name}: sub-goal {k - 1} ({goal}) cannot be done from any reachable pose")
        return self._subgoal_signatures.put(k, world.signature)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Take one action.

        Args:
            action: An `Actions` member or its index.

        Returns:
            ``(obs, reward, terminated, truncated, info)``.

        Raises:
            ValueError: For an unknown action.
        """
        try:
            index = operator.index(action)
        except TypeError:
            index = int(to_action(action))
        if not 0 <= index < len(ACTIONS):
            raise ValueError(f"Unknown action: {action}")
        world = self.world
        if world.pose is not self._at or world.signature != self._key[_SIGNATURE]:
            # The world was changed by other means than this env's steps (its `set_state`, say).
            self._sync()
        # Keys hold the plain int: hashing an Enum member runs Python code, an int does not.
        key = (self._key, index)
        if self._steps is not None:
            hit = self._steps.get(key)
            if hit is not None:
                return self._replay(hit, index)
        a = ACTIONS[index]
        before = self._shaping(self.world.percept()) if self.reward_mode == "potential" else 0.0
        outcome = self._act(index)
        done = False
        completed = False
        goal = self.current_subgoal
        if outcome.ok and goal is not None and a is goal.action and self._fits_goal(outcome.target, goal):
            completed = True
            self._subgoal += 1
            done = self._subgoal == len(self.task)
        percept = self.world.percept()
        reward = self._reward(outcome, completed, percept, before)
        info = self._info(percept, outcome, a, completed)
        if self._memory is not None:
            self._memory.acted(index, not outcome.ok)
        obs = self._observe(percept)
        self._key = self._state_key()
        self._at = world.pose
        if self._steps is not None:
            self._steps.put(key, (self._key, self.world.pose, None if self._memory is not None else obs, reward,
                                  done, info))
        return obs.copy(), reward, done, False, dict(info)

    def _replay(self, transition: _Step, index: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Take a cached transition of action ``index``: the world goes where it led; return what `step` returned."""
        after, pose, obs, reward, terminated, info = transition
        world = self.world
        if after[_SIGNATURE] == world.signature:
            world.pose = pose
        else:
            world.restore(after[_SIGNATURE], pose)
        self._subgoal = after[_SUBGOAL]
        self._key = after
        self._at = pose
        if obs is None:
            # Egocentric: the memory part is this episode's, so the observation is made anew.
            assert self._memory is not None
            self._memory.acted(index, bool(info["failed"]))
            obs = self._observe(None)
        return obs.copy(), reward, terminated, False, dict(info)

    def _fits_goal(self, target: str | None, goal: SubGoal) -> bool:
        return target is not None and self.world.objects[target].type == goal.object_type

    def _act(self, index: int) -> Outcome:
        world = self.world
        turn = _ROTATE.get(index)
        if turn is not None:
            return world.rotate(turn)
        sign = _MOVE_SIGN.get(index)
        if sign is not None:
            ahead, left = sign
            fx, fy = HEADING_VECTORS[world.pose.heading]
            return world.move(ahead * fx - left * fy, ahead * fy + left * fx)
        if index == _DROP:
            return world.drop()
        a = ACTIONS[index]
        target = self._choose_target(a, world.percept())
        if target is None:
            return Outcome(False, f"nothing reachable to {_VERB[a]}")
        if a is Actions.PickupObject:
            return world.pickup(target)
        if a in (Actions.OpenObject, Actions.CloseObject):
            return world.set_door(target, a is Actions.OpenObject)
        return world.toggle(target, a is Actions.ToggleObjectOn)

    def _fitting(self, a: Actions, percept: Percept) -> list[Sighting]:
        """The reachable objects, but the held one, that an interaction can act on, in view order."""
        world = self.world
        reachable = set(percept.reachable)
        return [s for s in percept.visible
                if s.object_id in reachable and s.object_id != world.held and world.objects[s.object_id].can(a)]

    def _choose_target(self, a: Actions, percept: Percept) -> str | None:
        fits = self._fitting(a, percept)
        if not fits:
            return None
        if self.interaction_target == "goal":
            goal = self.current_subgoal
            for s in fits:
                if goal is not None and self.world.objects[s.object_id].type == goal.object_type:
                    return s.object_id
            return fits[int(self.np_random.integers(len(fits)))].object_id
        return _nearest(fits)

    def _nearest_target(self, a: Actions, percept: Percept) -> str | None:
        """The object the ``nearest`` rule would act on (with either rule: no random draw)."""
        fits = self._fitting(a, percept)
        return _nearest(fits) if fits else None

    def _reward(self, outcome: Outcome, completed: bool, percept: Percept, before: float) -> float:
        if self.reward_mode == "potential":
            task = -1.0 if not outcome.ok else (1.0 if completed else 0.0)
            after = 0.0 if self.current_subgoal is None else self._shaping(percept)
            return task + self.gamma * after - before
        if not outcome.ok:
            return -1.0
        if completed:
            return 1.0
        return self._shaping(percept)

    def _shaping(self, percept: Percept) -> float:
        """Figure 1's goal terms: 0.5 if a goal object is reachable, 0.5 / distance if one is visible, else 0."""
        return self._view(percept).shaping

    def _view(self, percept: Percept) -> _View:
        """Return what the percept means for the current sub-goal."""
        last = self._last_view
        # One step asks twice (reward, info) about the same percept.
        if last[0] is percept and last[1] == self._subgoal:
            return last[2]
        goal = self.current_subgoal
        ids = set(self.world.object_ids(goal.object_type)) if goal else set()
        distances = [s.distance for s in percept.visible if s.object_id in ids]
        reachable = bool(ids & set(percept.reachable))
        # With no sub-goal left, ids is empty, so both terms are off.
        shaping = 0.5 if reachable else 0.5 / max(min(distances), 1e-6) if distances else 0.0
        view = _View(shaping, bool(distances), reachable, tuple(s.object_id for s in percept.visible),
                     percept.reachable)
        self._last_view = (percept, self._subgoal, view)
        return view

    def _info(self, percept: Percept, outcome: Outcome, a: Actions | None, completed: bool) -> dict[str, Any]:
        view = self._view(percept)
        pose = self.world.pose
        return {
            "success": self._subgoal == len(self.task),
            "failed": not outcome.ok,
            "fail_reason": outcome.reason or None,  # null on success, as in episode files
            "action": _NAMES[a] if a is not None else None,
            "target": outcome.target,
            "subgoal_completed": completed,
            "subgoal": self._subgoal,
            "goal_visible": view.goal_visible,
            "goal_reachable": view.goal_reachable,
            "pose": (pose.i, pose.j, pose.heading),
            "held": self.world.held,
            "visible": view.visible,
            "reachable": view.reachable,
        }

    def _observe(self, percept: Percept | None) -> np.ndarray:
        if self._memory is not None:
            return self._observe_egocentric(percept)
        assert percept is not None
        # The token stands for the pose, the doors, the held object and the bodies in view; with the
        # switches and the sub-goal that is everything an observation shows.
        key = (percept.token, self.world.switches, self._subgoal)
        if self._obs is not None:
            hit = self._obs.get(key)
            if hit is not None:
                return hit
        world = self.world
        reachable = set(percept.reachable)
        visible = [(world.objects[s.object_id].type, s.object_id in reachable, world.objects[s.object_id].states)
                   for s in percept.visible]
        pose = world.pose
        x, y = world.cell_xy(pose.cell)
        goal = self.current_subgoal
        held = world.objects[world.held].type if world.held else None
        obs = encode(self.obs_mode, visible, (x, y, world.camera.height), pose.heading, held,
                     (goal.action, goal.object_type) if goal else None)
        obs.flags.writeable = False
        if self._obs is not None:
            self._obs.put(key, obs)
        return obs

    def _observe_egocentric(self, percept: Percept | None) -> np.ndarray:
        """The egocentric observation: its Markov part (cached under the state key), then the memory's."""
        assert self._memory is not None
        world = self.world
        pose = world.pose
        goal = self.current_subgoal
        # The state key holds everything the Markov part shows, collisions included (the world signature
        # covers every body, also those out of view).
        key = ("egocentric", pose.i, pose.j, pose.heading, world.signature, self._subgoal)
        hit = self._obs.get(key) if self._obs is not None else None
        if hit is None:
            percept = percept if percept is not None else world.percept()
            reachable = set(percept.reachable)
            seen = []
            sightings = []
            for s in percept.visible:
                if s.object_id == world.held:
                    continue
                obj = world.objects[s.object_id]
                ci, cj = float(obj.center[0]) / GRID, float(obj.center[1]) / GRID
                ahead, left = robot_frame(ci - pose.i, cj - pose.j, pose.heading)
                seen.append((obj.type, ci, cj, s.distance))
                sightings.append(EgoSighting(obj.type, s.object_id in reachable, obj.states, ahead, left, s.distance))
            blocked = [world.collides((pose.i + di, pose.j + dj))
                       for di, dj in (world_offset(a, b, pose.heading) for a, b in patch_offsets())]
            held = world.objects[world.held].type if world.held else None
            target = self._nearest_target(goal.action, percept) if goal else None
            targeted = target is not None and world.objects[target].type == goal.object_type
            markov = encode_egocentric(sightings, blocked, held, (goal.action, goal.object_type) if goal else None,
                                       targeted)
            hit = (markov, tuple(seen))
            if self._obs is not None:
                self._obs.put(key, hit)
        markov, seen = hit
        self._memory.observe(pose.cell, seen)
        memory = self._memory.encode(pose.cell, pose.heading, goal.object_type if goal else None)
        return np.concatenate((markov, memory))

    def render(self) -> np.ndarray | None:
        """Return the robot camera's view as an RGB array (``render_mode="rgb_array"``).

        Returns:
            An (H, W, 3) uint8 image, or None without a render mode.
        """
        if self.render_mode != "rgb_array":
            return None
        return camera_frame(self.world)

    def close(self) -> None:
        """Release the physics client."""
        self.world.close()
