"""Generate kitchens: spec k of a seed, drawn from its own random stream, validated and planned.

Kitchen k of seed S is drawn from ``numpy.random.default_rng([S, k, attempt])`` for attempt 0, 1, ...
until one passes, so it depends on nothing but S, k and the options, never on how many kitchens are
asked for, and two seeds draw from disjoint streams. An attempt draws a room shape, a layout
(`kitchen_sim.generate.layout`) and the sub-goals of kitchen k's family
(`kitchen_sim.generate.families`); it loads the layout to find its free floor and to estimate each
pose's optimum (`kitchen_sim.generate.starts`), then tries start poses whose estimate lies in the
band, each validated as ``scene validate`` does, planner included. A kitchen is kept when its spec
has no problem at all (no warning either), its optimum lies in the band, and its family's property
holds at the start (out of sight: no goal in view).
"""

from __future__ import annotations

import itertools
import tempfile
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kitchen_sim.authoring.compiler import compile_files, write_atomically
from kitchen_sim.authoring.static_checks import static_checks
from kitchen_sim.checks.physics import physics_checks
from kitchen_sim.checks.solvability import run_planner
from kitchen_sim.core.errors import KitchenSimError
from kitchen_sim.core.mdp import GRID
from kitchen_sim.generate.families import FAMILIES, Family, Goal
from kitchen_sim.generate.layout import SHAPES, Layout, draw_layout
from kitchen_sim.generate.starts import estimates, floor_parts, out_of_sight
from kitchen_sim.sim.world import KitchenWorld

MAX_ATTEMPTS = 40
"""Streams tried per kitchen before generation gives up on it."""
STARTS_PER_ATTEMPT = 3
"""Start poses planned from per layout before the next stream is drawn."""
MAX_STATES = 1_500
"""The planner's state budget per start pose. Most kitchens are solved in a few hundred states; the rest
(some multi-step tasks, whose bound is loose) take thousands or tens of thousands, and are passed over
rather than waited for."""

_VERBS = {"PickupObject": "pick up the {}", "OpenObject": "open the {}", "ToggleObjectOn": "turn the {} on",
          "ToggleObjectOff": "turn the {} off"}


class GenerationError(KitchenSimError):
    """No kitchen with the asked-for properties was found within `MAX_ATTEMPTS` streams."""


@dataclass(frozen=True)
class Options:
    """What to generate.

    Attributes:
        shapes: Room shapes to draw from (`kitchen_sim.generate.layout.SHAPES`).
        families: Task families, taken in turn: kitchen k has family ``families[k % len(families)]``.
        optimal: The least and most actions of the optimal plan, or None for each family's own band.
    """

    shapes: tuple[str, ...] = SHAPES
    families: tuple[str, ...] = tuple(FAMILIES)
    optimal: tuple[int, int] | None = None

    def band(self, family: str) -> tuple[int, int] | None:
        """The optimum range of a family's kitchens: its band, narrowed to ``optimal``.

        Args:
            family: A family name.

        Returns:
            ``(least, most)``, or None when ``optimal`` and the family's band do not meet.
        """
        lo, hi = FAMILIES[family].band
        if self.optimal is not None:
            lo, hi = max(lo, self.optimal[0]), min(hi, self.optimal[1])
        return (lo, hi) if lo <= hi else None

    def flags(self) -> str:
        """The ``scene generate`` flags that give these options (empty for the defaults), each with a leading space."""
        flags = ""
        if self.shapes != SHAPES:
            flags += f" --shapes {','.join(self.shapes)}"
        if self.families != tuple(FAMILIES):
            flags += f" --tasks {','.join(self.families)}"
        if self.optimal is not None:
            flags += f" --optimal {self.optimal[0]}-{self.optimal[1]}"
        return flags

    def check(self) -> None:
        """Refuse options that cannot produce a kitchen.

        Raises:
            ValueError: Naming the unknown shape or family, or the family whose band misses ``optimal``.
        """
        for shape in self.shapes:
            if shape not in SHAPES:
                raise ValueError(f"unknown room shape {shape!r} (expected some of: {', '.join(SHAPES)})")
        for family in self.families:
            if family not in FAMILIES:
                raise ValueError(f"unknown task family {family!r} (expected some of: {', '.join(FAMILIES)})")
        if not self.shapes or not self.families:
            raise ValueError("give at least one room shape and one task family")
        if self.optimal is not None:
            lo, hi = self.optimal
            if not 1 <= lo <= hi:
                raise ValueError(f"optimum range {lo}-{hi}: expected 1 <= MIN <= MAX")
            missed = [f for f in self.families if self.band(f) is None]
            if missed:
                bands = ", ".join(f"{f} {FAMILIES[f].band[0]}-{FAMILIES[f].band[1]}" for f in missed)
                raise ValueError(f"optimum range {lo}-{hi} is impossible for {bands} (choose other families or "
                                 "a range that meets their bands)")


