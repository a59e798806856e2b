"""The continual-learning benchmark (issue #20): kitchens learned one after another, against multitask.

One goal-observation network learns the kitchens in order (``kitchen-sim train --protocol
sequential``), with every strategy of ``--strategies``, on every seed of ``--seeds``, and once more
in the reversed order on ``--reversed-seed``. Beside them, ``multitask`` trains one network on the
same kitchens at once, on the same seeds: the upper bound. And each kitchen is trained from scratch
on each of those seeds, as the per-kitchen run an adaptation run compares with
(`agent.adaptation.scratch_config`), for forward transfer FT. Every run is what ``kitchen-sim train
--protocol P --kitchens K --seed S [--strategy X] [--episodes N]`` would run.

Each group (a strategy in one order, or multitask) is a sweep (`agent.sweep.engine.run_sweep`, on a
local Ray with ``--jobs`` CPUs) in ``--out``/GROUP/SELECTION/, SELECTION naming the seeds and a
digest of the sweep, since a sweep directory holds one spec only. Running the same command again
reads finished runs back and resumes interrupted ones from their checkpoints; ``--report`` trains
nothing and reports the runs of the chosen groups found in any of their sweep directories.

Per group, over its seeds: P, F, BWT and FWT of each run's ``continual.json``, for the success score
and the optimal-action ratio (`agent.continual_metrics`), as means with 90 % percentile bootstrap
intervals over seeds (`bootstrap_interval`: numpy's ``default_rng(0)``, not rliable, whose bootstrap
draws from numpy's global generator whatever ``random_state`` it is given); the share of
kitchen x seed pairs whose final greedy rollout is optimal with 0 fails (the issue's P >= 0.95);
the share of probed updates that raised the earlier kitchens' loss; FT (`add_forward_transfer`); env
steps and wall-clock per run. Multitask's runs are scored from their ``eval.json``
(`agent.sweep.summary.read_trials`). The report is printed and written to ``--out``/report.md.

    python benchmarks/continual.py --jobs 2
    python benchmarks/continual.py --kitchens grab-apple,coffee-on --seeds 0 --strategies finetune,replay \\
        --episodes 40 --jobs 1 --out /tmp/cont-check

How long it takes: docs/continual.md.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import sys
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from agent.adaptation import scratch_config
from agent.config import STRATEGIES
from agent.continual_metrics import episode_transfer
from agent.kitchens import parse_kitchens
from agent.rundir import CONTINUAL, EVAL, budget_episodes, episodes_to_optimal, read_config, row_is_optimal
from agent.sweep.spec import SweepSpec, SweepSpecError, build_spec, parse_seeds, trial_config, trials
from agent.sweep.summary import TRIALS, read_trials
from agent.sweep.trial import run_metrics
from kitchen_sim.core.errors import KitchenSimError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.scenes import KITCHEN_NAMES, display_name

METRICS = ("P", "F", "BWT", "FWT")
SCORES = {"success": "success (completed with 0 fails)", "optimal_ratio": "optimal-action ratio"}
"""The two scores of ``continual.json``, with how the report names them."""
MULTITASK = "multitask"
FROM_SCRATCH = "from scratch"
"""The group of per-kitchen runs that forward transfer FT compares each phase with."""
CONFIDENCE = 0.90
BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0
REPORT = "report.md"


@dataclass(frozen=True)
class Group:
    """One row of the report: one strategy's runs in one order, or the multitask bound.

    Attributes:
        label: The row's name: ``replay``, ``replay reversed`` or ``multitask``.
        key: Its directory under ``--out``.
        spec: Its sweep.
    """

    label: str
    key: str
    spec: SweepSpec


def groups(kitchens: Sequence[str], seeds: Sequence[int], reversed_seed: int, strategies: Sequence[str],
           episodes: int | None, *, multitask: bool = True) -> list[Group]:
    """Return the benchmark's sweeps: each strategy in order and reversed, then multitask.

    Args:
        kitchens: The sequence, in order (bundled names or spec paths).
        seeds: Run seeds of the ordered sequence and of multitask.
        reversed_seed: The one seed of the reversed sequence.
        strategies: Sequential strategies.
        episodes: Most episodes per phase (multitask: per kitchen), or None for the command line's.
        multitask: Whether to include the multitask bound, which no strategy changes.

    Returns:
        The groups, in the report's order.

    Raises:
        SweepSpecError: If a run's config does not build, naming the flag.
    """
    budget = {} if episodes is None else {"episodes": [episodes]}
    out = []
    for strategy in strategies:
        fields = {"strategy": [strategy], **budget}
        out.append(Group(strategy, strategy, _spec("sequential", kitchens, seeds, fields)))
        out.append(Group(f"{strategy} reversed", f"{strategy}-reversed",
                         _spec("sequential", kitchens[::-1], [reversed_seed], fields)))
    if multitask:
        out.append(Group(MULTITASK, MULTITASK, _spec(MULTITASK, kitchens, seeds, budget)))
    if strategies:
        out.append(Group(FROM_SCRATCH, "from-scratch", build_spec(
            seeds=sorted({*seeds, reversed_seed}), protocols=["per-kitchen"], kitchens=[",".join(kitchens)],
            fields=_scratch_fields(kitchens, budget))))
    return out


def _scratch_fields(kitchens: Sequence[str], budget: dict[str, list[Any]]) -> dict[str, list[Any]]:
    """The grid fields that make a per-kitchen trial the from-scratch run of a sequential one (`scratch_config`)."""
    sequential = trial_config("sequential", tuple(kitchens), 0, {name: values[0] for name, values in budget.items()})
    scratch = scratch_config(sequential, kitchens[0]).to_json()
    plain = trial_config("per-kitchen", tuple(kitchens[:1]), 0, {}).to_json()
    return {name: [value] for name, value in scratch.items()
            if name not in ("kitchens", "protocol", "seed") and value != plain[name]}


def _spec(protocol: str, kitchens: Sequence[str], seeds: Sequence[int], fields: dict[str, list[Any]]) -> SweepSpec:
    return build_spec(seeds=list(seeds), protocols=[protocol], kitchens=[",".join(kitchens)], fields=fields)


def sweep_dir(root: Path, group: Group) -> Path:
    """Return a group's sweep directory: ``root/GROUP/seeds0,1,2-1a2b3c4d`` (the digest is the spec's)."""
    digest = hashlib.sha256(json.dumps(group.spec.to_json(), sort_keys=True).encode()).hexdigest()[:8]
    return root / group.key / f"seeds{','.join(map(str, group.spec.seeds))}-{digest}"


def group_runs(group: Group, root: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """Read a group's finished runs from every sweep directory of the group.

    Args:
        group: The group.
        root: ``--out``.

    Returns:
        `run_scores` of each of the spec's trials that has finished in any of them, in the spec's
        order, and the ids of those that have not.
    """
    wanted = [t.id for t in trials(group.spec)]
    found: dict[str, dict[str, Any]] = {}
    base = root / group.key
    for sweep in sorted(p for p in base.iterdir() if p.is_dir()) if base.is_dir() else []:
        records: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for row in read_trials(sweep)[0]:
            records[row["trial"]].append(row)
        # The same trial in two sweeps is the same config trained twice: either will do.
        found.update({t: run_scores(sweep / TRIALS / t, rows) for t, rows in records.items()
                      if t in wanted and t not in found})
    return [found[t] for t in wanted if t in found], [t for t in wanted if t not in found]


def run_scores(trial_dir: Path, records: list[dict[str, Any]]) -> dict[str, Any]:
    """Score one finished run: a sequential run from its ``continual.json``, multitask from its ``eval.json``.

    Args:
        trial_dir: The run directory.
        records: Its `agent.sweep.trial.kitchen_records`.

    Returns:
        ``seed``, ``env_steps`` and ``wall_clock_s`` of the run; per score of `SCORES` the metrics
        it has (multitask: P only); ``optimal``, the share of kitchens whose final greedy rollout is
        optimal with 0 fails; sequential runs also ``loss_raised``, the share of probed updates that
        raised the earlier kitchens' loss (None when none was probed).
    """
    config = read_config(trial_dir)
    run = {"seed": config.seed, "env_steps": sum(r["env_steps"] for r in records),
           "wall_clock_s": run_metrics(config, records)["wall_clock_s"]}
    if config.protocol == "sequential":
        doc = json.loads((trial_dir / CONTINUAL).read_text())
        final = doc["evaluations"]["phases"][-1]
        training = {t["name"]: t for t in json.loads((trial_dir / EVAL).read_text())["training"]}
        to_optimal = []
        for name, rows in zip(doc["phases"], doc["evaluations"]["phases"], strict=True):
            # One pass (the benchmark has no --repeat): the kitchen's training record is its phase's, and
            # the row scored as the phase ended says whether it ended optimal.
            row = next(r for r in rows if r["name"] == name)
            to_optimal.append((name, episodes_to_optimal(row, training[name])))
        return {**run, **{s: {m: doc[s][m] for m in METRICS} for s in SCORES if s in doc},
                "optimal": _mean([row_is_optimal(r) for r in final]),
                "loss_raised": doc["loss_raised"]["fraction"], "to_optimal": to_optimal,
                "budget": budget_episodes(config)}
    clean = [r["success"] and r["fails"] == 0 for r in records]
    return {**run, "to_optimal": [(r["kitchen"], r["episodes_to_optimal"]) for r in records],
            "budget": budget_episodes(config),
            "success": {"P": _mean(clean)},
            "optimal_ratio": {"P": _mean([r["optimal_actions"] / r["actions"] if ok else 0.0
                                          for r, ok in zip(records, clean, strict=True)])},
            "optimal": _mean([r["optimal"] for r in records])}


def collect(chosen: list[Group], root: Path) -> tuple[dict[str, dict[str, Any]], dict[str, int], list[str]]:
    """Read every group's finished runs and summarise them, the sequential ones with their FT.

    Args:
        chosen: The groups.
        root: ``--out``.

    Returns:
        `summary` by group label, the runs each group asks for, and the ids of the trials not finished.
    """
    finished, wanted, unfinished = {}, {}, []
    for group in chosen:
        finished[group.label], missing = group_runs(group, root)
        wanted[group.label] = len(finished[group.label]) + len(missing)
        unfinished += missing
    for group in chosen:
        if group.spec.protocols == ("sequential",):
            add_forward_transfer(finished[group.label], finished.get(FROM_SCRATCH, []))
    return {label: summary(runs) for label, runs in finished.items()}, wanted, unfinished


def add_forward_transfer(runs: list[dict[str, Any]], scratch: list[dict[str, Any]]) -> None:
    """Give each sequential run its forward transfer FT against the from-scratch runs of its seed.

    FT of a run is the mean, over its phases after the first, of `episode_transfer`: 1 − the phase's
    episodes to optimal (when its kitchen's rollout at the phase's end is optimal with 0 fails) over
    the from-scratch run's, each charged its own most episodes (`budget_episodes`) when never
    optimal. A run whose seed lacks a from-scratch run of one of its kitchens gets none.

    Args:
        runs: `run_scores` of a sequential group's runs, given ``FT`` in place.
        scratch: `run_scores` of the from-scratch group's runs (one kitchen each).
    """
    by = {(r["to_optimal"][0][0], r["seed"]): (r["to_optimal"][0][1], r["budget"]) for r in scratch}
    for run in runs:
        later = run["to_optimal"][1:]
        if all((name, run["seed"]) in by for name, _ in later):
            run["FT"] = _mean([episode_transfer(e, by[name, run["seed"]][0], run["budget"], by[name, run["seed"]][1])
                               for name, e in later])


def bootstrap_interval(values: Sequence[float]) -> dict[str, float]:
    """Return the mean over seeds with its 90 % percentile bootstrap interval.

    The seeds are resampled `BOOTSTRAP_REPS` times by ``numpy.random.default_rng(BOOTSTRAP_SEED)``,
    so the same values always give the same interval, and numpy's global generator is not touched.

    Args:
        values: One value per seed, at least one.

    Returns:
        ``mean``, ``low``, ``high`` and ``n``.
    """
    x = np.asarray(values, dtype=float)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    means = x[rng.integers(len(x), size=(BOOTSTRAP_REPS, len(x)))].mean(axis=1)
    tail = (1 - CONFIDENCE) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return {"mean": float(x.mean()), "low": float(low), "high": float(high), "n": len(x)}


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Return a group's figures over its runs (seeds).

    Args:
        runs: `run_scores` of the group's finished runs.

    Returns:
        ``runs`` and ``seeds`` (each once: a from-scratch group has a run per kitchen and seed); per
        score of `SCORES` and metric, `bootstrap_interval` or None (no run has it); the same for
        ``optimal``, ``loss_raised`` and ``FT``; ``env_steps`` and
        ``wall_clock_s``, each ``mean`` and ``total`` over the runs (None without runs).
    """
    def over(values: list[float | None]) -> dict[str, float] | None:
        given = [v for v in values if v is not None]
        return bootstrap_interval(given) if given else None

    doc: dict[str, Any] = {"runs": len(runs), "seeds": sorted({r["seed"] for r in runs})}
    for score in SCORES:
        doc[score] = {m: over([r.get(score, {}).get(m) for r in runs]) for m in METRICS}
    doc["optimal"] = over([r["optimal"] for r in runs])
    doc["loss_raised"] = over([r.get("loss_raised") for r in runs])
    doc["FT"] = over([r.get("FT") for r in runs])
    for cost in ("env_steps", "wall_clock_s"):
        values = [r[cost] for r in runs]
        doc[cost] = {"mean": _mean(values), "total": sum(values)} if runs else None
    return doc


