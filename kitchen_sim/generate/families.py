"""Task families: what a generated kitchen asks the robot to do, and how many actions it may take.

`FAMILIES` is the table (docs/generate.md shows it); a new family is one entry in it. Each family
picks its sub-goals from what a layout holds, and gives the band of optimal plan lengths (in
actions) that its kitchens must fall in. The generator chooses the start pose that puts the
optimum in the band, and keeps a kitchen only when the planner agrees.

The goals a layout offers:

- *single goals*: pick up an object standing on a surface, toggle on a faucet, coffee machine or
  toaster, toggle off a light switch, open the fridge or a cabinet;
- *hidden pairs*: open a fridge (or cabinet), then pick up an object whose type is found only inside
  pieces of that kind, so it cannot be seen until a door opens.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kitchen_sim.generate.layout import Layout

Goal = tuple[str, str]
"""A sub-goal: (interaction action, object type)."""

# The object type of each piece that can be a goal, and the action asked of it.
_PIECE_GOALS: dict[str, Goal] = {
    "sink": ("ToggleObjectOn", "Faucet"),
    "coffee_machine": ("ToggleObjectOn", "CoffeeMachine"),
    "toaster": ("ToggleObjectOn", "Toaster"),
    "light_switch": ("ToggleObjectOff", "LightSwitch"),
    "fridge": ("OpenObject", "Fridge"),
    "cabinet": ("OpenObject", "Cabinet"),
}
_CONTAINER_TYPE = {"fridge": "Fridge", "cabinet": "Cabinet"}


def single_goals(layout: Layout) -> list[Goal]:
    """The one-step goals a layout offers, in a fixed order.

    Args:
        layout: The layout.

    Returns:
        Distinct (action, object type) pairs.
    """
    goals = [("PickupObject", t) for t in sorted({o.type for o in layout.items if not o.inside})]
    for kind, goal in _PIECE_GOALS.items():
        if layout.kind_count(kind) and goal not in goals:
            goals.append(goal)
    return goals


def hidden_pairs(layout: Layout) -> list[tuple[Goal, Goal]]:
    """The (open a container, then pick up what only it holds) pairs a layout offers, in a fixed order.

    Args:
        layout: The layout.

    Returns:
        Pairs of sub-goals.
    """
    kinds = {p.id: p.kind for p in layout.pieces}
    pairs = []
    for kind, container in _CONTAINER_TYPE.items():
        inner = {o.type for o in layout.items if o.inside and kinds[o.holder] == kind}
        elsewhere = {o.type for o in layout.items if not o.inside or kinds[o.holder] != kind}
        pairs += [(("OpenObject", container), ("PickupObject", t)) for t in sorted(inner - elsewhere)]
    return pairs


def _one(rng: np.random.Generator, layout: Layout) -> list[Goal] | None:
    goals = single_goals(layout)
    return [goals[int(rng.integers(len(goals)))]] if goals else None


def _hidden(rng: np.random.Generator, layout: Layout) -> list[Goal] | None:
    pairs = hidden_pairs(layout)
    return list(pairs[int(rng.integers(len(pairs)))]) if pairs else None


def _several(n: int) -> Callable[[np.random.Generator, Layout], list[Goal] | None]:
    def pick(rng: np.random.Generator, layout: Layout) -> list[Goal] | None:
        goals = single_goals(layout)
        pickups = [g for g in goals if g[0] == "PickupObject"]
        others = [g for g in goals if g[0] != "PickupObject"]
        # At most one pickup: each one more multiplies the states the planner must search (what is held,
        # where the last one was dropped), and a three-pickup task is a search of minutes.
        pool = others + ([pickups[int(rng.integers(len(pickups)))]] if pickups else [])
        if len(pool) < n:
            return None
        goals = [pool[int(k)] for k in rng.choice(len(pool), size=n, replace=False)]
        # The pickup comes first: the planner's bound is weak while a pickup is still to come (the
        # object may be fetched at any time before), and a late pickup makes its search far longer.
        return sorted(goals, key=lambda g: g[0] != "PickupObject")

    return pick


@dataclass(frozen=True)
class Family:
    """A task family.

    Attributes:
        name: Its name on the command line (``--tasks``).
        summary: What its tasks ask, for the docs and ``--help``.
        band: The least and most actions its optimal plans take.
        pick: Draws the sub-goals from a layout; None when the layout offers none that fit.
        out_of_sight: Whether no object of a goal's type may be in view from the start pose.
    """

    name: str
    summary: str
    band: tuple[int, int]
    pick: Callable[[np.random.Generator, Layout], list[Goal] | None]
    out_of_sight: bool = False


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("close", "one single goal, a few actions away", (3, 7), _one),
    Family("medium", "one single goal, across part of the room", (8, 12), _one),
    Family("far", "one single goal, across the room", (13, 20), _one),
    Family("out-of-sight", "one single goal that cannot be seen from the start pose", (4, 16), _one,
           out_of_sight=True),
    Family("hidden", "open the fridge or a cabinet, then pick up the object that only it holds", (4, 16),
           _hidden),
    Family("two-step", "two different single goals in order; at most one a pickup, and that one first", (6, 20),
           _several(2)),
    Family("three-step", "three different single goals in order; at most one a pickup, and that one first",
           (9, 20), _several(3)),
)}
"""Every task family, by name."""
