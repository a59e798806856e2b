"""What a sweep runs: ``SWEEP.toml`` (or the equivalent flags) parsed and expanded into trials.

```toml
[grid]
seeds = "0-9"                      # "A-B", or a list [0, 1, 2]
protocols = ["per-kitchen"]        # default ["per-kitchen"]
kitchens = ["all"]                 # train's --kitchens values (default ["all"])
lr = [1e-3, 5e-4]                  # any other TrainConfig field, as a list of values

[search]                           # optional: an Optuna search instead of the grid's product
trials = 20
metric = "episodes_to_optimal"     # one of METRICS
seed = 0                           # the sampler's seed
space.lr = { loguniform = [1e-4, 3e-3] }
space.n_step = { choice = [1, 3, 5] }
```

Every trial's config is what ``kitchen-sim train --protocol P --kitchens K --seed S`` builds
(`agent.config.cli_values`), with the grid's fields on top, so a trial is an ordinary run. Under
``per-kitchen`` each kitchen is a trial of its own (a kitchen's phase trains the same whether or
not others come before it); a ``multitask`` trial trains its ``kitchens`` entry together. A
search trial trains every kitchen of the grid in one run, on the grid's one seed. Nothing here
imports Ray: a spec is checked, and every trial's config built, before any trial starts.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from agent.config import ADDED_LATER, PROTOCOLS, TrainConfig, cli_values
from agent.kitchens import parse_kitchens
from kitchen_sim.core.errors import KitchenSimError
from kitchen_sim.scenes import KITCHEN_NAMES, display_name

GRID_KEYS = ("seeds", "protocols", "kitchens")
"""The grid's own keys; every other key of ``[grid]`` is a `TrainConfig` field."""
SET_BY_GRID = ("seed", "protocol", "kitchens", "extra")
"""Fields a grid sets through its own keys (or never), so not as fields."""
METRICS = {"episodes_to_optimal": "min", "env_steps_to_optimal": "min", "kitchens_optimal": "max",
           "wall_clock_to_optimal": "min"}
"""What a search can optimise, with its direction (`agent.sweep.trial.run_metrics` defines each)."""
DISTRIBUTIONS = ("loguniform", "uniform", "randint", "choice")
"""How a search space draws a field: ``[low, high]`` for the first three, a list of values for ``choice``."""
DEFAULT_SPACE: dict[str, tuple[str, list[Any]]] = {
    "lr": ("loguniform", [1e-4, 3e-3]),
    "eps_decay": ("loguniform", [3_000.0, 60_000.0]),
    "n_step": ("choice", [1, 2, 3, 5]),
    "tau": ("loguniform", [5e-4, 1e-2]),
}
"""The search space of ``--search optuna`` without a ``[search.space]``: the learner's rates and horizon."""
ID_DIGITS = 12
"""Hex digits of the config digest in a trial id: a collision among a million trials has odds of about 1e-3."""
MAX_TRIALS = 100_000
"""The most trials one sweep may expand to (a bound, so a typo is not a sweep of years)."""


class SweepSpecError(KitchenSimError):
    """A malformed sweep: a bad ``SWEEP.toml``, an unknown field, a bad value or an empty grid."""


