"""The robustness benchmark (issue #18): the command line's defaults on kitchens nobody tuned them for.

Does ``kitchen-sim train --kitchens K --seed S`` solve kitchens that were never used to choose its
settings?

Two disjoint sets of generated kitchens, of the same task families and shapes, none of them bundled:
the *tuning* set (generator seed 300), on which defaults may be chosen, and the *judging* set (seed
400), on which they are only judged. Every kitchen of the chosen set is trained per kitchen, once per
seed, with each chosen setting:

- ``default``: the command line's defaults, built by ``agent.cli.config_from_args`` from
  ``train --kitchens K --seed S`` exactly as a user's command is;
- ``previous``: the command line's defaults before issue #18 (`PREVIOUS`);
- ``default+FIELD=VALUE,...``: the defaults with some fields changed, for tuning.

A run's verdict comes from the run's own ``eval.json`` (the planner's optimum judges the greedy
policy's rollout from the fixed start; training never sees it). Results are appended to
``--out``/results.jsonl as each run ends, so an interrupted benchmark resumes where it stopped;
the tables are printed from that file (``--report`` prints them without training).

    python benchmarks/robustness.py --set judging --settings 'default;previous' --seeds 0,1,2 --jobs 2

On the 2-core VM the judging set takes about 40 minutes per setting and seed with ``--jobs 2``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import re
import shutil
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from kitchen_sets import kitchen_set

from agent.cli import config_from_args, register
from agent.config import TrainConfig
from kitchen_sim.core.files import write_text_atomically

SETS = {"tuning": 300, "judging": 400}
"""Generator seed of each kitchen set; the two seeds' kitchens never coincide."""

PREVIOUS: dict[str, Any] = {
    "reward": "potential", "obs_mode": "goal", "train_start": "alternate", "n_step": 3, "lr": 1e-3,
    "eps_decay": 30_000.0, "patience": 1, "plateau": 300, "subgoal_starts": True, "eval_target": True,
    "restarts": 2, "restart_unsolved": 0.25, "until_optimal": True,
}
"""The command line's per-kitchen defaults before issue #18 (``agent.config.TUNED`` at commit ab7d6c8)."""

BANDS = ((3, 7), (8, 12), (13, 16), (17, 30))
"""Optimum-length bands of the report."""


def config_for(setting: str, kitchen: str, seed: int) -> TrainConfig:
    """Build the config of one run of a setting.

    Args:
        setting: ``default``, ``previous`` or ``default+FIELD=VALUE,...`` (values in JSON).
        kitchen: The kitchen's spec path or bundled name.
        seed: The run's seed.

    Returns:
        The config ``kitchen-sim train`` would build, with the setting's changes.

    Raises:
        ValueError: For a setting of another form, or a bad field or value.
    """
    if setting == "previous":
        return TrainConfig(kitchens=(kitchen,), seed=seed, **PREVIOUS)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    config = config_from_args(parser.parse_args(["train", "--kitchens", kitchen, "--seed", str(seed)]))
    base, _, changes = setting.partition("+")
    if base != "default":
        raise ValueError(f"--settings: {setting!r} is not default, previous or default+FIELD=VALUE,...")
    values = {}
    # A value may hold commas itself (hidden=[128,128]): split only before the next FIELD=.
    for change in filter(None, re.split(r",(?=[a-z_]+=)", changes)):
        name, _, text = change.partition("=")
        try:
            values[name] = json.loads(text)
        except json.JSONDecodeError:
            raise ValueError(f"--settings: {name}: {text!r} is not a JSON value") from None
    return dataclasses.replace(config, **values)


def one_run(setting: str, config_doc: dict[str, Any], run_dir: str, keep: bool) -> dict[str, Any]:
    """Train one kitchen with one setting and seed, in a worker process.

    Args:
        setting: The setting's label, for the row.
        config_doc: The run's config, as `TrainConfig.to_json` gives it (the scheduler built it once).
        run_dir: The run's directory, which must not hold a run.
        keep: Keep the directory afterwards.

    Returns:
        The run's row: its config digest, verdict, actions, episodes, restarts, env steps and seconds.
    """
    # Imported here: torch loads in the worker, not in the process that only schedules and reports.
    from agent.evaluate import Rollout, is_optimal
    from agent.train import train

    config = TrainConfig.from_json(config_doc)
    kitchen, seed = config.kitchens[0], config.seed
    started = time.perf_counter()
    doc = train(config, Path(run_dir), progress=False)
    wall = time.perf_counter() - started
    result, training = doc["kitchens"][0], doc["training"][0]
    with open(Path(run_dir) / "metrics.csv", newline="") as f:
        env_steps = sum(int(row["actions"]) for row in csv.DictReader(f))
    if not keep:
        shutil.rmtree(run_dir)
    rollout = Rollout(result["success"], result["actions"], result["fails"], 0.0)
    optimal = is_optimal(rollout, result["optimal_actions"])
    return {"setting": setting, "kitchen": kitchen, "seed": seed, "digest": config.digest(),
            "success": result["success"], "optimal": optimal, "actions": result["actions"], "fails": result["fails"],
            "optimal_actions": result["optimal_actions"], "episodes": training["episodes"],
            "restarts": training["restarts"], "stopped_by": training["stopped_by"], "env_steps": env_steps,
            "train_s": round(training["wall_clock_s"], 1), "wall_clock_s": round(wall, 1)}


