"""Regenerate the golden planner episodes: ``python tests/golden/regenerate.py [KITCHEN ...]``.

Run it after a bundled kitchen is rebuilt (its scene hash changes, and the golden replay test says
so), then review the diff: one line per step shows what the rebuilt kitchen does differently.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.format import write_episode
from kitchen_sim.episodes.run import planner_policy, run_episode
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import KITCHEN_NAMES

GOLDEN_DIR = Path(__file__).resolve().parent


def regenerate(name: str) -> Path:
    """Record the planner's episode of one bundled kitchen into ``tests/golden/<name>.json``."""
    env = KitchenEnv(name)
    try:
        result = plan(env)
        episode = run_episode(env, planner_policy(result.actions),
                              source={"kind": "planner", "optimal_actions": result.length}, seed=0)
    finally:
        env.close()
    if not episode["summary"]["success"]:
        raise SystemExit(f"{name}: the planner's episode does not complete the task; not writing a golden")
    return write_episode(episode, GOLDEN_DIR / f"{name}.json", overwrite=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("kitchens", nargs="*", metavar="KITCHEN", help="bundled kitchens (default: all)")
    names = parser.parse_args().kitchens or list(KITCHEN_NAMES)
    unknown = sorted(set(names) - set(KITCHEN_NAMES))
    if unknown:
        parser.error(f"not bundled kitchens: {', '.join(unknown)} (expected {', '.join(KITCHEN_NAMES)})")
    for name in names:
        path = regenerate(name)
        print(f"wrote {path.relative_to(GOLDEN_DIR.parent.parent)}", file=sys.stderr)


if __name__ == "__main__":
    main()
