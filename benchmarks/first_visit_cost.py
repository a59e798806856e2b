"""What a first visit costs when the physics caches already know the answer.

A random run fills every cache; the env's transition table is then emptied and the same actions run
again. Every transition must be built afresh, but PyBullet is asked nothing (checked), so the
difference to a third, all-repeated run is the Python cost of a state never seen.

Run: python benchmarks/first_visit_cost.py [--steps N]
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

from kitchen_sim.cli.bench import steps_per_second
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES


def _timed(env: gymnasium.Env, actions: np.ndarray) -> float:
    return len(actions) / steps_per_second(env, actions, 0, False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=20_000)
    args = parser.parse_args()
    actions = np.random.default_rng(0).integers(12, size=args.steps)
    print(f"{'kitchen':<14}{'new transitions':>16}{'first visit us':>16}{'repeat us':>11}")
    for name in KITCHEN_NAMES:
        env = gymnasium.make(BUNDLED[name].env_id)
        inner = env.unwrapped
        _timed(env, actions)
        transitions = len(inner.world.caches["transitions"])
        best = (float("inf"), float("inf"))
        for _ in range(3):
            inner.world.caches["transitions"].clear()
            asked = sum(inner.world.queries.values())
            fresh, repeat = _timed(env, actions), _timed(env, actions)
            if sum(inner.world.queries.values()) != asked:
                raise RuntimeError(f"{name}: PyBullet was asked during the replay")
            per_repeat = repeat / args.steps
            best = min(best, ((fresh - repeat) / transitions + per_repeat, per_repeat))
        print(f"{name:<14}{transitions:>16,}{best[0] * 1e6:>16.1f}{best[1] * 1e6:>11.1f}")
        env.close()


if __name__ == "__main__":
    main()
