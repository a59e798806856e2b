"""World commands: ``kitchens``, ``plan`` and ``bench``."""

from __future__ import annotations

import argparse
import importlib.util
import sys

from kitchen_sim.cli import emit, seed
from kitchen_sim.cli.bench import run_env_bench
from kitchen_sim.cli.extensions import provider
from kitchen_sim.planner.store import optimal_plan, stored_plan
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES, display_name
from kitchen_sim.sim.world import KitchenWorld


def register(sub: argparse._SubParsersAction) -> None:
    """Add the world commands.

    Args:
        sub: The subparsers to add to.
    """
    p = sub.add_parser("kitchens", help="list the bundled kitchens with their size and optimal plan length")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=kitchens_command)
    p = sub.add_parser("plan", help="print a shortest action sequence that completes a kitchen's task")
    p.add_argument("kitchen", help="a bundled kitchen name or a spec path")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=plan_command)
    p = sub.add_parser("bench", help="measure env throughput (random policy, all bundled kitchens)")
    p.add_argument("--steps", type=int, default=30_000, help="env steps per kitchen and mode")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--learner-steps", type=int, default=None,
                   help="env steps of Double-DQN training to time on grab-apple (default 3000 when torch is "
                        "installed, else 0; 0 skips the learner)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=bench_command)


def kitchens_command(args: argparse.Namespace) -> int:
    """List the bundled kitchens."""
    rows = []
    for name in KITCHEN_NAMES:
        world = KitchenWorld(name)
        cells = len(world.reachable_cells())
        world.close()
        result = stored_plan(name)
        if result is None:
            print(f"planning {name} ...", file=sys.stderr)
            result = optimal_plan(name)
        rows.append({"name": name, "id": BUNDLED[name].env_id, "task": BUNDLED[name].task,
                     "reachable_cells": cells, "optimal_actions": result.length})
    text = "\n".join(f"{r['name']:<14} {r['id']:<28} cells={r['reachable_cells']:<4} optimal={r['optimal_actions']:<3}"
                     f" {r['task']}" for r in rows)
    emit(args, rows, text)
    return 0


def plan_command(args: argparse.Namespace) -> int:
    """Print the optimal plan of one kitchen."""
    result = optimal_plan(args.kitchen)
    doc = {"kitchen": display_name(args.kitchen), "actions": [a.name for a in result.actions],
           "length": result.length}
    emit(args, doc, f"{doc['kitchen']}: {result.length} actions\n" + "\n".join(doc["actions"]))
    return 0


def bench_command(args: argparse.Namespace) -> int:
    """Measure env throughput."""
    if args.steps <= 0:
        raise ValueError(f"--steps must be positive, got {args.steps}")
    if args.learner_steps is None:
        args.learner_steps = 3000 if importlib.util.find_spec("torch") is not None else 0
        if not args.learner_steps:
            print("kitchen-sim bench: torch is not installed, so the learner is not timed", file=sys.stderr)
    if args.learner_steps < 0:
        raise ValueError(f"--learner-steps must not be negative, got {args.learner_steps}")
    # Looked up before the env benchmark runs, so a missing learner is refused first, not after it.
    time_learner = provider("learner_timer", "kitchen-sim bench --learner-steps")() if args.learner_steps else None
    doc = run_env_bench(steps=args.steps, seed=args.seed)
    lines = [f"{mode:<28} {fig['steps_per_s']:>10,.0f} steps/s" for mode, fig in doc["modes"].items()]
    if time_learner is not None:
        rate = time_learner("grab-apple", args.learner_steps, args.seed)
        doc["learner"] = {"kitchen": "grab-apple", "steps": args.learner_steps, "steps_per_s": rate,
                          "note": "Double-DQN training, one gradient step per env step, one thread; "
                                  "benchmarks/learner_throughput.py compares Stable-Baselines3 side by side"}
        lines.append(f"{'learner (training)':<28} {rate:>10,.0f} steps/s")
    emit(args, doc, "\n".join(lines))
    return 0