def comparison(summaries: dict[str, dict[str, Any]], strategies: Sequence[str]) -> dict[str, Any] | None:
    """Compare the best strategy, in the sequence's order, with multitask.

    Args:
        summaries: `summary` by group label.
        strategies: The strategies, in the order that breaks ties.

    Returns:
        ``best`` (most kitchen x seed pairs optimal at the end, then least forgetting of success),
        its ``optimal`` and multitask's, their ``difference`` and both ``env_steps`` per run; None
        while either side has no finished run.
    """
    ran = [s for s in strategies if summaries[s]["runs"]]
    multitask = summaries.get(MULTITASK)
    if not ran or not multitask or not multitask["runs"]:
        return None
    best = max(ran, key=lambda s: (summaries[s]["optimal"]["mean"], -summaries[s]["success"]["F"]["mean"]))
    mine, theirs = summaries[best]["optimal"]["mean"], multitask["optimal"]["mean"]
    return {"best": best, "optimal": mine, "multitask": theirs, "difference": mine - theirs,
            "env_steps": summaries[best]["env_steps"]["mean"], "multitask_env_steps": multitask["env_steps"]["mean"]}


def report(chosen: list[Group], summaries: dict[str, dict[str, Any]], wanted: dict[str, int],
           unfinished: list[str], strategies: Sequence[str]) -> str:
    """Return the report as Markdown: a table per score, the comparison, and what has not finished.

    Args:
        chosen: The groups, in order.
        summaries: `summary` by group label.
        wanted: Runs each group asks for, by label.
        unfinished: Trial ids not finished.
        strategies: The strategies, for `comparison`.

    Returns:
        Markdown text.
    """
    names = " → ".join(display_name(k) for k in chosen[0].spec.kitchens[0])
    lines = [f"# Continual benchmark: {names}", "",
             f"Means over seeds with {CONFIDENCE:.0%} percentile bootstrap intervals ({BOOTSTRAP_REPS:,} resamples "
             f"of the seeds, numpy default_rng({BOOTSTRAP_SEED})); one run shows its value alone. P, F, BWT, FWT as "
             "in docs/continual.md. *optimal at end*: kitchen x seed pairs whose final greedy rollout is optimal "
             "with 0 fails. *loss raised*: probed updates that raised the earlier kitchens' loss. *FT*: 1 - a "
             "phase's episodes to optimal over its kitchen's from-scratch run's (same seed, a budget charged "
             "when never), averaged over the phases after the first. Multitask and the from-scratch runs have "
             "no phases, so no F, BWT, FWT or FT."]
    for score, title in SCORES.items():
        costs = score == "success"
        lines += ["", f"## {title}", "",
                  "| group | seeds (runs) | P | F | BWT | FWT |"
                  + (" FT | optimal at end | loss raised | env steps per run | wall-clock per run (all runs) |"
                     if costs else ""),
                  "|---|---|---|---|---|---|" + ("---|---|---|---|---|" if costs else "")]
        for group in chosen:
            s = summaries[group.label]
            cells = [group.label, f"{','.join(map(str, s['seeds'])) or '-'} ({s['runs']}/{wanted[group.label]})",
                     *(_cell(s[score][m]) for m in METRICS)]
            if costs:
                steps, clock = s["env_steps"], s["wall_clock_s"]
                cells += [_cell(s["FT"]), _cell(s["optimal"]), _cell(s["loss_raised"]),
                          "-" if steps is None else f"{steps['mean']:,.0f}",
                          "-" if clock is None else f"{clock['mean']:.0f} s ({clock['total']:.0f} s)"]
            lines.append("| " + " | ".join(cells) + " |")
    versus = comparison(summaries, strategies)
    if versus is not None:
        lines += ["", f"Best strategy: **{versus['best']}**, optimal at end on {versus['optimal']:.0%} of kitchen x "
                  f"seed pairs against multitask's {versus['multitask']:.0%}: "
                  f"{100 * versus['difference']:+.0f} points (goal: within 5, and >= 95 %). Env steps per run: "
                  f"{versus['env_steps']:,.0f} against multitask's {versus['multitask_env_steps']:,.0f}."]
    if unfinished:
        lines += ["", f"Not finished, not counted: {', '.join(unfinished)}."]
    return "\n".join(lines) + "\n"


