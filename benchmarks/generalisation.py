"""The generalisation benchmark (issue #17): one multitask policy trained on N generated kitchens,
tested zero-shot on held-out generated kitchens of another seed.

For each observation mode and each N, it trains with the command line's multitask settings
(`TUNED` + `MULTITASK` of `agent.config`, but for the learning rate, ``--lr``, and the exploration
decay, ``--eps-decay``) for a fixed total of episodes (split evenly over the N kitchens), then
evaluates the kept greedy policy from each kitchen's fixed start on its N train kitchens and on the
held-out ones. The planner only judges (the optimal length of each kitchen).
Reported per task family: success (the task done with 0 failed actions) and the optimal-action
ratio (optimal / actions on success, 0 otherwise), each with a seeded percentile bootstrap over
kitchens, and how each rollout ended (`OUTCOMES`). It writes ``results.json`` into ``--out`` and,
with ``--plot``, the curve of held-out success against N.

    python benchmarks/generalisation.py --ns 16,64 --modes egocentric --families close,medium \\
        --out runs/generalisation --plot docs/images/generalisation.png

Kitchens are generated once into ``--kitchens-dir`` (train seed and test seed apart) and reused.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np
from kitchen_sets import kitchen_set

from agent.config import MULTITASK, TUNED, TrainConfig
from agent.evaluate import evaluate_kitchens
from agent.train import train

SINGLE_GOAL = ("close", "medium", "far", "out-of-sight")
OUTCOMES = ("success", "completed with fails", "ran out, 0 fails", "ran out, with fails")
"""How a greedy rollout ended: "ran out, 0 fails" is 100 moves without finishing, a wander or a loop."""


def outcome(row: dict[str, Any]) -> str:
    """Return which of `OUTCOMES` a zero-shot row is."""
    if row["success"]:
        return OUTCOMES[0]
    if row["completed"]:
        return OUTCOMES[1]
    return OUTCOMES[2] if row["fails"] == 0 else OUTCOMES[3]


def bootstrap(values: list[float], rng: np.random.Generator, n: int = 2000) -> tuple[float, float, float]:
    """Mean and 95 % percentile bootstrap interval over kitchens."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return (float("nan"),) * 3
    means = x[rng.integers(len(x), size=(n, len(x)))].mean(axis=1)
    return float(x.mean()), float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))


def summarise(rows: list[dict[str, Any]], families: dict[str, str], seed: int) -> dict[str, Any]:
    """Per family (and all): kitchens, success and optimal-action ratio with bootstrap intervals."""
    rng = np.random.default_rng(seed)
    by_name = {Path(k).stem: f for k, f in families.items()}
    out = {}
    for family in (*sorted(set(by_name.values())), "all"):
        chosen = [r for r in rows if family == "all" or by_name[r["name"]] == family]
        out[family] = {"kitchens": len(chosen),
                       "success": bootstrap([float(r["success"]) for r in chosen], rng),
                       "optimal_ratio": bootstrap([r["optimal_ratio"] for r in chosen], rng),
                       "outcomes": {o: sum(outcome(r) == o for r in chosen) for o in OUTCOMES}}
    return out


