"""Online adaptation: a finished sequential run's policy and memories, continued on new kitchens.

An adaptation run is a sequential run whose config names the finished run it continues
(``adapt_from``, RUN) and how many of its kitchens, the first ones, are RUN's (``inherited``). Its
phases train only the kitchens after them; the first starts from RUN's final network, optimiser,
anchors and memories (`agent.adaptation_start`). Beside it, each new kitchen is trained from scratch
as an ordinary per-kitchen run with the same learner settings and seed, into
``OUT/from-scratch/<kitchen>/``, for forward transfer in episodes to optimal.

This module is what needs no torch: RUN's config and record checked (`source_config`), the adaptation
run's config (`adaptation_config`) and directory (`check_out`), the from-scratch runs' (`scratch_runs`,
each a `scratch_config`)
and the forward-transfer record (`forward_transfer`, written into ``continual.json`` by
`write_forward_transfer`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agent.config import ADDED_LATER, SEQUENTIAL_DISTILL, SEQUENTIAL_ONLY, STRATEGY_FIELDS, TrainConfig, cli_values
from agent.continual_metrics import episode_transfer
from agent.rundir import (
    CONTINUAL,
    EVAL,
    FROM_SCRATCH,
    budget_episodes,
    episodes_to_optimal,
    kitchen_names,
    read_config,
)
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.scenes import display_name


def source_config(run_dir: str | os.PathLike[str]) -> TrainConfig:
    """Read the config of the run an adaptation continues, refusing one that cannot be continued.

    Args:
        run_dir: RUN, the finished sequential run.

    Returns:
        Its config.

    Raises:
        CheckpointError: If RUN is not a run, not a sequential one, or has not finished every phase
            (its ``continual.json`` missing, unreadable or not ``complete``); the message names the file.
    """
    config = read_config(run_dir)
    if config.protocol != "sequential":
        raise CheckpointError(f"{run_dir}: a {config.protocol} run; --from continues a sequential run")
    path = Path(run_dir) / CONTINUAL
    try:
        complete = json.loads(path.read_text())["complete"]
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing (the run has not finished a phase)") from None
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot be read ({type(exc).__name__}: {exc})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(f"{path}: not a sequential run's record ({type(exc).__name__}: {exc})") from None
    if complete is not True:
        raise CheckpointError(f"{path}: the run has not finished its phases (complete is {json.dumps(complete)}); "
                              f"finish it first with kitchen-sim train --resume {run_dir}")
    return config


def adaptation_config(run_dir: str | os.PathLike[str], kitchens: Sequence[str], overrides: dict[str, Any]
                      ) -> TrainConfig:
    """Return the config of a run that continues RUN on new kitchens.

    Every setting is RUN's but the kitchens (RUN's, then the new ones), ``adapt_from`` and
    ``inherited``, ``extra`` (RUN's notes are RUN's) and the ``overrides``. A strategy other than
    RUN's drops RUN's value of the fields only RUN's strategy has, and takes the command line's
    values of the fields it sets by strategy (`SEQUENTIAL_DISTILL`: distill's restarts).

    Args:
        run_dir: RUN, a finished sequential run.
        kitchens: The new kitchens, as the config names them.
        overrides: Config fields to set, by name; ``obs_mode`` only at RUN's value.

    Returns:
        The config.

    Raises:
        CheckpointError: If RUN cannot be continued (`source_config`).
        ValueError: If a new kitchen is one of RUN's, ``obs_mode`` differs from RUN's, or the config is
            invalid; the message starts with the field.
    """
    source = source_config(run_dir)
    names = kitchen_names(source)
    again = [display_name(k) for k in kitchens if display_name(k) in names]
    if again:
        raise ValueError(f"kitchens: {', '.join(again)} already learned in {run_dir}; --from trains new kitchens only")
    if overrides.get("obs_mode", source.obs_mode) != source.obs_mode:
        raise ValueError(f"obs_mode: {run_dir}'s network observes {source.obs_mode!r}, which it cannot change (got "
                         f"{overrides['obs_mode']!r})")
    values = source.to_json()
    strategy = overrides.get("strategy", source.strategy)
    if strategy != source.strategy:
        values.update({name: ADDED_LATER[name] for name in STRATEGY_FIELDS.get(source.strategy, ())})
        # The settings the command line sets by strategy (distill's restarts) take the new one's values.
        line = cli_values("sequential", strategy=strategy)
        values.update({name: line.get(name, ADDED_LATER.get(name)) for name in SEQUENTIAL_DISTILL})
    values.update(overrides)
    values.update(kitchens=[*source.kitchens, *kitchens], adapt_from=str(Path(run_dir).resolve()),
                  inherited=len(source.kitchens), extra={})
    return TrainConfig(**values)


def check_out(config: TrainConfig, run_dir: str | os.PathLike[str]) -> None:
    """Refuse an adaptation run's directory that lies in the run it continues, which it never writes.

    Args:
        config: The adaptation run's config.
        run_dir: Its directory, which need not exist yet.

    Raises:
        ValueError: If ``run_dir`` is ``adapt_from`` or lies in it.
    """
    if Path(run_dir).resolve().is_relative_to(Path(config.adapt_from).resolve()):
        raise ValueError(f"{run_dir}: lies in {config.adapt_from}, the run it continues, which an adaptation run "
                         "never writes")


def scratch_runs(config: TrainConfig, run_dir: str | os.PathLike[str]) -> list[tuple[TrainConfig, Path]]:
    """Return the from-scratch run of each new kitchen: its config and directory, in the config's order.

    Each is an ordinary per-kitchen run of the adaptation run's learner settings, seed and episode
    budget and restarts (the sequential protocol's settings at their defaults), in
    ``run_dir/from-scratch/<kitchen>/``.

    Args:
        config: The adaptation run's config.
        run_dir: Its directory.

    Returns:
        ``[(config, directory)]``, one per new kitchen.
    """
    return [(scratch_config(config, kitchen), Path(run_dir) / FROM_SCRATCH / display_name(kitchen))
            for kitchen in config.kitchens[config.inherited:]]


def scratch_config(config: TrainConfig, kitchen: str) -> TrainConfig:
    """Return the from-scratch run of one kitchen of a sequential config, for forward transfer.

    Args:
        config: A sequential run's config.
        kitchen: One of its kitchens.

    Returns:
        An ordinary per-kitchen config of that kitchen alone with the same learner settings, seed,
        episode budget and restarts (0 unless ``distill``'s): the sequential protocol's fields at their
        defaults.
    """
    plain = {**config.to_json(), **{name: ADDED_LATER[name] for name in SEQUENTIAL_ONLY},
             "protocol": "per-kitchen", "extra": {}}
    return TrainConfig(**{**plain, "kitchens": [kitchen]})


def forward_transfer(config: TrainConfig, run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Return the forward transfer to each new kitchen, in episodes to optimal against its from-scratch run.

    FT = 1 − adapted / from_scratch, from the episodes each needed to become optimal with 0 fails:
    the new kitchen's first phase of the adaptation run (``continual.json``'s ``episodes_to_optimal``)
    and its from-scratch run (``eval.json``, whose kept policy must be optimal; one kept from an
    earlier streak counts the run's episodes, as a sweep counts it). One that never became optimal is
    charged the whole budget, ``episodes``, as a sweep charges it. FT is 0 when the two needed as
    many episodes, positive when the adaptation needed fewer, and below 0 when it needed more.

    Args:
        config: The adaptation run's config.
        run_dir: Its directory, whose phases and from-scratch runs have all finished.

    Returns:
        ``budget``, ``kitchens`` (per new kitchen: ``kitchen``, ``adapted`` and ``from_scratch``, the
        episodes to optimal or None when never, ``FT`` and ``run``, the from-scratch run's directory
        relative to ``run_dir``) and ``mean``, the mean FT.

    Raises:
        CheckpointError: If ``continual.json`` or a from-scratch run's ``eval.json`` is missing or malformed.
    """
    run_dir = Path(run_dir)
    # A from-scratch run has the same episodes and restarts, so the same most episodes.
    budget = budget_episodes(config)
    rows = []
    try:
        # The first pass trains each new kitchen in the config's order, one phase each.
        adapted = json.loads((run_dir / CONTINUAL).read_text())["episodes_to_optimal"]
        for phase, (_, scratch_dir) in enumerate(scratch_runs(config, run_dir)):
            doc = json.loads((scratch_dir / EVAL).read_text())
            row = doc["kitchens"][0]
            scratch = episodes_to_optimal(row, doc["training"][0])
            rows.append({"kitchen": row["name"], "adapted": adapted[phase], "from_scratch": scratch,
                         "FT": episode_transfer(adapted[phase], scratch, budget),
                         "run": f"{FROM_SCRATCH}/{scratch_dir.name}"})
    except (OSError, ValueError, KeyError, IndexError, TypeError) as exc:
        raise CheckpointError(f"{run_dir}: cannot read the forward transfer's runs ({type(exc).__name__}: "
                              f"{exc})") from None
    return {"budget": budget, "kitchens": rows, "mean": sum(r["FT"] for r in rows) / len(rows)}


def write_forward_transfer(config: TrainConfig, run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Add `forward_transfer` to the run's ``continual.json`` (rewritten atomically) and return the document."""
    path = Path(run_dir) / CONTINUAL
    doc = {**json.loads(path.read_text()), "forward_transfer": forward_transfer(config, run_dir)}
    write_text_atomically(path, json.dumps(doc, indent=2) + "\n")
    return doc