@dataclass(frozen=True)
class Search:
    """A hyper-parameter search over the grid's one protocol, kitchens and seed.

    Attributes:
        trials: Settings to try.
        metric: One of `METRICS`.
        seed: The sampler's seed.
        space: Field -> (distribution, arguments), `DISTRIBUTIONS`.
    """

    trials: int
    metric: str
    seed: int = 0
    space: dict[str, tuple[str, list[Any]]] = dataclasses.field(default_factory=lambda: dict(DEFAULT_SPACE))

    @property
    def mode(self) -> str:
        """``min`` or ``max``: the metric's direction."""
        return METRICS[self.metric]


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: the grid, and optionally a search that replaces the grid's product.

    Attributes:
        seeds: Run seeds.
        protocols: Training protocols.
        kitchens: ``--kitchens`` values, each resolved to absolute spec paths or bundled names.
        fields: Further `TrainConfig` fields, each with its list of values.
        search: The search, or None for the whole grid.
    """

    seeds: tuple[int, ...]
    protocols: tuple[str, ...] = ("per-kitchen",)
    kitchens: tuple[tuple[str, ...], ...] = (KITCHEN_NAMES,)
    fields: dict[str, tuple[Any, ...]] = dataclasses.field(default_factory=dict)
    search: Search | None = None

    def to_json(self) -> dict[str, Any]:
        """Return the spec as JSON (``sweep.json``); `from_json` reads it back."""
        doc = {"seeds": list(self.seeds), "protocols": list(self.protocols),
               "kitchens": [list(k) for k in self.kitchens], "fields": {k: list(v) for k, v in self.fields.items()}}
        if self.search is not None:
            doc["search"] = {**dataclasses.asdict(self.search),
                             "space": {k: [d, list(a)] for k, (d, a) in self.search.space.items()}}
        return json.loads(json.dumps(doc))

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> SweepSpec:
        """Rebuild a spec from `to_json`'s output."""
        search = doc.get("search")
        return cls(seeds=tuple(doc["seeds"]), protocols=tuple(doc["protocols"]),
                   kitchens=tuple(tuple(k) for k in doc["kitchens"]),
                   fields={k: tuple(_as_value(v) for v in vs) for k, vs in doc["fields"].items()},
                   search=None if search is None else Search(
                       trials=search["trials"], metric=search["metric"], seed=search["seed"],
                       space={k: (d, list(a)) for k, (d, a) in search["space"].items()}))


class Trial(NamedTuple):
    """One training run of a sweep.

    Attributes:
        id: Its directory's name under ``trials/``: readable, and unique by config digest.
        config: The run's config.
    """

    id: str
    config: TrainConfig


def parse_seeds(value: Any, where: str = "--seeds") -> tuple[int, ...]:
    """Parse seeds: ``"A-B"`` (inclusive), ``"0,3,5"``, an int, or a list of ints.

    Args:
        value: The value, from the command line or TOML.
        where: What to name in an error.

    Returns:
        The seeds, in order, without duplicates.

    Raises:
        SweepSpecError: For anything else, or a negative or repeated seed.
    """
    seeds: list[int] = []
    if isinstance(value, str):
        for part in (p.strip() for p in value.split(",")):
            low, dash, high = part.partition("-")
            try:
                span = (int(low), int(high) + 1) if dash else (int(part), int(part) + 1)
            except ValueError:
                raise SweepSpecError(f"{where}: expected seeds as 'A-B' or 'A,B,C', got {value!r}") from None
            if span[1] - span[0] > MAX_TRIALS:
                raise SweepSpecError(f"{where}: {part} holds more than {MAX_TRIALS:,} seeds")
            seeds += list(range(*span))
    elif isinstance(value, int) and not isinstance(value, bool):
        seeds = [value]
    elif isinstance(value, list) and all(isinstance(s, int) and not isinstance(s, bool) for s in value):
        seeds = list(value)
    else:
        raise SweepSpecError(f"{where}: expected seeds as 'A-B', 'A,B,C' or a list of integers, got {value!r}")
    if not seeds:
        raise SweepSpecError(f"{where}: no seeds in {value!r}")
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise SweepSpecError(f"{where}: seeds must be distinct and non-negative, got {seeds}")
    return tuple(seeds)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a ``SWEEP.toml``.

    Args:
        path: The file.

    Returns:
        The spec, every trial config of which builds.

    Raises:
        SweepSpecError: Naming the file and the key at fault.
        OSError: If the file cannot be read.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise SweepSpecError(f"{path}: not a text file") from None
    try:
        unknown = sorted(set(doc) - {"grid", "search"})
        if unknown:
            raise SweepSpecError(f"unknown table(s) {', '.join(unknown)} (expected [grid] and optionally [search])")
        grid = doc.get("grid")
        if not isinstance(grid, dict):
            raise SweepSpecError("[grid]: missing (it needs at least seeds)")
        if "seeds" not in grid:
            raise SweepSpecError("grid.seeds: missing")
        fields = {k: v for k, v in grid.items() if k not in GRID_KEYS}
        search = doc.get("search")
        if search is not None and not isinstance(search, dict):
            raise SweepSpecError("search: expected a table")
        return build_spec(seeds=grid["seeds"], protocols=grid.get("protocols", ["per-kitchen"]),
                          kitchens=grid.get("kitchens", ["all"]), fields=fields, search=search, prefix="grid.")
    except SweepSpecError as exc:
        raise SweepSpecError(f"{path}: {exc}") from None