def run_point(mode: str, n: int, train_set: dict[str, str], test: dict[str, str], args: argparse.Namespace) -> dict:
    """Train one policy on ``train_set`` and evaluate it on ``train_set`` and ``test``."""
    run_dir = Path(args.out) / f"{mode}-n{n}"
    episodes = max(1, args.episodes // n)
    values = {**TUNED, **MULTITASK, "kitchens": tuple(train_set), "protocol": "multitask", "obs_mode": mode,
              "episodes": episodes, "until_optimal": False, "eval_interval": episodes, "seed": args.seed,
              "eps_decay": args.eps_decay, "checkpoint_interval": max(episodes, 1),
              "lr": args.lr,
              "extra": {"benchmark": "generalisation"}}
    config = TrainConfig(**values)
    started = time.perf_counter()
    if not (run_dir / "eval.json").is_file():
        train(config, run_dir)
    train_s = time.perf_counter() - started
    played, actions = 0, 0
    with open(run_dir / "metrics.csv") as metrics:
        next(metrics)
        for line in metrics:
            played += 1
            actions += int(line.split(",")[5])
    started = time.perf_counter()
    on_train = evaluate_kitchens(run_dir, list(train_set))
    on_test = evaluate_kitchens(run_dir, list(test))
    eval_s = time.perf_counter() - started
    return {"mode": mode, "n": n, "episodes_per_kitchen": episodes, "episodes": played, "env_steps": actions,
            "train_wall_clock_s": round(train_s, 1), "eval_wall_clock_s": round(eval_s, 1),
            "max_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "train": summarise(on_train["kitchens"], train_set, args.seed),
            "test": summarise(on_test["kitchens"], test, args.seed),
            "train_rows": on_train["kitchens"], "test_rows": on_test["kitchens"]}


def plot(results: list[dict], path: Path) -> None:
    """Held-out success against N, one line per mode, with the bootstrap intervals."""
    # Imported here: matplotlib only for the figure.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for mode in sorted({r["mode"] for r in results}):
        points = sorted((r["n"], r["test"]["all"]["success"]) for r in results if r["mode"] == mode)
        ns = [p[0] for p in points]
        mean = [p[1][0] for p in points]
        err = [[p[1][0] - p[1][1] for p in points], [p[1][2] - p[1][0] for p in points]]
        ax.errorbar(ns, mean, yerr=err, marker="o", capsize=3, label=mode)
    ax.set_xscale("log", base=2)
    ax.set_xlabel("training kitchens N")
    ax.set_ylabel("held-out success (0 fails)")
    ax.set_ylim(-0.02, 1.02)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main() -> None:
    """Run the benchmark."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ns", default="16,64", help="comma-separated N (default 16,64; the issue asks 4,16,64,256)")
    p.add_argument("--modes", default="egocentric")
    p.add_argument("--families", default=",".join(SINGLE_GOAL))
    p.add_argument("--train-seed", type=int, default=100)
    p.add_argument("--test-seed", type=int, default=200)
    p.add_argument("--test-count", type=int, default=200, help="held-out kitchens")
    p.add_argument("--episodes", type=int, default=4800, help="total training episodes per point, split over N")
    p.add_argument("--eps-decay", type=float, default=80_000.0, help="exploration decay constant, env steps")
    # 5e-4, the bundled multitask setting, fell from 9 to 5 of 16 train kitchens as exploration faded
    # (docs/generalisation.md); 1e-4 kept climbing.
    p.add_argument("--lr", type=float, default=1e-4, help="learning rate (default 1e-4)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--kitchens-dir", default="runs/generalisation-kitchens")
    p.add_argument("--out", default="runs/generalisation")
    p.add_argument("--plot", default=None, help="PNG of held-out success against N")
    p.add_argument("--merge", default=None, help="comma-separated results.json files to merge into --out and plot")
    args = p.parse_args()
    if args.merge:
        merged = [r for f in args.merge.split(",") for r in json.loads(Path(f).read_text())]
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "results.json").write_text(json.dumps(merged, indent=1))
        if args.plot:
            plot(merged, Path(args.plot))
        return
    families = tuple(args.families.split(","))
    ns = [int(n) for n in args.ns.split(",")]
    root = Path(args.kitchens_dir)
    train_all = {k: m["family"] for k, m in kitchen_set(args.train_seed, max(ns), families,
                                                        root / f"seed{args.train_seed}").items()}
    test = {k: m["family"] for k, m in kitchen_set(args.test_seed, args.test_count, families,
                                                   root / f"seed{args.test_seed}").items()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results_path = out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.is_file() else []
    for mode in args.modes.split(","):
        for n in ns:
            if any(r["mode"] == mode and r["n"] == n for r in results):
                continue
            train_set = dict(list(train_all.items())[:n])
            result = run_point(mode, n, train_set, test, args)
            results = [r for r in (json.loads(results_path.read_text()) if results_path.is_file() else [])
                       if not (r["mode"] == mode and r["n"] == n)] + [result]
            results_path.write_text(json.dumps(results, indent=1))
            t, h = result["train"]["all"], result["test"]["all"]
            print(f"{mode:<10} N={n:<4} steps={result['env_steps']:<7} train {result['train_wall_clock_s']} s  "
                  f"train success {t['success'][0]:.2f} ratio {t['optimal_ratio'][0]:.2f}  "
                  f"held-out success {h['success'][0]:.2f} ratio {h['optimal_ratio'][0]:.2f}", flush=True)
    if args.plot:
        plot(results, Path(args.plot))


if __name__ == "__main__":
    main()
