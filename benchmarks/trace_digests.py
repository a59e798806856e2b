"""Print a digest of every observation, reward and info of long random runs, per kitchen and mode.

A refactor that must not change behaviour keeps every digest; a physics fix changes exactly the
kitchens it should. Compare two checkouts by running this script in each:

    python benchmarks/trace_digests.py > after.txt
"""

from __future__ import annotations

import argparse
import hashlib
import json

import numpy as np

from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import KITCHEN_NAMES

MODES = {
    "paper": ({}, None),
    "goal-potential-random": ({"obs_mode": "goal", "reward": "potential"}, {"start": "random"}),
}
"""Per mode: the env's keyword arguments, and the options each reset is given."""


def trace_digest(kitchen: str, steps: int, seed: int, cache: bool, kwargs: dict, options: dict | None) -> str:
    """The SHA-256 of a seeded random run: each step's observation, reward, flags and info, and the final state."""
    env = KitchenEnv(kitchen, cache=cache, **kwargs)
    digest = hashlib.sha256()
    rng = np.random.default_rng(seed)
    try:
        obs, info = env.reset(seed=seed, options=options)
        digest.update(obs.tobytes())
        for t in range(steps):
            obs, reward, terminated, truncated, info = env.step(int(rng.integers(env.action_space.n)))
            digest.update(obs.tobytes())
            digest.update(json.dumps([reward, terminated, truncated, info], sort_keys=True, default=str).encode())
            if terminated or (t + 1) % 100 == 0:
                obs, info = env.reset(options=options)
                digest.update(obs.tobytes())
        digest.update(json.dumps(env.world.get_state(), sort_keys=True).encode())
    finally:
        env.close()
    return digest.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="cached steps per kitchen and mode")
    parser.add_argument("--uncached-steps", type=int, default=3_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("kitchens", nargs="*", default=list(KITCHEN_NAMES))
    args = parser.parse_args()
    for kitchen in args.kitchens:
        for mode, (kwargs, options) in MODES.items():
            cached = trace_digest(kitchen, args.steps, args.seed, True, kwargs, options)
            uncached = trace_digest(kitchen, args.uncached_steps, args.seed, False, kwargs, options)
            print(f"{kitchen:14} {mode:22} cached {cached} uncached {uncached}", flush=True)


if __name__ == "__main__":
    main()