def _cell(value: dict[str, float] | None) -> str:
    if value is None:
        return "-"
    if value["n"] == 1:
        return f"{value['mean']:.2f}"
    return f"{value['mean']:.2f} [{value['low']:.2f}, {value['high']:.2f}]"


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values)


def main() -> None:
    """Run the benchmark, or report it (``--report``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kitchens", default=",".join(KITCHEN_NAMES),
                   help="the sequence, in order (as train's --kitchens; default the five bundled kitchens)")
    p.add_argument("--seeds", default="0-4", help="'0-4' or '0,1,2' (default 0-4)")
    p.add_argument("--reversed-seed", type=int, default=0, help="the seed of the reversed order (default 0)")
    p.add_argument("--strategies", default=",".join(STRATEGIES),
                   help=f"comma-separated (default {','.join(STRATEGIES)})")
    p.add_argument("--episodes", type=int, default=None, help="most episodes per phase (default the command line's)")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (the CPUs Ray gets)")
    p.add_argument("--out", default="runs/continual", help="the sweeps' root: OUT/GROUP/SELECTION/")
    p.add_argument("--report", action="store_true", help="train nothing: report the runs finished so far")
    p.add_argument("--no-multitask", action="store_true",
                   help="leave out the multitask bound (its runs do not depend on --strategies)")
    args = p.parse_args()

    def refuse(message: str) -> NoReturn:
        p.exit(2, f"continual.py: error: {message}\n")

    if args.jobs <= 0:
        refuse(f"--jobs: must be positive, got {args.jobs}")
    if args.reversed_seed < 0:
        refuse(f"--reversed-seed: must be non-negative, got {args.reversed_seed}")
    strategies = tuple(s.strip() for s in args.strategies.split(","))
    unknown = [s for s in strategies if s not in STRATEGIES]
    if unknown or len(set(strategies)) != len(strategies):
        refuse(f"--strategies: expected distinct ones of {', '.join(STRATEGIES)}, got {args.strategies!r}")
    try:
        kitchens = parse_kitchens(args.kitchens)
    except (KitchenSimError, ValueError) as exc:
        refuse(f"--kitchens: {str(exc).removeprefix('--kitchens: ')}")
    if len(kitchens) < 2:
        refuse(f"--kitchens: a sequence needs at least two kitchens, got {args.kitchens!r}")
    try:
        chosen = groups(kitchens, parse_seeds(args.seeds, "--seeds"), args.reversed_seed, strategies, args.episodes,
                        multitask=not args.no_multitask)
    except SweepSpecError as exc:
        refuse(str(exc))
    root = Path(args.out)
    if not args.report:
        import ray

        from agent.sweep.engine import SweepFailedError, SweepInterrupted, check_out, run_sweep

        try:
            for group in chosen:
                check_out(group.spec, sweep_dir(root, group))  # every directory, before anything trains
        except SweepSpecError as exc:
            refuse(str(exc))
        ray.init(num_cpus=args.jobs, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        for group in chosen:
            out = sweep_dir(root, group)
            print(f"{group.label}: {len(trials(group.spec))} runs in {out}", file=sys.stderr, flush=True)
            try:
                run_sweep(group.spec, out)
            except SweepSpecError as exc:
                refuse(str(exc))
            except SweepInterrupted as exc:
                p.exit(130, f"continual.py: interrupted: {exc}\n")
            except SweepFailedError as exc:
                p.exit(1, f"continual.py: {exc}\n")
    summaries, wanted, unfinished = collect(chosen, root)
    if not any(s["runs"] for s in summaries.values()):
        p.exit(1, f"continual.py: no finished runs of these groups under {root}\n")
    text = report(chosen, summaries, wanted, unfinished, strategies)
    print(text, end="")
    write_text_atomically(root / REPORT, text)


if __name__ == "__main__":
    main()