def build_spec(*, seeds: Any, protocols: Any = ("per-kitchen",), kitchens: Any = ("all",),
               fields: dict[str, Any] | None = None, search: dict[str, Any] | None = None,
               prefix: str = "--") -> SweepSpec:
    """Check a sweep's parts and build its spec (``SWEEP.toml``'s and the flags' common path).

    Args:
        seeds: As `parse_seeds` takes.
        protocols: A list of `PROTOCOLS`.
        kitchens: A list of ``--kitchens`` values.
        fields: `TrainConfig` field -> list of values.
        search: ``trials``, ``metric``, optionally ``seed`` and ``space``; None for the whole grid.
        prefix: How errors name a grid key (``grid.`` for a file, ``--`` for flags).

    Returns:
        The spec.

    Raises:
        SweepSpecError: Naming the key at fault; also when a trial's config would not build.
    """
    protocols = _list_of(protocols, str, f"{prefix}protocols")
    for p in protocols:
        if p not in PROTOCOLS:
            raise SweepSpecError(f"{prefix}protocols: {p!r} is not one of {', '.join(PROTOCOLS)}")
    entries = []
    for value in _list_of(kitchens, str, f"{prefix}kitchens"):
        try:
            entries.append(parse_kitchens(value))
        except (KitchenSimError, ValueError) as exc:
            raise SweepSpecError(f"{prefix}kitchens: {str(exc).removeprefix('--kitchens: ')}") from None
    short: dict[str, str] = {}
    for kitchen in (k for entry in entries for k in entry):
        if short.setdefault(display_name(kitchen), kitchen) != kitchen:
            # Summaries group runs by a kitchen's short name: two kitchens of one name would be pooled.
            raise SweepSpecError(f"{prefix}kitchens: {short[display_name(kitchen)]} and {kitchen} share the short "
                                 f"name {display_name(kitchen)}")
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    grid_fields: dict[str, tuple[Any, ...]] = {}
    for name, values in (fields or {}).items():
        if name in SET_BY_GRID:
            raise SweepSpecError(f"{prefix}{name}: set by the grid's own keys (seeds, protocols, kitchens)")
        if name not in names:
            raise SweepSpecError(f"{prefix}{name}: not a TrainConfig field (see docs/sweeps.md)")
        if not isinstance(values, list) or not values:
            raise SweepSpecError(f"{prefix}{name}: expected a non-empty list of values, got {values!r}")
        grid_fields[name] = tuple(_as_value(v) for v in values)
    spec = SweepSpec(seeds=parse_seeds(seeds, f"{prefix}seeds"), protocols=tuple(protocols),
                     kitchens=tuple(entries), fields=grid_fields,
                     search=None if search is None else _search(search, prefix))
    if spec.search is not None:
        _check_search(spec)
    n = math.prod(len(v) for v in spec.fields.values()) * len(spec.seeds) * sum(
        len(k) if p == "per-kitchen" else 1 for p in spec.protocols for k in spec.kitchens)
    if n > MAX_TRIALS:
        raise SweepSpecError(f"the grid expands to {n:,} trials, more than {MAX_TRIALS:,}")
    if spec.search is None:
        try:
            trials(spec)  # every config builds, or the field at fault is named now
        except SweepSpecError as exc:
            field = str(exc).partition(":")[0]
            raise SweepSpecError(f"{prefix}{exc}" if field in grid_fields else str(exc)) from None
    return spec


