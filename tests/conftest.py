"""Shared fixtures: worlds and envs are costly to build, so tests reuse them per module."""

from __future__ import annotations

import os

import pytest

from kitchen_sim.planner.search import plan
from kitchen_sim.sim.world import KitchenWorld


@pytest.fixture(scope="session", autouse=True)
def _own_cache(tmp_path_factory):
    """Keep compiled scenes and cached plans out of the developer's ``~/.cache`` (subprocesses inherit it)."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        del os.environ["XDG_CACHE_HOME"]
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture(scope="session")
def plans():
    """Optimal plans of the bundled kitchens, computed once."""
    cache = {}

    def get(name: str):
        if name not in cache:
            cache[name] = plan(name)
        return cache[name]

    return get


@pytest.fixture
def world_factory():
    """Build worlds and close them after the test."""
    made = []

    def make(name: str, **kwargs) -> KitchenWorld:
        world = KitchenWorld(name, **kwargs)
        made.append(world)
        return world

    yield make
    for world in made:
        world.close()
