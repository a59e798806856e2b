"""Generation speed: kitchens per second, validation and planning included, per task family and overall.

Generates kitchens 0 to N-1 of a seed with `kitchen_sim.generate.generator.generate_kitchen`, as
``kitchen-sim scene generate`` does, in one process, and splits each kitchen's seconds into its
stages by timing the generator's calls to them:

- ``draft``: drawing layouts, compiling and loading them, finding the floor and estimating optima;
- ``checks``: the static and physics checks of ``scene validate``;
- ``planning``: the planner, on every start pose tried (the failures, past their state budget, too).

It prints kitchens/s per family and overall, the projected time for 1,000 kitchens, and the
slowest kitchens with the attempts they took.

``--jobs N`` instead times `kitchen_sim.generate.generator.generate` with N worker processes, as
``scene generate --jobs N`` runs, wall clock only (the stages are timed in the workers, out of sight).

Run: python benchmarks/generate_speed.py [--count 50] [--seed 1000] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from kitchen_sim.generate import generator

STAGES = ("draft", "checks", "planning")


class _Timer:
    """Adds the seconds spent in wrapped functions to a stage."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, stage: str, function: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds[stage] += time.perf_counter() - start

        return timed


def main() -> None:
    """Run the benchmark and print its table (or one JSON document)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=50, help="kitchens to generate (default 50)")
    parser.add_argument("--seed", type=int, default=1000, help="the seed (default 1000)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1: stages timed too)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args()
    if args.jobs > 1:
        _parallel(args)
        return

    timer = _Timer()
    # The stages are timed where the generator calls them; what is left of a kitchen's time is the draft.
    generator.static_checks = timer.wrap("checks", generator.static_checks)
    generator.physics_checks = timer.wrap("checks", generator.physics_checks)
    generator.run_planner = timer.wrap("planning", generator.run_planner)

    options = generator.Options()
    rows = []
    total_start = time.perf_counter()
    for index in range(args.count):
        before = dict(timer.seconds)
        start = time.perf_counter()
        kitchen = generator.generate_kitchen(args.seed, index, options)
        seconds = time.perf_counter() - start
        stages = {s: timer.seconds[s] - before.get(s, 0.0) for s in ("checks", "planning")}
        stages["draft"] = seconds - sum(stages.values())
        rows.append({"index": index, "family": kitchen.family, "shape": kitchen.shape, "seconds": seconds,
                     "optimal_actions": kitchen.optimal_actions, "attempts": kitchen.attempts, **stages})
        if not args.json:
            print(f"  {kitchen.name}  {kitchen.family:<12} {kitchen.shape:<6} {kitchen.optimal_actions:>3} actions  "
                  f"{kitchen.attempts:>2} attempts  {seconds:6.2f} s", flush=True)
    total = time.perf_counter() - total_start

    families: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        families[row["family"]].append(row)
    summary = {
        family: {"kitchens": len(group), "seconds": sum(r["seconds"] for r in group),
                 "kitchens_per_second": len(group) / sum(r["seconds"] for r in group),
                 "mean_attempts": sum(r["attempts"] for r in group) / len(group),
                 **{stage: sum(r[stage] for r in group) for stage in STAGES}}
        for family, group in families.items()
    }
    overall = {"kitchens": len(rows), "seconds": total, "kitchens_per_second": len(rows) / total,
               "projected_seconds_for_1000": 1000 * total / len(rows),
               **{stage: sum(r[stage] for r in rows) for stage in STAGES}}
    if args.json:
        print(json.dumps({"seed": args.seed, "count": args.count, "families": summary, "overall": overall,
                          "kitchens": rows}, indent=2))
        return
    print(f"\n{'family':<13}{'kitchens':>9}{'kitchens/s':>12}{'attempts':>10}"
          + "".join(f"{stage + ' s':>12}" for stage in STAGES))
    for family, s in summary.items():
        print(f"{family:<13}{s['kitchens']:>9}{s['kitchens_per_second']:>12.2f}{s['mean_attempts']:>10.1f}"
              + "".join(f"{s[stage]:>12.1f}" for stage in STAGES))
    print(f"{'overall':<13}{overall['kitchens']:>9}{overall['kitchens_per_second']:>12.2f}{'':>10}"
          + "".join(f"{overall[stage]:>12.1f}" for stage in STAGES))
    print(f"\n{args.count} kitchens in {total:.1f} s; 1,000 kitchens would take "
          f"{overall['projected_seconds_for_1000'] / 60:.1f} min in one process")
    slowest = sorted(rows, key=lambda r: -r["seconds"])[:5]
    print("slowest: " + ", ".join(f"{r['index']} ({r['family']}, {r['seconds']:.1f} s, {r['attempts']} attempts)"
                                  for r in slowest))


def _parallel(args: argparse.Namespace) -> None:
    start = time.perf_counter()
    kitchens = list(generator.generate(args.seed, args.count, generator.Options(), args.jobs))
    total = time.perf_counter() - start
    doc = {"seed": args.seed, "count": args.count, "jobs": args.jobs, "seconds": total,
           "kitchens_per_second": len(kitchens) / total, "projected_seconds_for_1000": 1000 * total / len(kitchens)}
    if args.json:
        print(json.dumps(doc, indent=2))
        return
    print(f"{args.count} kitchens in {total:.1f} s with {args.jobs} jobs: {doc['kitchens_per_second']:.2f} kitchens/s; "
          f"1,000 kitchens would take {doc['projected_seconds_for_1000'] / 60:.1f} min")


if __name__ == "__main__":
    main()
