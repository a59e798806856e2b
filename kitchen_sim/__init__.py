"""kitchen_sim: a headless, physics-backed 3D kitchen simulator for task-and-motion planning.

Importing the package registers the bundled kitchens with Gymnasium, as ``KitchenSim/<Name>-v0``,
and ``KitchenSim/Kitchen-v0`` for a kitchen given by ``scene=PATH``.
"""

from __future__ import annotations

import gymnasium

from kitchen_sim.actions import Actions
from kitchen_sim.errors import (
    CheckpointError,
    EpisodeError,
    KitchenSimError,
    SceneError,
    SpecError,
    UnknownKitchenError,
)
from kitchen_sim.kitchens import BUNDLED, KITCHEN_NAMES

__version__ = "0.1.0"
MAX_EPISODE_STEPS = 100


def _register() -> None:
    for kitchen in BUNDLED.values():
        if kitchen.env_id not in gymnasium.registry:
            gymnasium.register(kitchen.env_id, entry_point="kitchen_sim.env:KitchenEnv",
                               max_episode_steps=MAX_EPISODE_STEPS, kwargs={"scene": kitchen.name})
    if "KitchenSim/Kitchen-v0" not in gymnasium.registry:
        gymnasium.register("KitchenSim/Kitchen-v0", entry_point="kitchen_sim.env:KitchenEnv",
                           max_episode_steps=MAX_EPISODE_STEPS)


_register()

__all__ = [
    "Actions",
    "BUNDLED",
    "CheckpointError",
    "EpisodeError",
    "KITCHEN_NAMES",
    "KitchenSimError",
    "MAX_EPISODE_STEPS",
    "SceneError",
    "SpecError",
    "UnknownKitchenError",
    "__version__",
]
