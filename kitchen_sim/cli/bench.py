"""Env throughput: a random policy on every bundled kitchen, uncached and cached, in one process."""

from __future__ import annotations

import time
from typing import Any

import gymnasium
import numpy as np

from kitchen_sim.core.mdp import MAX_EPISODE_STEPS
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES
from kitchen_sim.sim.world import QUERY_KINDS

ANCHORS = {
    "AI2-THOR (iTHOR), 1 process": "13-22",
    "MiniGrid, one core here": "7,000-10,700",
    "trivial dict-lookup env through gymnasium.make, here": "260,000-280,000",
}


def steps_per_second(env: Any, actions: np.ndarray, seed: int, unwrapped: bool) -> float:
    """Step a random policy through an action sequence and return steps per second.

    Args:
        env: An env, made or unwrapped.
        actions: The actions, in order.
        seed: The first reset's seed.
        unwrapped: Whether to truncate at 100 steps here (a made env's TimeLimit does it otherwise).

    Returns:
        Steps per second over the sequence.
    """
    env.reset(seed=seed)
    steps_in_episode = 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        steps_in_episode += 1
        if terminated or truncated or (unwrapped and steps_in_episode == MAX_EPISODE_STEPS):
            env.reset()
            steps_in_episode = 0
    return len(actions) / (time.perf_counter() - start)


def without_caches(env: Any, names: tuple[str, ...]) -> Any:
    """Switch some of an env's caches off (limit 0: every look-up misses), to measure what they are worth.

    Args:
        env: An env, made or unwrapped, with ``cache=True``.
        names: Names of caches in its world's `kitchen_sim.sim.cache.CacheSet`.

    Returns:
        The env.

    Raises:
        KeyError: For a name that is not one of its caches.
    """
    caches = env.unwrapped.world.caches
    for name in names:
        caches[name].resize(0)
    return env


def run_env_bench(steps: int = 30_000, seed: int = 0, kitchens: tuple[str, ...] = KITCHEN_NAMES,
                  without: tuple[str, ...] = ()) -> dict[str, Any]:
    """Measure env steps/s three ways on each kitchen.

    ``uncached`` asks PyBullet on every step. ``cached_make`` and ``cached_unwrapped`` first warm
    the cache with one random run (a different seed), then time a fresh random run, so the figure
    is what a training run sees once it has explored: repeated visits are look-ups, new states
    (objects dropped in new places, for example) still cost physics; ``first_visit_fraction`` says
    how many of the timed steps were new, and ``physics_per_1000_steps`` how often PyBullet was
    asked, by kind, in the timed ``cached_make`` run (a first visit is often answered by the caches
    keyed by what is near the query). ``repeated_make`` times the same actions once more, when
    every step is a repeated visit.

    Args:
        steps: Timed steps per kitchen and mode.
        seed: Seed of the timed action sequences.
        kitchens: The kitchens to run.
        without: Caches to switch off in the cached modes (`without_caches`).

    Returns:
        ``{"steps_per_kitchen", "seed", "modes": {mode: {"steps_per_s", "per_kitchen"}},
        "first_visit_fraction", "physics_per_1000_steps", "anchors"}``.
    """
    rng = np.random.default_rng(seed)
    modes: dict[str, dict[str, Any]] = {
        m: {"per_kitchen": {}} for m in ("uncached", "cached_make", "cached_unwrapped", "repeated_make")}
    first_visits: dict[str, float] = {}
    physics: dict[str, dict[str, float]] = {}
    for name in kitchens:
        actions = rng.integers(12, size=steps)
        warm = np.random.default_rng(seed + 1000).integers(12, size=steps)
        raw = KitchenEnv(name, cache=False)
        modes["uncached"]["per_kitchen"][name] = steps_per_second(raw, actions[: max(1, steps // 5)], seed, True)
        raw.close()
        made = without_caches(gymnasium.make(BUNDLED[name].env_id), without)
        steps_per_second(made, warm, seed + 1000, False)
        known = len(made.unwrapped.world.caches["transitions"])
        asked = made.unwrapped.world.queries.copy()
        modes["cached_make"]["per_kitchen"][name] = steps_per_second(made, actions, seed, False)
        first_visits[name] = (len(made.unwrapped.world.caches["transitions"]) - known) / steps
        physics[name] = {kind: (made.unwrapped.world.queries[kind] - asked[kind]) * 1000 / steps
                         for kind in QUERY_KINDS}
        # The same actions again: every transition is now a look-up, the cost of a repeated visit.
        modes["repeated_make"]["per_kitchen"][name] = steps_per_second(made, actions, seed, False)
        made.close()
        plain = without_caches(KitchenEnv(name), without)
        steps_per_second(plain, warm, seed + 1000, True)
        modes["cached_unwrapped"]["per_kitchen"][name] = steps_per_second(plain, actions, seed, True)
        plain.close()
    for fig in modes.values():
        rates = list(fig["per_kitchen"].values())
        # The harmonic mean is the rate of running the kitchens one after another.
        fig["steps_per_s"] = len(rates) / sum(1.0 / r for r in rates)
    return {"steps_per_kitchen": steps, "seed": seed, "modes": modes, "first_visit_fraction": first_visits,
            "physics_per_1000_steps": physics, "anchors": ANCHORS}
