"""The optimal planner: Table-1 distances, executability, and independent cross-checks of optimality."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys

import pytest

from kitchen_sim.actions import ACTIONS
from kitchen_sim.env import KitchenEnv
from kitchen_sim.kitchens import KITCHEN_NAMES
from kitchen_sim.planner import plan

DISTANCE = {"grab-apple": (1, 4), "coffee-on": (1, 4), "fridge-apple": (6, 14), "lights-off": (12, 100),
            "open-fridge": (12, 100)}


@pytest.mark.parametrize("name", KITCHEN_NAMES)
def test_plan_lengths_show_table1_distances_and_the_plan_completes_the_task(plans, name):
    result = plans(name)
    low, high = DISTANCE[name]
    assert low <= result.length <= high
    env = KitchenEnv(name)
    env.reset(seed=0)
    for k, action in enumerate(result.actions):
        _, _, terminated, _, info = env.step(action)
        assert not info["failed"], (k, action, info["fail_reason"])
        assert terminated == (k == result.length - 1)
    assert info["success"]
    env.close()


@pytest.mark.parametrize("name", ["lights-off", "open-fridge"])
def test_far_goals_are_not_visible_from_the_start(name):
    env = KitchenEnv(name)
    _, info = env.reset(seed=0)
    assert not info["goal_visible"]
    env.close()


def _completes(env: KitchenEnv, actions) -> bool:
    env.reset(seed=0)
    for action in actions:
        _, _, terminated, _, _ = env.step(action)
        if terminated:
            return True
    return False


@pytest.mark.parametrize("name", ["grab-apple", "coffee-on"])
def test_optimal_length_matches_an_independent_exhaustive_search(plans, name):
    """Every action sequence shorter than the plan fails; enumeration shares no code with the planner."""
    length = plans(name).length
    env = KitchenEnv(name, cache=False)
    for depth in range(1, length):
        assert not any(_completes(env, seq) for seq in itertools.product(ACTIONS, repeat=depth)), depth
    assert _completes(env, plans(name).actions)
    env.close()


def test_astar_agrees_with_plain_breadth_first_search(plans):
    for name in ("grab-apple", "coffee-on"):
        assert plan(name, heuristic=False).length == plans(name).length


def test_plan_cli_prints_json():
    out = subprocess.run([sys.executable, "-m", "kitchen_sim", "plan", "coffee-on", "--json"], capture_output=True,
                         text=True, check=True)
    doc = json.loads(out.stdout)
    assert doc["kitchen"] == "coffee-on" and doc["length"] == len(doc["actions"]) == 3


def test_plan_cli_rejects_an_unknown_kitchen():
    out = subprocess.run([sys.executable, "-m", "kitchen_sim", "plan", "no-such-kitchen"], capture_output=True,
                         text=True)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len([line for line in lines if "error" in line]) == 1 and "no-such-kitchen" in lines[-1]
    assert out.stdout == ""
