"""`EnvConfig`: everything a `KitchenEnv` is built from, as one value that checks itself and serialises.

Recording, replay, the planner's plan store and the learner all describe an env by this one value,
so none of them can drop a field the others keep (a task override, say, which the episode header
once stored but the replayed env ignored).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from kitchen_sim.core.actions import INTERACTION_ACTIONS, to_action
from kitchen_sim.core.mdp import OBS_MODES, REWARD_MODES, START_MODES, TARGET_RULES, valid_gamma

MIN_REACH = 1.0
"""Metres: the shortest reach for which Figure 1's reachable term (0.5) pays at least its visible term (0.5 / d)."""
RENDER_MODES = ("rgb_array",)
"""The render modes `KitchenEnv.render` supports."""

Task = tuple[tuple[str, str], ...]
"""A task as ``((action name, object type), ...)``, such as ``(("PickupObject", "Apple"),)``."""


@dataclass(frozen=True)
class EnvConfig:
    """The arguments of a `KitchenEnv`, checked when made.

    Attributes:
        scene: A bundled kitchen name, a spec path or a compiled scene directory.
        obs_mode: One of `OBS_MODES`: Algorithm 1's vector, or that plus heading, held type and sub-goal.
        interaction_target: One of `TARGET_RULES`: which reachable object an interaction acts on.
        fov: The camera's horizontal field of view, degrees.
        visibility_distance: Metres within which an object can be seen.
        reach_distance: Metres within which a seen object can be acted on; at least `MIN_REACH`.
        task: Sub-goals replacing the kitchen's own task, or None for the kitchen's.
        reward: One of `REWARD_MODES`: Figure 1's reward, or its terms as a potential.
        gamma: The potential's discount, in (0, 1].
        start: One of `START_MODES`: where a ``reset`` without a ``start`` option starts.
        cache: Whether the world and env remember physics answers and transitions (the same MDP
            either way; off to measure the raw cost).
        render_mode: None, or ``"rgb_array"`` for `KitchenEnv.render`.
    """

    scene: str = "grab-apple"
    obs_mode: str = "paper"
    interaction_target: str = "nearest"
    fov: float = 90.0
    visibility_distance: float = 2.0
    reach_distance: float = 1.5
    task: Task | None = None
    reward: str = "paper"
    gamma: float = 0.99
    start: str = "fixed"
    cache: bool = True
    render_mode: str | None = None

    TRANSITION_FIELDS = ("fov", "visibility_distance", "reach_distance", "interaction_target")
    """The fields besides the scene and the task that change the env's transitions (and so its plans)."""
    RUNTIME_FIELDS = ("cache", "render_mode")
    """The fields that change how the env computes or shows its answers, never the answers."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "scene", os.fspath(self.scene))
        if self.task is not None:
            object.__setattr__(self, "task", _task(self.task))
        _choice("obs_mode", self.obs_mode, OBS_MODES)
        _choice("interaction_target", self.interaction_target, TARGET_RULES)
        _choice("reward", self.reward, REWARD_MODES)
        _choice("start", self.start, START_MODES)
        if self.render_mode is not None:
            _choice("render_mode", self.render_mode, RENDER_MODES)
        for name in ("fov", "visibility_distance", "reach_distance", "gamma"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{name}: expected a number, got {value!r}")
        if not 0 < self.fov < 180:
            raise ValueError(f"fov: expected degrees in (0, 180), got {self.fov}")
        if self.visibility_distance <= 0:
            raise ValueError(f"visibility_distance: expected a positive distance, got {self.visibility_distance}")
        if self.reach_distance < MIN_REACH:
            # Figure 1 pays 0.5 for a reachable goal and 0.5 / distance for one only seen: a shorter
            # reach would pay more for seeing the goal out of reach than for reaching it.
            raise ValueError(f"reach_distance must be at least {MIN_REACH} m, got {self.reach_distance}")
        if not valid_gamma(self.gamma):
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma}")
        if not isinstance(self.cache, bool):
            raise ValueError(f"cache: expected true or false, got {self.cache!r}")

    def replace(self, **changes: Any) -> EnvConfig:
        """Return a copy with some fields changed, checked again.

        Args:
            **changes: Field values.

        Returns:
            The new config.
        """
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Return the config as JSON-ready data (the task as lists), which `from_dict` reads back.

        Returns:
            One entry per field.
        """
        data = dataclasses.asdict(self)
        data["task"] = None if self.task is None else [list(goal) for goal in self.task]
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EnvConfig:
        """Read a config written by `to_dict`; missing fields take their defaults.

        Args:
            data: The fields.

        Returns:
            The config.

        Raises:
            ValueError: Naming an unknown field or a bad value.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{unknown[0]}: not an env setting (expected some of {', '.join(sorted(names))})")
        return cls(**data)

    def transition_parameters(self) -> dict[str, Any]:
        """The values of `TRANSITION_FIELDS`, which with the scene and task decide the plans."""
        return {name: getattr(self, name) for name in self.TRANSITION_FIELDS}


def _choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ValueError(f"Unknown {name}: {value!r} (expected one of {tuple(allowed)})")


def _task(task: Sequence[Sequence[str]]) -> Task:
    """The task as a tuple of ``(action name, object type)`` pairs, each action an interaction."""
    if isinstance(task, str) or not isinstance(task, Sequence):
        raise ValueError(f"task: expected a list of (action, object type) pairs, got {task!r}")
    goals = []
    for k, goal in enumerate(task):
        if isinstance(goal, str) or not isinstance(goal, Sequence) or len(goal) != 2:
            raise ValueError(f"task[{k}]: expected an (action, object type) pair, got {goal!r}")
        action, object_type = goal
        try:
            parsed = to_action(action)
        except (KeyError, ValueError):
            raise ValueError(f"task[{k}]: unknown action {action!r}") from None
        if parsed not in INTERACTION_ACTIONS:
            raise ValueError(f"task[{k}]: {parsed.name} is not an interaction action "
                             f"(expected one of {[a.name for a in INTERACTION_ACTIONS]})")
        if not isinstance(object_type, str):
            raise ValueError(f"task[{k}]: expected an object type name, got {object_type!r}")
        goals.append((parsed.name, object_type))
    if not goals:
        raise ValueError("a task needs at least one sub-goal")
    return tuple(goals)