def _check_search(spec: SweepSpec) -> None:
    """Refuse a search whose space could draw a value that builds no config, before any trial starts."""
    assert spec.search is not None
    if len(spec.protocols) != 1 or len(spec.seeds) != 1:
        raise SweepSpecError("search: trains each setting once, on one protocol and one seed; give one of each")
    several = sorted(name for name, values in spec.fields.items() if len(values) > 1)
    if several:
        raise SweepSpecError(f"grid.{several[0]}: a search takes one value per grid field (the space is searched)")
    defaults = {f.name: f.default for f in dataclasses.fields(TrainConfig)}
    for name, (kind, args) in spec.search.space.items():
        if name in SET_BY_GRID or name not in defaults:
            raise SweepSpecError(f"search.space.{name}: not a TrainConfig field a search may draw")
        if name in spec.fields:
            raise SweepSpecError(f"search.space.{name}: also a grid field; give it in one place")
        whole = isinstance(defaults[name], int) and not isinstance(defaults[name], bool)
        if whole and kind in ("uniform", "loguniform"):
            raise SweepSpecError(f"search.space.{name}: an integer field; draw it with randint or choice")
        if kind == "randint" and not all(isinstance(a, int) for a in args):
            raise SweepSpecError(f"search.space.{name}: randint needs integer bounds, got {args}")
        for value in args:  # both bounds, or every choice
            try:
                search_config(spec, {name: value})
            except SweepSpecError as exc:
                raise SweepSpecError(f"search.space.{name}: {value!r}: {exc}") from None


def search_budget(spec: SweepSpec) -> int:
    """Return the most episodes a search trial may train: every kitchen's whole budget, at the space's largest.

    Args:
        spec: A spec with a search.

    Returns:
        ``episodes x (1 + restarts) x kitchens`` with ``episodes`` and ``restarts`` at their largest.
    """
    assert spec.search is not None
    largest = {name: max(args) for name, (_, args) in spec.search.space.items() if name in ("episodes", "restarts")}
    config = search_config(spec, largest)
    return config.episodes * (1 + (config.restarts if config.until_optimal else 0)) * len(config.kitchens)


def trials(spec: SweepSpec) -> list[Trial]:
    """Expand a grid: every protocol x kitchens entry x field values x seed, in that order.

    Args:
        spec: A spec without a search.

    Returns:
        The trials, with distinct ids; a kitchen two entries share is trained once.

    Raises:
        SweepSpecError: If a combination's config does not build, naming the field.
    """
    out: dict[str, Trial] = {}
    for protocol in spec.protocols:
        for entry in spec.kitchens:
            groups = [(k,) for k in entry] if protocol == "per-kitchen" else [entry]
            for kitchens in groups:
                for values in _product(spec.fields):
                    for seed in spec.seeds:
                        config = trial_config(protocol, kitchens, seed, values)
                        trial = Trial(trial_id(config), config)
                        held = out.setdefault(trial.id, trial)
                        if held.config != config:
                            raise SweepSpecError(f"two configs share the trial id {trial.id}")
    return list(out.values())


def search_config(spec: SweepSpec, sampled: dict[str, Any]) -> TrainConfig:
    """Return the config a search trial trains with: every kitchen of the grid, with the sampled values.

    Args:
        spec: A spec with a search.
        sampled: Field -> the value drawn for it.

    Returns:
        The config.

    Raises:
        SweepSpecError: If the values do not build a config.
    """
    kitchens = tuple(dict.fromkeys(k for entry in spec.kitchens for k in entry))
    fixed = {name: values[0] for name, values in spec.fields.items()}
    return trial_config(spec.protocols[0], kitchens, spec.seeds[0], {**fixed, **sampled})


def trial_config(protocol: str, kitchens: tuple[str, ...], seed: int, values: dict[str, Any]) -> TrainConfig:
    """Return ``kitchen-sim train --protocol P --kitchens K --seed S``'s config with ``values`` on top.

    Args:
        protocol: One of `PROTOCOLS`.
        kitchens: Resolved kitchens.
        seed: The run seed.
        values: Further fields.

    Returns:
        The config.

    Raises:
        SweepSpecError: Naming the field whose value does not build a config.
    """
    try:
        return TrainConfig(**{**cli_values(protocol, strategy=values.get("strategy")), **values, "kitchens": kitchens,
                              "seed": seed})
    except (ValueError, TypeError) as exc:
        raise SweepSpecError(str(exc)) from None


def trial_id(config: TrainConfig) -> str:
    """Return a trial's directory name: protocol, kitchens, seed, and the config's digest.

    Args:
        config: The trial's config.

    Returns:
        For example ``per-kitchen-grab-apple-seed0-49be1864b749``.
    """
    names = [display_name(k) for k in config.kitchens]
    label = names[0] if len(names) == 1 else ("all" if config.kitchens == KITCHEN_NAMES else f"{len(names)}kitchens")
    return f"{config.protocol}-{label}-seed{config.seed}-{config.digest()[:ID_DIGITS]}"


