"""Env throughput: random policy on the five bundled kitchens, uncached vs cached, in one process.

Run: python benchmarks/env_throughput.py [--steps N] [--json] [--without CACHE]... [KITCHEN]...

``--without`` switches caches off by name (`kitchen_sim.sim.cached_world`, `kitchen_sim.env.kitchen_env.CACHE_LIMITS`),
to measure each one's share of the cached figures.
"""

from __future__ import annotations

import argparse
import json

from kitchen_sim.cli.bench import run_env_bench
from kitchen_sim.scenes import KITCHEN_NAMES
from kitchen_sim.sim.world import QUERY_KINDS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--without", action="append", default=[], metavar="CACHE", help="a cache to switch off")
    parser.add_argument("kitchens", nargs="*", default=list(KITCHEN_NAMES))
    args = parser.parse_args()
    doc = run_env_bench(steps=args.steps, seed=args.seed, kitchens=tuple(args.kitchens), without=tuple(args.without))
    if args.json:
        print(json.dumps(doc, indent=2))
        return
    kitchens = list(doc["modes"]["uncached"]["per_kitchen"])
    print(f"{'mode':<18}" + "".join(f"{k:>14}" for k in kitchens) + f"{'all':>14}")
    for mode, fig in doc["modes"].items():
        print(f"{mode:<18}" + "".join(f"{fig['per_kitchen'][k]:>14,.0f}" for k in kitchens)
              + f"{fig['steps_per_s']:>14,.0f}")
    print(f"{'first visits':<18}" + "".join(f"{doc['first_visit_fraction'][k]:>14.1%}" for k in kitchens))
    for kind in QUERY_KINDS:
        print(f"{kind + 's / 1000':<18}" + "".join(f"{doc['physics_per_1000_steps'][k][kind]:>14.1f}"
                                                  for k in kitchens))
    base = doc["modes"]["uncached"]["steps_per_s"]
    print(f"cached/uncached through gymnasium.make: {doc['modes']['cached_make']['steps_per_s'] / base:.1f}x")
    for name, figure in doc["anchors"].items():
        print(f"anchor: {name}: {figure} steps/s")


if __name__ == "__main__":
    main()