def excess(row: dict[str, Any]) -> float:
    """Return the actions above the optimum of a successful run; infinite for one that never succeeded.

    Args:
        row: A run's row.

    Returns:
        The excess (a run with failed actions is not optimal even at +0; the report lists it).
    """
    return row["actions"] - row["optimal_actions"] if row["success"] else float("inf")


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Return the issue's figures over some runs.

    Args:
        rows: Runs' rows, at least one.

    Returns:
        Runs, share optimal, runs never successful, worst excess, median and most seconds, median env steps.
    """
    walls = [r["wall_clock_s"] for r in rows]
    worst = max(excess(r) for r in rows)
    return {"runs": len(rows), "optimal": sum(r["optimal"] for r in rows) / len(rows),
            "unsolved": sum(not r["success"] for r in rows), "worst_excess": worst,
            "median_s": statistics.median(walls), "max_s": max(walls),
            "median_steps": int(statistics.median(r["env_steps"] for r in rows))}


def miss(row: dict[str, Any], meta: dict[str, dict[str, Any]]) -> str:
    """Name a run that was not optimal, and how: ``gen-400-0008 s0 (12/11)``, ``(8/8, 1 fails)`` or ``(never)``."""
    if not row["success"]:
        how = "never"
    else:
        how = f"{row['actions']}/{row['optimal_actions']}" + (f", {row['fails']} fails" if row["fails"] else "")
    return f"{meta[row['kitchen']]['name']} s{row['seed']} ({how})"


def report(rows: list[dict[str, Any]], meta: dict[str, dict[str, Any]]) -> str:
    """Return Markdown tables: each setting by family and by optimum band, then the issue's verdict.

    Args:
        rows: Runs' rows.
        meta: Each kitchen's metadata from `kitchen_sets.kitchen_set` (name and family).

    Returns:
        The tables and verdict lines.
    """
    lines = []
    for setting in dict.fromkeys(r["setting"] for r in rows):
        mine = [r for r in rows if r["setting"] == setting]
        seeds = sorted({r["seed"] for r in mine})
        lines += [f"\n**{setting}** ({len(mine)} runs: {len({r['kitchen'] for r in mine})} kitchens x seeds "
                  f"{','.join(map(str, seeds))})\n",
                  "| group | runs | optimal | never succeeded | worst excess | median s | max s | median env steps |",
                  "|---|---|---|---|---|---|---|---|"]
        groups: dict[str, list[dict[str, Any]]] = {}
        for r in mine:
            groups.setdefault(meta[r["kitchen"]]["family"], []).append(r)
        for lo, hi in BANDS:
            band = [r for r in mine if lo <= r["optimal_actions"] <= hi]
            if band:
                groups[f"optimum {lo}-{hi}"] = band
        groups["all"] = mine
        for name, group in groups.items():
            s = summary(group)
            worst = "-" if s["worst_excess"] == float("inf") else f"+{s['worst_excess']:g}"
            lines.append(f"| {name} | {s['runs']} | {s['optimal']:.0%} | {s['unsolved']} | {worst} | "
                         f"{s['median_s']:.0f} | {s['max_s']:.0f} | {s['median_steps']:,} |")
        s = summary(mine)
        verdict = [f"optimal in {s['optimal']:.1%} of runs (goal >= 95%)",
                   f"{s['unsolved']} runs never succeeded (goal 0)",
                   "worst: a run never succeeded (goal: <= 2 actions above the optimum)"
                   if s["unsolved"] else f"worst {s['worst_excess']:g} actions above the optimum (goal <= 2)",
                   f"slowest run {s['max_s']:.1f} s (goal <= 600)"]
        lines.append("\n" + "; ".join(verdict) + ".")
        misses = [miss(r, meta) for r in mine if not r["optimal"]]
        if misses:
            lines.append("Not optimal: " + ", ".join(misses) + ".")
    return "\n".join(lines)


def main() -> None:
    """Run the benchmark."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", choices=SETS, default="judging")
    p.add_argument("--count", type=int, default=42, help="kitchens of the set (6 per family; default 42)")
    p.add_argument("--settings", default="default;previous",
                   help="';'-separated: default, previous, default+FIELD=VALUE,... (see the module docstring)")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--only", default=None, help="comma-separated kitchen names of the set (default: all)")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (one process each)")
    p.add_argument("--kitchens-dir", default="runs/robustness-kitchens")
    p.add_argument("--out", default="runs/robustness")
    p.add_argument("--keep", action="store_true", help="keep each run's directory")
    p.add_argument("--report", action="store_true", help="only print the tables of the runs recorded so far")
    args = p.parse_args()
    meta = kitchen_set(SETS[args.set], args.count, None, Path(args.kitchens_dir) / args.set, jobs=args.jobs)
    if args.only:
        names = set(args.only.split(","))
        meta = {k: m for k, m in meta.items() if m["name"] in names}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    settings = [s for s in args.settings.split(";") if s]
    try:
        seeds = [int(s) for s in args.seeds.split(",")]
    except ValueError:
        p.exit(2, f"robustness.py: error: --seeds: {args.seeds!r} is not comma-separated integers\n")
    try:
        done = read_rows(results)
    except ValueError as exc:
        p.exit(2, f"robustness.py: error: {exc}\n")
    # A run is known by its config's digest, not its setting's label: a label such as "default"
    # names other configs once the defaults change, and two labels of one config train once.
    try:
        configs = {(s, k, seed): config_for(s, k, seed) for seed in seeds for s in settings for k in meta}
    except (TypeError, ValueError) as exc:
        message = str(exc) if str(exc).startswith("--settings") else f"--settings: {exc}"
        p.exit(2, f"robustness.py: error: {message}\n")
    wanted = {key: config.digest() for key, config in configs.items()}
    known = {(r["digest"], r["kitchen"], r["seed"]): r for r in done}
    todo = {(d, k, seed): (s, configs[s, k, seed]) for (s, k, seed), d in wanted.items() if (d, k, seed) not in known}
    if not args.report and todo:
        print(f"{len(todo)} runs to go ({len(known)} recorded in {results})", file=sys.stderr, flush=True)
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn"), max_tasks_per_child=1) as pool:
            futures = []
            for (digest, k, seed), (s, config) in todo.items():
                run_dir = out / "runs" / f"{hashlib.sha256(repr((digest, k, seed)).encode()).hexdigest()[:12]}"
                # Not recorded, so a directory left here is an interrupted run's: start it again.
                shutil.rmtree(run_dir, ignore_errors=True)
                futures.append(pool.submit(one_run, s, config.to_json(), str(run_dir), args.keep))
            for future in as_completed(futures):
                try:
                    row = future.result()
                except BaseException:
                    pool.shutdown(cancel_futures=True)
                    raise
                known[(row["digest"], row["kitchen"], row["seed"])] = row
                with open(results, "a") as f:
                    f.write(json.dumps(row) + "\n")
                verdict = "optimal" if row["optimal"] else ("success" if row["success"] else "NEVER")
                print(f"{row['setting']:<12} {meta[row['kitchen']]['name']} s{row['seed']} {verdict:<8} "
                      f"{row['actions']}/{row['optimal_actions']} episodes={row['episodes']} "
                      f"restarts={row['restarts']} {row['wall_clock_s']} s", file=sys.stderr, flush=True)
    chosen = [{**known[(d, k, seed)], "setting": s} for (s, k, seed), d in wanted.items() if (d, k, seed) in known]
    if chosen:
        print(report(chosen, meta))
    else:
        print(f"no recorded runs in {results} match --set {args.set} --settings {args.settings!r} "
              f"--seeds {args.seeds}", file=sys.stderr)


def read_rows(results: Path) -> list[dict[str, Any]]:
    """Return the rows recorded so far; a last line cut off by an interruption is left out.

    Rows written before rows carried their config's digest are all ``previous`` runs, whose config
    is fixed, so their digest is computed.

    Args:
        results: The ``results.jsonl`` file (it may not exist yet).

    Returns:
        The rows, each with its ``digest``.

    Raises:
        ValueError: For a damaged line other than the last.
    """
    lines = results.read_text().splitlines() if results.is_file() else []
    rows = []
    for i, line in enumerate(lines):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1:
                # Dropped from the file too, or the next row would be appended to the fragment.
                print(f"{results}: dropping its cut-off last line", file=sys.stderr)
                write_text_atomically(results, "".join(f"{kept}\n" for kept in lines[:-1]))
                break
            raise ValueError(f"{results}: line {i + 1} is not JSON") from None
        if "digest" not in row:
            if row["setting"] != "previous":
                raise ValueError(f"{results}: line {i + 1} has no config digest")
            row["digest"] = config_for("previous", row["kitchen"], row["seed"]).digest()
        rows.append(row)
    return rows

if __name__ == "__main__":
    main()
