"""Planner speed: expanded states and seconds per kitchen, for this tree's planner and, optionally, an older one.

Each kitchen is planned from scratch by `kitchen_sim.planner.search.plan` itself, never through the plan
cache, in a new env (so no physics answer is cached yet); the seconds leave out loading the env.
``--baseline REV`` also runs the planner module of a git revision (say the commit before the
multi-sub-goal bound) against this tree's simulator, side by side; a baseline that exceeds its
state budget shows as ``>budget``.

Kitchens: the five bundled ones, plus the examples' T-shaped three-step kitchen and the L-shaped one.

Run: python benchmarks/planner_speed.py [--baseline 9285637] [--baseline-max-states 400000] [--json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

from kitchen_sim.core.errors import KitchenSimError
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.search import DEFAULT_MAX_STATES
from kitchen_sim.planner.search import plan as current_plan
from kitchen_sim.scenes import KITCHEN_NAMES, display_name

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = [ROOT / "examples" / "t_shaped_three_step.toml", ROOT / "examples" / "l_shaped_kitchen.toml"]


def _baseline(rev: str) -> ModuleType:
    """The planner module of a git revision, imported against this tree's simulator."""
    source = subprocess.run(["git", "show", f"{rev}:kitchen_sim/planner.py"], cwd=ROOT, capture_output=True,
                            text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "baseline_planner.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("baseline_planner", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _measure(plan, kitchen: str, max_states: int) -> dict:
    env = KitchenEnv(kitchen)
    start = time.perf_counter()
    try:
        result = plan(env, max_states=max_states)
    except KitchenSimError as exc:  # a PlanningError, of whichever planner module
        return {"length": None, "expanded": None, "seconds": time.perf_counter() - start, "error": str(exc)}
    finally:
        env.close()
    return {"length": result.length, "expanded": result.expanded, "seconds": time.perf_counter() - start}


def _cells(row: dict, budget: int) -> str:
    if row["length"] is None:
        return f"{'>' + format(budget, ','):>10} {row['seconds']:>9.2f} {'-':>4}"
    return f"{row['expanded']:>10,} {row['seconds']:>9.2f} {row['length']:>4}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", metavar="REV", help="also time the planner of this git revision")
    parser.add_argument("--baseline-max-states", type=int, default=DEFAULT_MAX_STATES,
                        help="the baseline's state budget (its default is the planner's)")
    parser.add_argument("--max-states", type=int, default=DEFAULT_MAX_STATES, help="this tree's state budget")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args(argv)

    baseline = _baseline(args.baseline) if args.baseline else None
    rows = []
    for kitchen in [*KITCHEN_NAMES, *map(str, EXAMPLES)]:
        name = display_name(kitchen)
        print(f"planning {name} ...", file=sys.stderr)
        row = {"kitchen": name, "current": _measure(current_plan, kitchen, args.max_states)}
        if baseline is not None:
            row["baseline"] = _measure(baseline.plan, kitchen, args.baseline_max_states)
        rows.append(row)
    if args.json:
        print(json.dumps({"baseline": args.baseline, "kitchens": rows}, indent=2))
        return 0
    header = f"{'kitchen':<22} {'expanded':>10} {'seconds':>9} {'len':>4}"
    if baseline is not None:
        header += f"  | {'expanded':>10} {'seconds':>9} {'len':>4}  (baseline {args.baseline})"
    print(header)
    for row in rows:
        line = f"{row['kitchen']:<22} {_cells(row['current'], args.max_states)}"
        if baseline is not None:
            line += f"  | {_cells(row['baseline'], args.baseline_max_states)}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