def setting(config: TrainConfig) -> str:
    """Return a config's setting: the fields where it differs from ``kitchen-sim train``'s defaults.

    Seeds, kitchens and the protocol are not part of it, so the runs of one setting group by kitchen.

    Args:
        config: A trial's config.

    Returns:
        ``default``, or ``field=value`` pairs joined by spaces, sorted.
    """
    # A strategy's own defaults (`cli_values`) are no setting; the strategy is one.
    base = TrainConfig(**{**cli_values(config.protocol, strategy=config.strategy), "strategy": config.strategy,
                          "kitchens": config.kitchens, "seed": config.seed}).to_json()
    base["strategy"] = ADDED_LATER["strategy"]
    doc = config.to_json()
    changed = [f"{k}={_short(v)}" for k, v in sorted(doc.items()) if k not in SET_BY_GRID and base[k] != v]
    return " ".join(changed) or "default"


def _short(value: Any) -> str:
    """A setting's value as its label shows it: floats to 6 significant digits (a search draws long ones)."""
    return f"{value:.6g}" if isinstance(value, float) else json.dumps(value)


def _search(doc: dict[str, Any], prefix: str) -> Search:
    unknown = sorted(set(doc) - {"algorithm", "trials", "metric", "seed", "space"})
    if unknown:
        raise SweepSpecError(f"search.{unknown[0]}: unknown key (expected algorithm, trials, metric, seed, space)")
    if doc.get("algorithm", "optuna") != "optuna":
        raise SweepSpecError(f"search.algorithm: {doc['algorithm']!r} is not one of optuna")
    trials_ = doc.get("trials")
    if not isinstance(trials_, int) or isinstance(trials_, bool) or not 0 < trials_ <= MAX_TRIALS:
        raise SweepSpecError(f"search.trials: expected a positive integer, got {trials_!r}")
    metric = doc.get("metric")
    if metric not in METRICS:
        raise SweepSpecError(f"search.metric: {metric!r} is not one of {', '.join(METRICS)}")
    seed = doc.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SweepSpecError(f"search.seed: expected a non-negative integer, got {seed!r}")
    space_doc = doc.get("space")
    if space_doc is None:
        return Search(trials_, metric, seed)
    if not isinstance(space_doc, dict) or not space_doc:
        raise SweepSpecError("search.space: expected a table of field = { distribution = [...] }")
    space = {}
    for name, dist in space_doc.items():
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            raise SweepSpecError(f"search.space.{name}: expected one of {{ {' | '.join(DISTRIBUTIONS)} = [...] }}")
        kind, args = next(iter(dist.items()))
        ok = isinstance(args, list) and (len(args) >= 1 if kind == "choice" else len(args) == 2 and all(
            isinstance(a, int | float) and not isinstance(a, bool) for a in args) and args[0] < args[1])
        if not ok or (kind == "loguniform" and args[0] <= 0):
            needs = "a list of values" if kind == "choice" else "[low, high], low < high"
            raise SweepSpecError(f"search.space.{name}: {kind} needs {needs}, got {args!r}")
        space[name] = (kind, [_as_value(a) for a in args])
    return Search(trials_, metric, seed, space)


def _list_of(value: Any, kind: type, where: str) -> list[Any]:
    if isinstance(value, kind):
        value = [value]
    if isinstance(value, tuple):
        value = list(value)
    if not isinstance(value, list) or not value or not all(isinstance(v, kind) for v in value):
        raise SweepSpecError(f"{where}: expected a non-empty list of {kind.__name__}, got {value!r}")
    return value


def _as_value(value: Any) -> Any:
    """A TOML or JSON value as a config field takes it (a list, as for ``hidden``, becomes a tuple)."""
    return tuple(value) if isinstance(value, list) else value


def _product(fields: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    combos: list[dict[str, Any]] = [{}]
    for name, values in fields.items():
        combos = [{**c, name: v} for c in combos for v in values]
    return combos
