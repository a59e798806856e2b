"""Commands and policy loaders that other installed packages add to ``kitchen-sim``.

The simulator knows nothing of the learner. A package adds to the command line through the
``kitchen_sim.cli`` entry-point group: each entry names a module that may define

- ``register(subparsers)``: adds its commands;
- ``load_run_policy(run_dir, kitchen) -> RunPolicy``: loads a run directory's policy, which
  ``record RUN`` and ``replay --policy`` hand down to the episode recorder;
- ``learner_timer() -> (kitchen, steps, seed) -> float``: checks that training can run, and returns
  what times it, for ``bench``.

This project's ``agent`` package is one such module (see ``pyproject.toml``).
"""

from __future__ import annotations

import functools
import sys
from importlib import metadata
from types import ModuleType
from typing import Any

from kitchen_sim.core.errors import KitchenSimError

GROUP = "kitchen_sim.cli"
"""The entry-point group that lists extension modules."""


@functools.cache
def extensions() -> tuple[ModuleType, ...]:
    """Load every installed extension module, in the entry points' name order.

    One that fails to import is left out with a one-line warning on stderr, so the simulator's own
    commands still run.

    Returns:
        The modules.
    """
    loaded = []
    for point in sorted(metadata.entry_points(group=GROUP), key=lambda point: point.name):
        try:
            loaded.append(point.load())
        except Exception as exc:  # noqa: BLE001 - a broken extension must not take the simulator's commands down
            print(f"kitchen-sim: warning: extension {point.name!r} ({point.value}) failed to load: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
    return tuple(loaded)


def provider(hook: str, purpose: str) -> Any:
    """Return the first extension's function of a name, for a job only an extension can do.

    Args:
        hook: The function's name, such as ``"load_run_policy"``.
        purpose: What it is needed for, for the error.

    Returns:
        The function.

    Raises:
        KitchenSimError: If no installed extension defines it.
    """
    for module in extensions():
        function = getattr(module, hook, None)
        if function is not None:
            return function
    raise KitchenSimError(f"{purpose} needs the learner, which is not installed here "
                          "(pip install 'kitchen-sim[train]' from a checkout or the index)")
