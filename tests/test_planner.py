"""The optimal planner: Table-1 distances, executability, and independent cross-checks of optimality."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys

import pytest

from kitchen_sim.actions import ACTIONS
from kitchen_sim.env import KitchenEnv
from kitchen_sim.kitchens import KITCHEN_NAMES
from kitchen_sim.planner import PlanningError, plan, shortest_path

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


@pytest.mark.parametrize("command", [["plan", "{spec}"], ["train", "--kitchens", "{spec}", "--episodes", "1",
                                                          "--out", "{run}", "--no-progress"]])
def test_a_task_that_cannot_be_done_exits_2_with_one_line_and_writes_no_run(tmp_path, command):
    from tests.test_validate import pen_kitchen

    spec = pen_kitchen(apple_in_pen=False).save(tmp_path / "pen.toml")
    run = tmp_path / "run"
    args = [part.format(spec=spec, run=run) for part in command]
    out = subprocess.run([sys.executable, "-m", "kitchen_sim", *args], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "pen: the task cannot be completed from the start pose" in lines[0]
    assert not run.exists()


# A graph on which closing a state when it is first reached loses the optimum: the bound (which
# is admissible, and even consistent) draws the search down the A-branch, whose last state reaches
# C one action later than the B-branch does, and ties let that happen first.
# The shortest path is S B1 B2 C G (4 actions); through A it is 5.
_EDGES = {"S": ["A1", "B1"], "A1": ["A2"], "A2": ["A3"], "A3": ["C"], "B1": ["B2"], "B2": ["C"], "C": ["G"]}
_BOUND = {"S": 1, "A1": 0, "A2": 0, "A3": 0, "B1": 3, "B2": 2, "C": 1}


def _graph_successors(state):
    for nxt in _EDGES.get(state, []):
        yield f"{state}->{nxt}", nxt, nxt == "G"


def _exhaustive_shortest(start: str) -> int:
    """The shortest path to G by trying every path (the graph is acyclic)."""
    if start == "G":
        return 0
    return min((1 + _exhaustive_shortest(n) for n in _EDGES.get(start, [])), default=math.inf)


def test_shortest_path_reopens_a_state_reached_again_by_a_shorter_path():
    actions, states, _ = shortest_path("S", _graph_successors, _BOUND.__getitem__, 100)
    assert len(actions) == _exhaustive_shortest("S") == 4
    assert states == ["S", "B1", "B2", "C", "G"]
    assert all(a == f"{s}->{n}" for a, s, n in zip(actions, states, states[1:], strict=False))


def test_shortest_path_with_a_zero_bound_is_breadth_first():
    actions, states, expanded = shortest_path("S", _graph_successors, lambda s: 0, 100)
    assert len(actions) == 4 and states[-1] == "G"
    with pytest.raises(PlanningError, match="within 2 states"):
        shortest_path("S", _graph_successors, lambda s: 0, 2)
    with pytest.raises(PlanningError, match="cannot be completed"):
        shortest_path("A3", lambda s: iter(()), lambda s: 0, 100)


def test_shortest_path_takes_a_zero_bound_of_a_state_short_of_the_goal_as_one():
    # Every bound here is admissible. Taken as they are, K (depth 3, bound 0) ties with M (depth 2,
    # bound 1) at 3 and, queued first, reaches G first, at depth 4; the shortest path, S R M G, has 3.
    # A state short of a terminal needs an action, so its bound counts as at least 1, and M goes first.
    edges = {"S": ["A", "R"], "A": ["P"], "P": ["K"], "K": ["G"], "R": ["M"], "M": ["G"]}
    bounds = {"S": 0, "A": 0, "P": 0, "K": 0, "R": 2, "M": 1}

    def successors(state):
        for nxt in edges.get(state, []):
            yield f"{state}->{nxt}", nxt, nxt == "G"

    actions, states, _ = shortest_path("S", successors, bounds.__getitem__, 100)
    assert states == ["S", "R", "M", "G"] and len(actions) == 3
