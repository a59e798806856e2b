"""The learner's part of ``kitchen-sim``: the ``train`` and ``evaluate`` commands, and run policies.

``kitchen_sim.cli`` finds this module through the ``kitchen_sim.cli`` entry point (see
`kitchen_sim.cli.extensions`) and calls `register`, `load_run_policy` and `learner_timer`.
Torch is imported inside these functions, so ``kitchen-sim`` starts without it, and without torch
installed they say what to install.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from agent import require_train_extra
from agent.adaptation import adaptation_config, check_out
from agent.config import (
    MULTITASK,
    OBS_MODES,
    PROTOCOLS,
    SEQUENTIAL_DISTILL,
    START_MODES,
    STRATEGIES,
    TUNED,
    TrainConfig,
    cli_values,
)
from agent.kitchens import parse_kitchens
from agent.rundir import CONTINUAL, kitchen_names, read_config, row_is_optimal
from kitchen_sim.cli import UsageError, emit, seed
from kitchen_sim.core.files import check_writable
from kitchen_sim.episodes.run import RunPolicy
from kitchen_sim.scenes import KITCHEN_NAMES, spec_path

CONFIG_FLAGS = ("episodes", "seed", "obs_mode", "until_optimal", "patience", "plateau", "restarts", "train_start",
                "strategy", "repeat", "memory_size", "ewc_lambda", "distill_weight", "distill_consolidate")
"""The ``train`` flags that set a config field of the same name (a flag left out keeps the protocol's default)."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``train`` and ``evaluate`` commands.

    Args:
        sub: The subparsers to add to.
    """
    defaults = TrainConfig()
    p = sub.add_parser("train", help="train Double-DQN policies (per kitchen, or one multitask policy)")
    p.add_argument("--kitchens", default=None,
                   help="'all' (default), or comma-separated bundled names, scene spec paths and/or directories "
                        "of specs (DIR/: its *.toml and *.json, sorted)")
    p.add_argument("--protocol", choices=PROTOCOLS, default=None,
                   help="per-kitchen (default), multitask, or sequential (one network learns the kitchens in order, "
                        "docs/continual.md)")
    p.add_argument("--strategy", choices=STRATEGIES, default=None,
                   help="sequential: how later phases guard earlier kitchens (default finetune: not at all)")
    p.add_argument("--repeat", type=int, default=None, help="sequential: passes through the kitchens (default 1)")
    p.add_argument("--memory-size", type=int, default=None,
                   help=f"sequential: transitions kept per finished kitchen (default {defaults.memory_size})")
    p.add_argument("--ewc-lambda", type=float, default=None,
                   help=f"sequential, --strategy ewc: the penalty's strength (default {defaults.ewc_lambda:g})")
    p.add_argument("--distill-weight", type=float, default=None,
                   help=f"sequential, --strategy distill: the distillation loss's weight "
                        f"(default {defaults.distill_weight:g})")
    p.add_argument("--distill-consolidate", type=int, default=None, metavar="STEPS",
                   help="sequential, --strategy distill: as a phase ends, at most this many steps of the "
                        "distillation loss alone, until every teacher's greedy actions are the network's "
                        f"(default {SEQUENTIAL_DISTILL['distill_consolidate']}; 0: none)")
    p.add_argument("--from", dest="adapt_from", metavar="RUN", default=None,
                   help="sequential: continue a finished sequential run's network and memories on --kitchens, new "
                        "ones, beside a from-scratch run of each (its other settings are RUN's unless given)")
    p.add_argument("--episodes", type=int, default=None,
                   help=f"most episodes per kitchen and attempt, N (default {defaults.episodes}); a restart "
                        "starts a fresh attempt with the whole budget")
    p.add_argument("--seed", type=seed, default=None, help="run seed (default 0)")
    p.add_argument("--obs-mode", choices=OBS_MODES, default=None,
                   help="observation vector (default goal; --paper: paper; multitask needs goal or egocentric)")
    p.add_argument("--train-start", choices=START_MODES, default=None,
                   help="where training episodes start (default alternate random/fixed; --paper: fixed)")
    p.add_argument("--paper", action="store_true",
                   help="Algorithm 2's settings: Figure 1's reward, fixed starts, lr 1e-4, eps decay 1000, "
                        "1-step targets, patience 3, no plateau stop, no restarts, no sub-goal starts; it still "
                        "stops once optimal unless --no-until-optimal (default: the tuned settings in "
                        "docs/learner.md)")
    p.add_argument("--until-optimal", dest="until_optimal", action="store_true", default=None,
                   help="stop a kitchen once its greedy policy is optimal PATIENCE evaluations in a row (default)")
    p.add_argument("--no-until-optimal", dest="until_optimal", action="store_false",
                   help="train the full N episodes per kitchen, as in the paper")
    p.add_argument("--patience", type=int, default=None,
                   help=f"optimal evaluations in a row (default {TUNED['patience']}; --paper: {defaults.patience})")
    p.add_argument("--plateau", type=int, default=None,
                   help="also stop a kitchen whose best greedy result succeeds and has not improved for this many "
                        f"evaluations (default {TUNED['plateau']}, multitask {MULTITASK['plateau']}; --paper: 0, off)")
    p.add_argument("--restarts", type=int, default=None,
                   help="fresh networks a kitchen may start after a plateau above the optimum, keeping the best "
                        f"policy (default {TUNED['restarts']}, multitask {MULTITASK['restarts']}, sequential 0 but "
                        f"--strategy distill {SEQUENTIAL_DISTILL['restarts']}, whose last attempt's network carries "
                        "on; --paper: 0)")
    p.add_argument("--out", default=None, help="run directory to create (default runs/<protocol>-seed<S>-<time>)")
    p.add_argument("--resume", metavar="RUN_DIR", default=None, help="continue an interrupted run from its checkpoint")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=train_command)
    p = sub.add_parser("evaluate", help="run each kitchen's saved policy greedily against the optimal plan "
                       "(exit 1 if any kitchen is not completed)")
    p.add_argument("run_dir", help="a run directory written by 'kitchen-sim train'")
    p.add_argument("--no-episodes", action="store_true",
                   help="skip recording each kitchen's test episode, GIF and map into RUN_DIR/episodes/")
    p.add_argument("--kitchens", default=None,
                   help="evaluate a multitask run's policy zero-shot on these kitchens instead (as train's "
                        "--kitchens: names, spec paths, DIR/ of specs); records no episodes")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=evaluate_command)
    p = sub.add_parser("sweep", help="run many training runs (seeds x protocols x kitchens x settings, or a search) "
                       "on Ray Tune, locally or on a cluster, and summarise them with intervals (docs/sweeps.md)")
    p.add_argument("spec", nargs="?", metavar="SWEEP.toml",
                   help="the sweep's grid and optional search (docs/sweeps.md); or build one from --seeds, --protocol, "
                        "--kitchens and --episodes")
    p.add_argument("--out", default=None, help="the sweep directory; running the same sweep again continues it")
    p.add_argument("--seeds", default=None, help="without SWEEP.toml: seeds, 'A-B' or 'A,B,C'")
    p.add_argument("--protocol", default=None, help="without SWEEP.toml: per-kitchen (default), multitask, or both "
                   "comma-separated")
    p.add_argument("--kitchens", default=None, help="without SWEEP.toml: as train's --kitchens (default all)")
    p.add_argument("--episodes", type=int, default=None, help="without SWEEP.toml: most episodes per kitchen")
    p.add_argument("--search", choices=("optuna",), default=None,
                   help="search the settings with Optuna and ASHA instead of running the grid")
    p.add_argument("--trials", type=int, default=None, help="with --search: settings to try")
    p.add_argument("--metric", default=None, help="with --search: what to minimise or maximise (docs/sweeps.md)")
    p.add_argument("--address", default=None, help="a Ray cluster to run on (default: RAY_ADDRESS, else a local Ray)")
    p.add_argument("--cpus-per-trial", type=int, default=None, help="CPUs, and torch threads, per trial (default 1)")
    p.add_argument("--report", metavar="SWEEP_DIR", default=None,
                   help="recompute summary.json, summary.md and plots/ from a sweep's trial directories alone")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=sweep_command)


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """Build the run's config from the command line; the CLI turns ``until_optimal`` on by default.

    Args:
        args: Parsed ``train`` arguments.

    Returns:
        The config.
    """
    values = cli_values(args.protocol or "per-kitchen", paper=getattr(args, "paper", False), strategy=args.strategy)
    values["kitchens"] = parse_kitchens(args.kitchens)
    for name in CONFIG_FLAGS:
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return TrainConfig(**values)


def adaptation_config_from_args(args: argparse.Namespace) -> TrainConfig:
    """Build an adaptation run's config (``--from RUN``): RUN's settings, the new kitchens and the flags given.

    Args:
        args: Parsed ``train`` arguments, with ``--from``.

    Returns:
        The config (`agent.adaptation.adaptation_config`).

    Raises:
        ValueError: For a flag an adaptation run cannot take, or a bad value.
        CheckpointError: If RUN cannot be continued.
    """
    if args.protocol not in (None, "sequential"):
        raise ValueError(f"--from: continues a sequential run; drop --protocol {args.protocol}")
    if args.paper:
        raise ValueError("--paper: an adaptation run takes its settings from RUN's config.json; drop it")
    if args.kitchens is None:
        raise ValueError("--kitchens: --from needs the new kitchens to train")
    overrides = {name: getattr(args, name) for name in CONFIG_FLAGS if getattr(args, name) is not None}
    return adaptation_config(args.adapt_from, parse_kitchens(args.kitchens), overrides)


def train_command(args: argparse.Namespace) -> int:
    """Train a new run, or resume one."""
    started = time.perf_counter()
    if args.resume is not None:
        names = ("kitchens", "protocol", "adapt_from", *CONFIG_FLAGS, "out")
        given = [_flag(n) for n in names if getattr(args, n) is not None] + (["--paper"] if args.paper else [])
        if given:
            raise ValueError(f"--resume takes the run's settings from its config.json; drop {', '.join(given)}")
        run_dir = Path(args.resume)
        require_train_extra("kitchen-sim train")
        # Imported here to defer torch.
        from agent.train import resume

        doc = resume(run_dir, progress=not args.no_progress)
    else:
        # Every argument and the output are checked before torch loads or any kitchen is planned.
        try:
            config = config_from_args(args) if args.adapt_from is None else adaptation_config_from_args(args)
        except ValueError as exc:
            raise UsageError(_as_flag(str(exc))) from None
        run_dir = Path(args.out) if args.out else Path("runs") / f"{config.protocol}-seed{config.seed}-" \
            f"{time.strftime('%Y%m%d-%H%M%S')}"
        if config.adapt_from:
            # Before the probe of check_writable, which would write into RUN.
            check_out(config, run_dir)
        check_writable(run_dir, overwrite=True, directory=True)
        require_train_extra("kitchen-sim train")
        # Imported here to defer torch.
        from agent.train import train

        doc = train(config, run_dir, progress=not args.no_progress)
    elapsed = time.perf_counter() - started
    training = {t["name"]: t for t in doc["training"]}
    rows = [{**k, **{key: training[k["name"]][key] for key in ("episodes", "episodes_to_optimal", "stopped_by",
                                                                "restarts")}} for k in doc["kitchens"]]
    result = {"run_dir": os.fspath(run_dir), "wall_clock_s": round(elapsed, 2), "kitchens": rows}
    lines = [f"run: {run_dir}  ({elapsed:.1f} s)"]
    config = read_config(run_dir)
    # An adaptation run's first kitchens were trained by the run it continues, not by this one.
    inherited = kitchen_names(config)[: config.inherited]
    for row in rows:
        lines.append(_row_text(row) + ("  learned in --from RUN" if row["name"] in inherited else
                                       f"  episodes={row['episodes']} stopped_by={row['stopped_by']} "
                                       f"restarts={row['restarts']}"))
    scenes = dict(zip(kitchen_names(config), config.kitchens, strict=True))
    lines += [hint for row in rows
              if row["name"] not in inherited and (hint := _what_to_try(row, scenes[row["name"]], run_dir))]
    if config.protocol == "sequential":
        result["continual"] = json.loads((run_dir / CONTINUAL).read_text())
        lines += _continual_text(result["continual"])
    emit(args, result, "\n".join(lines))
    return 0


def _continual_text(doc: dict) -> list[str]:
    """``continual.json``'s matrices and metrics, as lines (rows: phases; columns: kitchens)."""
    names = doc["kitchens"]
    scores = [score for score in ("success", "optimal_ratio") if score in doc]
    lines = []
    for score in scores:
        lines += [f"sequential ({doc['strategy']}): {score} after each phase (rows) on each kitchen (columns)",
                  " " * 16 + " ".join(f"{n[:12]:>12}" for n in names),
                  f"{'untrained':<16}" + " ".join(f"{v:>12.2f}" for v in doc[score]["baseline"])]
        if "before" in doc[score]:
            lines.append(f"{'before':<16}" + " ".join(f"{v:>12.2f}" for v in doc[score]["before"]))
        for phase, row in zip(doc["phases"], doc[score]["R"], strict=True):
            lines.append(f"{phase[:16]:<16}" + " ".join(f"{v:>12.2f}" for v in row))
    # An adaptation run's phases train only the kitchens after those of the run it continues.
    inherited = doc.get("inherited", [])
    if not doc["complete"]:
        phases = (len(names) - len(inherited)) * doc["repeat"]
        return [*lines, f"P, F, BWT and FWT once every phase has ended ({len(doc['phases'])} of {phases} so far)"]
    for score in scores:
        metrics = "  ".join(f"{m}={'n/a' if doc[score][m] is None else format(doc[score][m], '.3f')}"
                            for m in ("P", "F", "BWT", "FWT"))
        lines.append(f"{score}{' (new kitchens)' if inherited else ''}: {metrics}")
    return lines + _adaptation_text(doc)


def _adaptation_text(doc: dict) -> list[str]:
    """An adaptation run's report from ``continual.json``: forward transfer, and what the old kitchens lost."""
    lines = []
    if "forward_transfer" in doc:
        transfer = doc["forward_transfer"]
        lines.append(f"forward transfer: episodes to optimal, adapted against from scratch (never: charged the "
                     f"{transfer['budget']}-episode budget)")
        for row in transfer["kitchens"]:
            adapted, scratch = ("never" if e is None else str(e) for e in (row["adapted"], row["from_scratch"]))
            lines.append(f"  {row['kitchen'][:14]:<14} adapted {adapted:>6}  from scratch {scratch:>6}  "
                         f"FT={row['FT']:.3f}  ({row['run']})")
        lines.append(f"  mean FT={transfer['mean']:.3f}")
    for score, lost in doc.get("lost", {}).items():
        drops = "  ".join(f"{name}={value:.2f}" for name, value in lost["kitchens"].items())
        lines.append(f"lost on the old kitchens ({score}, before minus end): {drops}  mean={lost['mean']:.2f}")
    return lines


def evaluate_command(args: argparse.Namespace) -> int:
    """Evaluate a run's saved policies greedily from each kitchen's fixed start."""
    kitchens = parse_kitchens(args.kitchens) if args.kitchens is not None else None
    if kitchens is not None and args.no_episodes:
        raise UsageError("--no-episodes: zero-shot evaluation (--kitchens) records no episodes anyway")
    require_train_extra("kitchen-sim evaluate")
    # Imported here to defer torch.
    from agent.evaluate import evaluate_kitchens, evaluate_run

    if kitchens is not None:
        doc = evaluate_kitchens(args.run_dir, kitchens)
        summary = doc["summary"]
        text = [_row_text(r) + f" ratio={r['optimal_ratio']:.2f}" for r in doc["kitchens"]]
        text.append(f"{summary['kitchens']} kitchens: success {summary['success']:.3f} (completed with 0 fails), "
                    f"completed {summary['completed']:.3f}, optimal-action ratio {summary['optimal_ratio']:.3f}")
        emit(args, doc, "\n".join(text))
    else:
        doc = evaluate_run(args.run_dir, episodes=not args.no_episodes)
        text = [_row_text(r) for r in doc["kitchens"]]
        if read_config(args.run_dir).protocol == "sequential":
            doc["continual"] = json.loads(Path(args.run_dir, CONTINUAL).read_text())
            text += _continual_text(doc["continual"])
        emit(args, doc, "\n".join(text))
    # A kitchen its policy does not complete is a negative verdict, not bad input (that is 2).
    return 0 if all(row["success"] for row in doc["kitchens"]) else 1


def sweep_command(args: argparse.Namespace) -> int:
    """Run or continue a sweep, or redraw a sweep's summary (``--report``)."""
    from agent.sweep import require_sweep_extra
    from agent.sweep.spec import build_spec, load_spec

    grid_flags = [f"--{n}" for n in ("seeds", "protocol", "kitchens", "episodes") if getattr(args, n) is not None]
    search_flags = [f"--{n}" for n in ("search", "trials", "metric") if getattr(args, n) is not None]
    if args.report is not None:
        given = grid_flags + search_flags + (["SWEEP.toml"] if args.spec else []) + (["--out"] if args.out else []) \
            + [f"--{n.replace('_', '-')}" for n in ("address", "cpus_per_trial") if getattr(args, n) is not None]
        if given:
            raise UsageError(f"--report reads the sweep's trial directories; drop {', '.join(given)}")
        if not Path(args.report, "trials").is_dir():
            raise UsageError(f"--report: {args.report} is not a sweep directory (no trials/)")
        require_sweep_extra("kitchen-sim sweep --report", ("rliable",))
        from agent.sweep.plots import write_plots
        from agent.sweep.summary import markdown, summarise

        summary = summarise(args.report)
        write_plots(args.report, summary)
        emit(args, summary, markdown(summary))
        return 0
    if args.out is None:
        raise UsageError("--out: required (the sweep directory)")
    cpus_per_trial = 1 if args.cpus_per_trial is None else args.cpus_per_trial
    if cpus_per_trial <= 0:
        raise UsageError(f"--cpus-per-trial: must be positive, got {cpus_per_trial}")
    if search_flags and (args.search is None or args.trials is None or args.metric is None):
        raise UsageError("--search: needs --search optuna, --trials N and --metric METRIC together")
    search = None if args.search is None else {"trials": args.trials, "metric": args.metric}
    if args.spec is not None:
        if grid_flags:
            raise UsageError(f"{args.spec} sets the grid; drop {', '.join(grid_flags)}")
        spec = load_spec(args.spec)
        if search is not None:
            if spec.search is not None:
                raise UsageError(f"{args.spec} has a [search]; drop {', '.join(search_flags)}")
            spec = build_spec(seeds=list(spec.seeds), protocols=list(spec.protocols),
                              kitchens=[",".join(k) for k in spec.kitchens],
                              fields={k: list(v) for k, v in spec.fields.items()}, search=search)
    else:
        if args.seeds is None:
            raise UsageError("--seeds: required without SWEEP.toml (for example --seeds 0-9)")
        if args.episodes is not None and args.episodes <= 0:
            raise UsageError(f"--episodes: must be positive, got {args.episodes}")
        spec = build_spec(seeds=args.seeds, protocols=(args.protocol or "per-kitchen").split(","),
                          kitchens=[args.kitchens or "all"],
                          fields={} if args.episodes is None else {"episodes": [args.episodes]}, search=search)
    require_sweep_extra("kitchen-sim sweep")
    require_train_extra("kitchen-sim sweep")
    # Imported here: Ray and torch load only for a sweep that runs.
    from agent.sweep.engine import SweepFailedError, SweepInterrupted, run_sweep
    from agent.sweep.summary import markdown

    try:
        summary = run_sweep(spec, args.out, address=args.address, cpus_per_trial=cpus_per_trial)
    except SweepInterrupted as exc:
        print(f"kitchen-sim: interrupted: {exc}", file=sys.stderr)
        return 130
    except SweepFailedError as exc:
        print(f"kitchen-sim: {exc}", file=sys.stderr)
        return 1
    emit(args, {"out": os.fspath(Path(args.out).resolve()), **summary}, markdown(summary))
    return 0


def _flag(name: str) -> str:
    """The ``train`` flag that sets an argument (``adapt_from``: ``--from``)."""
    return "--from" if name == "adapt_from" else f"--{name.replace('_', '-')}"


def _as_flag(message: str) -> str:
    """Name a config field's error by the ``train`` flag that set it, where one did (``--episodes: ...``)."""
    field, sep, rest = message.partition(":")
    flags = {"kitchens", *CONFIG_FLAGS}
    return f"--{field.replace('_', '-')}{sep}{rest}" if sep and field in flags else message


def _what_to_try(row: dict, scene: str, run_dir: Path) -> str:
    """A line for a kitchen its run did not solve optimally: what happened, and what to try next."""
    name, episodes = row["name"], row["episodes"]
    if not row["success"]:
        spec = spec_path(scene) if scene in KITCHEN_NAMES else scene
        return (f"{name}: the greedy policy never completed the task in {episodes} episodes "
                f"({row['restarts']} restarts). Try another --seed or more --episodes; `kitchen-sim plan {scene}` "
                f"shows the optimal actions and `kitchen-sim scene show {spec}` draws the kitchen.")
    if row["actions"] != row["optimal_actions"] or row["fails"]:
        return (f"{name}: completed in {row['actions']} actions against the optimal {row['optimal_actions']}. "
                f"Try another --seed, or more --episodes; `kitchen-sim evaluate {run_dir}` records the episode.")
    return ""


def _row_text(row: dict) -> str:
    verdict = "optimal" if row_is_optimal(row) else \
        ("success" if row["success"] else "FAILED")
    return (f"{row['name']:<14} {verdict:<8} actions={row['actions']:<4} fails={row['fails']:<3} "
            f"optimal={row['optimal_actions']}")


def load_run_policy(run_dir: str | os.PathLike[str], kitchen: str) -> RunPolicy:
    """Load a run's greedy policy for ``record RUN`` and ``replay --policy`` (see `agent.policy.load_run_policy`).

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run.

    Returns:
        The policy, its checkpoint and the run's env settings.
    """
    require_train_extra(f"{run_dir}: recording a trained policy")
    # Imported here to defer torch.
    from agent.policy import load_run_policy as load

    return load(run_dir, kitchen)


def learner_timer() -> Callable[[str, int, int], float]:
    """Return the timer of Double-DQN training for ``kitchen-sim bench``, once torch is known to be there.

    Returns:
        `agent.throughput.learner_steps_per_s`: ``(kitchen, steps, seed) -> env steps per second``.
    """
    require_train_extra("kitchen-sim bench --learner-steps")
    # Imported here to defer torch.
    from agent.throughput import learner_steps_per_s

    return learner_steps_per_s
