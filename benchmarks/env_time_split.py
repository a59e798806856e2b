"""Where a cached random run's time goes: each timed step, classed by what it had to compute.

The protocol is `env_throughput.py`'s cached run through ``gymnasium.make``: a warm-up random run,
then a timed random run with another seed. Every timed step is put in one class: a repeated visit
(a look-up), a first visit that PyBullet need not answer, or a first visit that asked PyBullet for
a drop, a percept's rays or a collision. The garbage collector's pauses are timed on their own;
they fall inside whichever steps allocate. ``ceiling`` is the rate if every step but the drops cost
as much as a repeat: what is left for everything that is not settling physics.

The same run is then made again in a fresh env (the protocol is deterministic, so it makes the same
PyBullet calls) with every PyBullet call timed: ``floor`` is the rate if every step cost a repeat
plus the time spent inside PyBullet, a bound no Python-side caching or tuning can pass.

Run: python benchmarks/env_time_split.py [--steps N] [--kitchen NAME]
"""

from __future__ import annotations

import argparse
import gc
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import ModuleType
from typing import Any

import gymnasium
import numpy as np

from kitchen_sim.cli.bench import steps_per_second
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES
from kitchen_sim.sim import bodies, bullet, settling, sightlines, world

CLASSES = ("repeat", "new, no physics", "new, percept rays", "new, collision", "new, drop")


STEPPING_MODULES = (world, settling, sightlines, bodies, bullet)
"""The modules whose PyBullet calls an env step can make."""


class _TimedPyBullet:
    """Stands in for the ``pybullet`` module, adding up the seconds spent inside its functions."""

    def __init__(self, real: ModuleType) -> None:
        self.real = real
        self.seconds = 0.0

    def __getattr__(self, name: str) -> Any:
        found = getattr(self.real, name)
        if not callable(found):
            return found

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return found(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start

        return timed


@contextmanager
def _pybullet_timed() -> Iterator[_TimedPyBullet]:
    real = bullet.pybullet
    timer = _TimedPyBullet(real)
    for module in STEPPING_MODULES:
        module.pybullet = timer
    try:
        yield timer
    finally:
        for module in STEPPING_MODULES:
            module.pybullet = real


def _class_of(queries_before: dict[str, int], queries_after: dict[str, int], new: bool) -> str:
    if not new:
        return "repeat"
    asked = {kind for kind, n in queries_after.items() if n != queries_before.get(kind, 0)}
    for kind, name in (("drop", "new, drop"), ("percept", "new, percept rays"), ("collision", "new, collision")):
        if kind in asked:
            return name
    return "new, no physics"


def pybullet_seconds(name: str, steps: int, seed: int) -> float:
    """Run `split`'s protocol again in a fresh env and return the seconds its timed run spent inside PyBullet.

    Args:
        name: A bundled kitchen.
        steps: Steps in the warm-up and in the timed run.
        seed: Seed of the timed run.

    Returns:
        Seconds inside PyBullet functions during the timed run.
    """
    env = gymnasium.make(BUNDLED[name].env_id)
    try:
        steps_per_second(env, np.random.default_rng(seed + 1000).integers(12, size=steps), seed + 1000, False)
        with _pybullet_timed() as timer:
            steps_per_second(env, np.random.default_rng(seed).integers(12, size=steps), seed, False)
        return timer.seconds
    finally:
        env.close()


def split(name: str, steps: int, seed: int) -> tuple[dict[str, tuple[int, float]], float, float]:
    """Time one kitchen's cached random run step by step.

    Args:
        name: A bundled kitchen.
        steps: Steps in the warm-up and in the timed run.
        seed: Seed of the timed run (the warm-up uses ``seed + 1000``, as the throughput benchmark does).

    Returns:
        ``({class: (steps, seconds)}, seconds in GC pauses, total seconds)``.
    """
    env = gymnasium.make(BUNDLED[name].env_id)
    inner = env.unwrapped
    queries = inner.world.queries
    steps_per_second(env, np.random.default_rng(seed + 1000).integers(12, size=steps), seed + 1000, False)
    paused = [0.0, 0.0]

    def on_gc(phase: str, _info: dict) -> None:
        if phase == "start":
            paused[1] = time.perf_counter()
        else:
            paused[0] += time.perf_counter() - paused[1]

    spent = {c: [0, 0.0] for c in CLASSES}
    env.reset(seed=seed)
    gc.callbacks.append(on_gc)
    try:
        for a in np.random.default_rng(seed).integers(12, size=steps):
            known, before = len(inner.world.caches["transitions"]), dict(queries)
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(int(a))
            took = time.perf_counter() - start
            entry = spent[_class_of(before, queries, len(inner.world.caches["transitions"]) != known)]
            entry[0] += 1
            entry[1] += took
            if terminated or truncated:
                env.reset()
    finally:
        gc.callbacks.remove(on_gc)
        env.close()
    total = sum(t for _, t in spent.values())
    return {c: (n, t) for c, (n, t) in spent.items()}, paused[0], total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kitchen", choices=KITCHEN_NAMES, action="append")
    args = parser.parse_args()
    print(f"{'kitchen':<14}{'class':<20}{'steps':>8}{'us/step':>10}{'share':>8}")
    kitchens = args.kitchen or KITCHEN_NAMES
    totals = {"run": 0.0, "pybullet": 0.0, "floor": 0.0}
    for name in kitchens:
        spent, paused, total = split(name, args.steps, args.seed)
        for cls, (n, t) in spent.items():
            print(f"{name:<14}{cls:<20}{n:>8}{t / max(n, 1) * 1e6:>10.1f}{t / total:>8.0%}")
        repeat_n, repeat_t = spent["repeat"]
        drops_n, drops_t = spent["new, drop"]
        ceiling = args.steps / ((args.steps - drops_n) * repeat_t / max(repeat_n, 1) + drops_t)
        print(f"{name:<14}{'gc pauses':<20}{'':>8}{paused / args.steps * 1e6:>10.1f}{paused / total:>8.0%}")
        print(f"{name:<14}rate {args.steps / total:,.0f} steps/s; ceiling with today's drops {ceiling:,.0f} steps/s")
        inside = pybullet_seconds(name, args.steps, args.seed)
        floor = args.steps * repeat_t / max(repeat_n, 1) + inside
        print(f"{name:<14}inside PyBullet {inside * 1e3:,.0f} ms ({inside / args.steps * 1e6:.1f} us/step); "
              f"floor: every step a repeat plus that, {args.steps / floor:,.0f} steps/s")
        for part, seconds in (("run", total), ("pybullet", inside), ("floor", floor)):
            totals[part] += seconds
    steps = args.steps * len(kitchens)
    print(f"all kitchens: {steps / totals['run']:,.0f} steps/s; {totals['pybullet'] * 1e3:,.0f} ms inside PyBullet "
          f"of the {steps / 100:,.0f} ms that 100,000 steps/s allows; floor {steps / totals['floor']:,.0f} steps/s")


if __name__ == "__main__":
    main()
