"""One sweep trial: an ordinary run directory, trained, resumed from its own checkpoint, or read back.

A trial's directory is exactly what ``kitchen-sim train`` writes for the same config, so
``evaluate``, ``record`` and ``--resume`` work on it. Running a trial again is safe: a finished
trial is read back from its ``eval.json`` without training, and an interrupted one resumes from
its ``checkpoints/state.pt`` (the same ``metrics.csv`` as an uninterrupted run). Nothing here
imports Ray; `agent.sweep.engine` hands `run_trial` its report callback.
"""

from __future__ import annotations

import csv
import fcntl
import json
import os
import socket
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agent.config import TrainConfig
from agent.rundir import (
    CONFIG,
    EVAL,
    METRICS,
    budget_episodes,
    episodes_to_optimal,
    kitchen_names,
    read_config,
    row_is_optimal,
)
from agent.stopping import KitchenProgress
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_text_atomically

PENALTY_S = 600.0
"""Seconds `run_metrics` adds per kitchen not optimal to ``wall_clock_to_optimal`` (the longest a
kitchen should take, issue #18's cap), so an unsolved run never looks fast."""


def run_trial(trial_dir: str | os.PathLike[str], config: TrainConfig, *, threads: int = 1,
              report: Callable[[dict[str, Any]], None] | None = None,
              worker_file: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Train a trial, resume it, or read it back when it has finished.

    Args:
        trial_dir: Its run directory.
        config: Its config.
        threads: Torch's intra-op threads (the CPUs the trial holds).
        report: Called with `run_metrics`'s keys at every resumable state while training.
        worker_file: Where to write this attempt's pid, host and mode (JSON: ``train``, ``resume`` from
            the run's checkpoint, or ``finished``, read back), or None; its ``.lock`` sibling is held
            while the trial runs, so two workers never train one directory.

    Returns:
        `run_metrics` of the finished run.

    Raises:
        CheckpointError: If the directory holds a run of another config, or its state is corrupt.
    """
    trial_dir = Path(trial_dir)
    if worker_file is None:
        return _run_trial(trial_dir, config, threads, report, None)
    Path(worker_file).parent.mkdir(parents=True, exist_ok=True)
    # A search may draw one setting twice at once: the second waits, then reads the first's run back.
    with open(Path(worker_file).with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        return _run_trial(trial_dir, config, threads, report, Path(worker_file))


def _run_trial(trial_dir: Path, config: TrainConfig, threads: int, report: Callable[[dict[str, Any]], None] | None,
               worker_file: Path | None) -> dict[str, Any]:
    """`run_trial`, holding the trial's lock."""
    # Imported here: reading a finished sweep (`kitchen_records`) needs no torch.
    from agent.train import resume, train

    if (trial_dir / CONFIG).is_file() and not (trial_dir / METRICS).is_file():
        # Killed between the run's first two files: nothing was trained yet.
        (trial_dir / CONFIG).unlink()
    if not (trial_dir / CONFIG).is_file():
        mode = "train"
    elif read_config(trial_dir) != config:
        raise CheckpointError(f"{trial_dir}: holds a run of another config; use another --out")
    else:
        mode = "finished" if (trial_dir / EVAL).is_file() else "resume"
    if worker_file is not None:
        write_text_atomically(worker_file, json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                                                       "started": time.time(), "mode": mode}) + "\n")
    hook = None if report is None else (lambda kitchens: report(progress_metrics(config, trial_dir, kitchens)))
    if mode == "train":
        train(config, trial_dir, threads=threads, report=hook)
    elif mode == "resume":
        resume(trial_dir, threads=threads, report=hook)
    return run_metrics(config, kitchen_records(trial_dir))


