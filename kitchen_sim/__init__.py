"""kitchen_sim: a headless, physics-backed 3D kitchen simulator for task-and-motion planning.

Importing the package registers the bundled kitchens with Gymnasium in two settings (`SETTINGS`):
``KitchenSim/<Name>-v0``, the paper's (Figure 1 reward, fixed start), and
``KitchenSim/<Name>-Train-v0``, one a learner that never passes ``reset`` options (SB3) can train
on (potential reward, random starts, goal observation). ``KitchenSim/Kitchen-v0`` and
``KitchenSim/Kitchen-Train-v0`` take any kitchen as ``scene=PATH``.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium

from kitchen_sim.core.actions import Actions
from kitchen_sim.core.errors import (
    CheckpointError,
    EpisodeError,
    KitchenSimError,
    SceneError,
    SpecError,
    UnknownKitchenError,
)
from kitchen_sim.core.mdp import MAX_EPISODE_STEPS
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES

__version__ = "0.1.0"

SETTINGS: dict[str, dict[str, Any]] = {
    "": {},
    "-Train": {"reward": "potential", "start": "random", "obs_mode": "goal"},
}
"""Id suffix -> the make-kwargs of that setting, for every kitchen.

``""`` is the paper's: `KitchenEnv`'s defaults (Figure 1 reward, the spec's start pose, Algorithm 1's
observation). ``"-Train"`` takes ``kitchen-sim train``'s reward and observation: Figure 1's terms as
a potential, under which the shortest completion is optimal (under Figure 1 itself, lingering beside
the goal is); the observation with heading, held object and sub-goal; and a random reachable start
at every ``reset`` that passes no ``start`` option, since a learner that only ever starts from the
spec's pose rarely finds the goal. The potential's ``gamma`` stays 0.99: a learner should discount by
0.99 too.
"""
CUSTOM_NAME = "Kitchen"
"""The id name of a kitchen given as ``scene=``: ``KitchenSim/Kitchen-v0``."""


def env_id(name: str, setting: str = "") -> str:
    """Return the Gymnasium id of a kitchen in a setting.

    Args:
        name: A bundled kitchen name, such as ``grab-apple``, or `CUSTOM_NAME` for a kitchen given by ``scene=``.
        setting: A key of `SETTINGS`: ``""`` (the paper's) or ``"-Train"``.

    Returns:
        The id, such as ``KitchenSim/GrabApple-Train-v0``.

    Raises:
        KeyError: For a name that is not bundled, or an unknown setting.
    """
    if setting not in SETTINGS:
        raise KeyError(f"unknown setting {setting!r}: expected one of {sorted(SETTINGS)}")
    base = f"KitchenSim/{CUSTOM_NAME}-v0" if name == CUSTOM_NAME else BUNDLED[name].env_id
    return base.removesuffix("-v0") + f"{setting}-v0"


def make_custom(scene: str | os.PathLike[str] | None = None, **kwargs: Any) -> KitchenEnv:
    """Make a `KitchenEnv` for a kitchen that must be named: the entry point of ``KitchenSim/Kitchen-v0``.

    Args:
        scene: A spec path, a compiled scene directory or a bundled name.
        **kwargs: The other `KitchenEnv` arguments.

    Returns:
        The env.

    Raises:
        UnknownKitchenError: If ``scene`` is missing, since `KitchenEnv`'s own default would
            quietly load grab-apple.
    """
    if scene is None:
        ids = " or ".join(env_id(CUSTOM_NAME, setting) for setting in SETTINGS)
        raise UnknownKitchenError(
            f"{ids} needs scene=: a .toml/.json spec, a scene directory or a bundled name (or use a "
            f"bundled id such as {BUNDLED[KITCHEN_NAMES[0]].env_id})")
    return KitchenEnv(scene, **kwargs)



def _register() -> None:
    for setting, kwargs in SETTINGS.items():
        for kitchen in BUNDLED.values():
            name = env_id(kitchen.name, setting)
            if name not in gymnasium.registry:
                gymnasium.register(name, entry_point="kitchen_sim.env.kitchen_env:KitchenEnv",
                                   max_episode_steps=MAX_EPISODE_STEPS, kwargs={"scene": kitchen.name, **kwargs})
        name = env_id(CUSTOM_NAME, setting)
        if name not in gymnasium.registry:
            gymnasium.register(name, entry_point="kitchen_sim:make_custom", max_episode_steps=MAX_EPISODE_STEPS,
                               kwargs=dict(kwargs))


_register()

__all__ = [
    "Actions",
    "BUNDLED",
    "CUSTOM_NAME",
    "CheckpointError",
    "EpisodeError",
    "KITCHEN_NAMES",
    "KitchenEnv",
    "KitchenSimError",
    "MAX_EPISODE_STEPS",
    "SETTINGS",
    "SceneError",
    "SpecError",
    "UnknownKitchenError",
    "__version__",
    "env_id",
    "make_custom",
]
