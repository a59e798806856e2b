"""Property: any mutation of a valid spec gives a clean report or a clean SpecError, never another exception."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kitchen_sim.authoring.builder import template, to_toml
from kitchen_sim.authoring.spec import spec_from_dict
from kitchen_sim.checks.validate import validate_data
from kitchen_sim.core.errors import SpecError

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "l_shaped_kitchen.toml"
SEEDS = [tomllib.loads(template("seed")), tomllib.loads(EXAMPLE.read_text())]


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path into a parsed document, containers included."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for key, value in node.items():
            out += paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out += paths(value, (*prefix, index))
    return out


values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8) | st.sampled_from(["counter", "fridge", "Apple", "north", "PickupObject", "wall-shelf"]),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)
# Nudges keep most mutated specs well-formed, so the geometric and physics checks get exercised too.
nudges = st.floats(-3.0, 3.0, allow_nan=False).map(lambda v: round(v, 2))


def mutate(data: dict[str, Any], draw: Any) -> None:
    path = draw(st.sampled_from(paths(data)))
    *parents, last = path
    node: Any = data
    for key in parents:
        node = node[key]
    op = draw(st.sampled_from(["delete", "replace", "nudge", "nudge", "duplicate"]))
    current = node[last]
    if op == "delete":
        del node[last]
    elif op == "nudge" and isinstance(current, int | float) and not isinstance(current, bool):
        node[last] = current + draw(nudges)
    elif op == "duplicate" and isinstance(node, list):
        node.append(copy.deepcopy(current))
    else:
        node[last] = draw(values)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(range(len(SEEDS))), mutations=st.integers(1, 3), data=st.data())
def test_mutated_specs_give_a_report_or_a_spec_error(seed: int, mutations: int, data: st.DataObject) -> None:
    spec = copy.deepcopy(SEEDS[seed])
    for _ in range(mutations):
        if paths(spec):
            mutate(spec, data.draw)
    try:
        spec_from_dict(spec)
    except SpecError as exc:
        assert exc.problems and all(p.field is not None and p.message for p in exc.problems)  # type: ignore[attr-defined]
    report = validate_data(spec, source="mutated", plan=False)
    assert all(p.severity in ("error", "warning") and isinstance(p.field, str) and p.message
               for p in report.problems)


@settings(max_examples=50, deadline=None)
@given(data=st.data())
def test_toml_writer_round_trips_what_it_accepts(data: st.DataObject) -> None:
    spec = copy.deepcopy(SEEDS[0])
    mutate(spec, data.draw)
    try:
        text = to_toml(spec)
    except ValueError:
        return
    assert _same(tomllib.loads(text), spec)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        return math.isnan(b)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b and type(a) is type(b)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.sampled_from(range(len(SEEDS))), data=st.data())
def test_nudged_geometry_gives_a_clean_report(seed: int, data: st.DataObject) -> None:
    """Moving numbers only keeps most specs well-formed, so the geometric and physics checks run."""
    spec = copy.deepcopy(SEEDS[seed])
    numeric = [p for p in paths(spec) if _at(spec, p).__class__ in (int, float) and p[0] != "version"]
    for path in data.draw(st.lists(st.sampled_from(numeric), min_size=1, max_size=3)):
        *parents, last = path
        node: Any = spec
        for key in parents:
            node = node[key]
        node[last] = node[last] + data.draw(nudges)
    report = validate_data(spec, source="nudged", plan=False)
    assert all(p.severity in ("error", "warning") and p.message for p in report.problems)


def _at(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node