def kitchen_records(trial_dir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a finished run's outcome per kitchen from its ``config.json``, ``eval.json`` and ``metrics.csv``.

    Args:
        trial_dir: The run directory.

    Returns:
        Per kitchen: ``kitchen``, ``optimal`` (completed in the optimal number of actions with 0
        fails), ``success``, ``actions``, ``fails``, ``optimal_actions``, ``episodes``,
        ``episodes_to_optimal``, ``env_steps``, ``env_steps_to_optimal`` (None when never optimal),
        ``wall_clock_s``, and ``budget_episodes`` and ``budget_env_steps`` (what a kitchen not optimal
        is charged, `run_metrics`).

    Raises:
        CheckpointError: If a file is missing or does not fit the run.
    """
    trial_dir = Path(trial_dir)
    config = read_config(trial_dir)
    path = trial_dir / EVAL
    try:
        doc = json.loads(path.read_text())
        rows = {r["name"]: r for r in doc["kitchens"]}
        training = {t["name"]: t for t in doc["training"]}
        records = []
        steps = env_steps(trial_dir, {name: training[name]["episodes_to_optimal"] for name in training})
        for name in kitchen_names(config):
            row, t = rows[name], training[name]
            optimal = row_is_optimal(row)
            total, to_optimal = steps[name]
            records.append({"kitchen": name, "optimal": optimal, "success": bool(row["success"]),
                            "actions": row["actions"], "fails": row["fails"],
                            "optimal_actions": row["optimal_actions"], "episodes": t["episodes"],
                            "episodes_to_optimal": episodes_to_optimal(row, t),
                            "env_steps": total,
                            "env_steps_to_optimal": (total if to_optimal is None else to_optimal) if optimal else None,
                            "wall_clock_s": t["wall_clock_s"], "budget_episodes": budget_episodes(config),
                            "budget_env_steps": budget_episodes(config) * config.max_steps})
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing (the trial has not finished)") from None
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise CheckpointError(f"{path}: not a finished run's evaluation ({type(exc).__name__}: {exc})") from None
    return records


def env_steps(trial_dir: Path, to_optimal: dict[str, int | None]) -> dict[str, tuple[int, int | None]]:
    """Count each kitchen's env steps in ``metrics.csv``: in all, and up to its episodes to optimal.

    Args:
        trial_dir: The run directory.
        to_optimal: Kitchen -> episodes to optimal (None: never).

    Returns:
        Kitchen -> (env steps, env steps to optimal or None).

    Raises:
        CheckpointError: If ``metrics.csv`` is missing or malformed.
    """
    path = trial_dir / METRICS
    totals = {name: 0 for name in to_optimal}
    until = {name: None if e is None else 0 for name, e in to_optimal.items()}
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                name, actions = row["kitchen"], int(row["actions"])
                totals[name] += actions
                limit = to_optimal[name]
                if limit is not None and int(row["episode"]) <= limit:
                    until[name] += actions  # type: ignore[operator]
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing") from None
    except (KeyError, ValueError, TypeError) as exc:
        raise CheckpointError(f"{path}: malformed ({type(exc).__name__}: {exc})") from None
    return {name: (totals[name], until[name]) for name in to_optimal}


def run_metrics(config: TrainConfig, records: list[dict[str, Any]]) -> dict[str, Any]:
    """Return what a sweep reports of a run, finished or in progress.

    A kitchen not (yet) optimal counts its whole budget, ``episodes x (restarts + 1)`` episodes of
    ``max_steps`` actions and `PENALTY_S` seconds, so a search never prefers a run that has not
    solved its kitchens.

    Args:
        config: The run's config.
        records: `kitchen_records` (or `progress_metrics`'s equivalent) of its kitchens.

    Returns:
        ``episodes`` (trained so far), ``kitchens`` and ``kitchens_optimal``, ``episodes_to_optimal``
        and ``env_steps_to_optimal`` (summed over kitchens), ``wall_clock_s`` and
        ``wall_clock_to_optimal``.
    """
    budget = budget_episodes(config)
    optimal = [r for r in records if r["optimal"]]
    missing = len(records) - len(optimal)
    # A multitask run's kitchens share one clock.
    clock = max(r["wall_clock_s"] for r in records) if config.protocol == "multitask" else \
        sum(r["wall_clock_s"] for r in records)
    return {"episodes": sum(r["episodes"] for r in records), "kitchens": len(records),
            "kitchens_optimal": len(optimal),
            "episodes_to_optimal": sum(r["episodes_to_optimal"] for r in optimal) + missing * budget,
            "env_steps_to_optimal": sum(r["env_steps_to_optimal"] for r in optimal)
            + missing * budget * config.max_steps,
            "wall_clock_s": round(clock, 3), "wall_clock_to_optimal": round(clock + missing * PENALTY_S, 3)}


def progress_metrics(config: TrainConfig, trial_dir: Path, kitchens: list[KitchenProgress]) -> dict[str, Any]:
    """Return `run_metrics` of a run in training, from its kitchens' progress and ``metrics.csv``.

    A kitchen counts as optimal once its phase has recorded episodes to optimal.

    Args:
        config: The run's config.
        trial_dir: The run directory.
        kitchens: The trainer's per-kitchen progress.

    Returns:
        `run_metrics`'s keys.
    """
    steps = env_steps(trial_dir, {k.name: k.episodes_to_optimal for k in kitchens})
    records = [{"optimal": k.episodes_to_optimal is not None, "episodes": k.episodes,
                "episodes_to_optimal": k.episodes_to_optimal, "env_steps_to_optimal": steps[k.name][1],
                "wall_clock_s": k.wall_clock_s} for k in kitchens]
    return run_metrics(config, records)