@dataclass(frozen=True)
class Generated:
    """One generated kitchen.

    Attributes:
        name: Its name, which is also its file's stem.
        seed: The seed it was generated from.
        index: Its index k within the seed.
        family: Its task family.
        shape: Its room shape.
        task: Its sub-goals, as (action, object type).
        optimal_actions: The planner's optimum.
        reachable_cells: The free cells the robot can reach from the start.
        attempts: The streams drawn until this one passed.
        text: The spec, as TOML.
    """

    name: str
    seed: int
    index: int
    family: str
    shape: str
    task: tuple[Goal, ...]
    optimal_actions: int
    reachable_cells: int
    attempts: int
    text: str

    def to_json(self) -> dict[str, Any]:
        """Return the kitchen's entry in ``scene generate --json`` (everything but the text)."""
        return {"name": self.name, "seed": self.seed, "index": self.index, "family": self.family,
                "shape": self.shape, "task": [{"action": a, "object": t} for a, t in self.task],
                "optimal_actions": self.optimal_actions, "reachable_cells": self.reachable_cells,
                "attempts": self.attempts}


def kitchen_name(seed: int, index: int) -> str:
    """The name (and file stem) of kitchen ``index`` of a seed.

    Args:
        seed: The seed.
        index: The kitchen's index within it.

    Returns:
        ``gen-<seed>-<index, four digits>``.
    """
    return f"gen-{seed}-{index:04d}"


def describe(task: Sequence[Goal]) -> str:
    """A one-line description of a task, such as ``Open the fridge, then pick up the egg.``.

    Args:
        task: The sub-goals.

    Returns:
        The sentence.
    """
    words = [_VERBS[action].format("".join(" " + c.lower() if c.isupper() else c for c in t).strip())
             for action, t in task]
    text = words[0] if len(words) == 1 else ", ".join(words[:-1]) + ", then " + words[-1]
    return text[0].upper() + text[1:] + "."


def generate(seed: int, count: int, options: Options | None = None, jobs: int = 1) -> Iterator[Generated]:
    """Generate kitchens 0 to count - 1 of a seed.

    Args:
        seed: A non-negative seed.
        count: How many kitchens.
        options: What to generate; the defaults if None.
        jobs: Worker processes; each kitchen depends only on its seed and index, so any number gives the
            same kitchens.

    Yields:
        Each kitchen, in index order.

    Raises:
        ValueError: For options that cannot produce a kitchen (`Options.check`), or fewer than one job.
        GenerationError: If some kitchen could not be generated.
    """
    options = options or Options()
    options.check()
    if jobs < 1:
        raise ValueError(f"jobs must be at least 1, got {jobs}")
    if jobs == 1:
        for index in range(count):
            yield generate_kitchen(seed, index, options)
        return
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        yield from pool.map(generate_kitchen, itertools.repeat(seed), range(count), itertools.repeat(options))


