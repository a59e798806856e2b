"""Sets of generated kitchens for the benchmarks, generated once per seed and reused from a folder.

A set is kitchens 0..count-1 of one generator seed (`kitchen_sim.generate`), so it is the same on
every machine; the folder only saves regenerating it. ``index.json`` in the folder holds each
kitchen's metadata (family, shape, optimum), keyed by its spec's absolute path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.generate.generator import Options, generate


def kitchen_set(seed: int, count: int, families: tuple[str, ...] | None, folder: Path,
                jobs: int = 1) -> dict[str, dict[str, Any]]:
    """Generate (or reuse) kitchens 0..count-1 of a seed.

    Args:
        seed: The generator seed.
        count: How many kitchens.
        families: Task families taken in turn, or None for all of them.
        folder: Where the specs and ``index.json`` live.
        jobs: Worker processes for generation.

    Returns:
        Spec path -> ``{"name", "family", "shape", "optimal_actions", "reachable_cells"}``, in index order.
    """
    folder.mkdir(parents=True, exist_ok=True)
    index = folder / "index.json"
    options = Options() if families is None else Options(families=families)
    wanted = {"seed": seed, "families": list(options.families)}
    doc = json.loads(index.read_text()) if index.is_file() else {}
    if doc.get("set") != wanted or len(doc.get("kitchens", {})) < count:
        kitchens = {}
        for g in generate(seed, count, options, jobs=jobs):
            path = folder / f"{g.name}.toml"
            write_text_atomically(path, g.text)
            kitchens[str(path.resolve())] = {"name": g.name, "family": g.family, "shape": g.shape,
                                             "optimal_actions": g.optimal_actions,
                                             "reachable_cells": g.reachable_cells}
        doc = {"set": wanted, "kitchens": kitchens}
        write_text_atomically(index, json.dumps(doc, indent=1) + "\n")
    return dict(list(doc["kitchens"].items())[:count])