def generate_kitchen(seed: int, index: int, options: Options | None = None) -> Generated:
    """Generate kitchen ``index`` of a seed.

    Args:
        seed: A non-negative seed.
        index: The kitchen's index.
        options: What to generate; the defaults if None.

    Returns:
        The kitchen.

    Raises:
        GenerationError: If no stream gave a kitchen within `MAX_ATTEMPTS`.
    """
    options = options or Options()
    family = FAMILIES[options.families[index % len(options.families)]]
    band = options.band(family.name)
    if band is None:
        raise GenerationError(f"family {family.name}: its band {family.band} misses the optimum range "
                              f"{options.optimal}")
    name = kitchen_name(seed, index)
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, index, attempt])
        shape = options.shapes[int(rng.integers(len(options.shapes)))]
        layout = draw_layout(rng, shape)
        task = family.pick(rng, layout) if layout is not None else None
        if layout is None or task is None:
            continue
        found = _attempt(rng, layout, tuple(task), family, band, name,
                         f"{name}: generated by kitchen_sim.generate from seed {seed}, kitchen {index}, family "
                         f"{family.name}.\nRegenerate it rather than edit it: kitchen-sim scene generate --seed "
                         f"{seed} --count {index + 1}{options.flags()}")
        if found is not None:
            text, optimal, cells = found
            return Generated(name, seed, index, family.name, shape, tuple(task), optimal, cells, attempt + 1, text)
    raise GenerationError(f"kitchen {index} of seed {seed}: no {family.name} kitchen with an optimum in "
                          f"{band[0]}-{band[1]} within {MAX_ATTEMPTS} attempts (widen --optimal)")


def _attempt(rng: np.random.Generator, layout: Layout, task: tuple[Goal, ...], family: Family,
             band: tuple[int, int], name: str, header: str) -> tuple[str, int, int] | None:
    """Find start poses for a layout and task, and return the first kitchen that passes: (text, optimum, cells)."""
    description = describe(task)
    with tempfile.TemporaryDirectory(prefix="kitchen-sim-generate-") as tmp:
        # The layout is loaded once from any start to find its floor; the start does not change it.
        draft = layout.kitchen(name, description, task, _inside_point(layout), 0)
        scene = write_atomically(compile_files(draft.spec(), b""), Path(tmp) / "scene")
        world = KitchenWorld(scene)
        try:
            parts = floor_parts(world)
            # A second part of the floor would be stranded, which `scene validate` warns of.
            if len(parts) != 1:
                return None
            cost = estimates(world, parts[0], task)
            starts = [p for p in sorted(cost) if band[0] <= cost[p] <= band[1]]
            order = [starts[int(k)] for k in rng.permutation(len(starts))]
            if family.out_of_sight:
                # Percepts are asked for only until enough starts are found.
                goal_types = {t for _, t in task}
                order = (p for p in order if out_of_sight(world, world.percept(p), goal_types))
            chosen = list(itertools.islice(order, STARTS_PER_ATTEMPT))
        finally:
            world.close()
    for pose in chosen:
        kitchen = layout.kitchen(name, description, task, (pose.i * GRID, pose.j * GRID), pose.heading * 90)
        text = kitchen.to_toml(header)
        spec = kitchen.spec()
        # The stages of `scene validate` (`kitchen_sim.checks.validate.validate_spec`), on one compiled
        # scene, and in an order that passes over a kitchen with any problem, a warning too, before it
        # is planned.
        problems, _ = static_checks(spec)
        if problems:
            continue
        with tempfile.TemporaryDirectory(prefix="kitchen-sim-generate-") as tmp:
            scene = write_atomically(compile_files(spec, text.encode()), Path(tmp) / "scene")
            if physics_checks(spec, scene, ()):
                continue
            optimal, _ = run_planner(scene, MAX_STATES)
        if optimal is not None and band[0] <= optimal <= band[1]:
            return text, optimal, len(parts[0])
    return None


def _inside_point(layout: Layout) -> tuple[float, float]:
    """A grid point inside the room, for the draft that is loaded only to find the floor."""
    room = layout.room
    # A room has at most one notch, so it cannot cover both the south-west and the north-east corner.
    if any(n.x0 < GRID < n.x1 and n.y0 < GRID < n.y1 for n in room.notches):
        return (room.width - GRID, room.depth - GRID)
    return (GRID, GRID)
