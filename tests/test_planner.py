"""The optimal planner: Table-1 distances, executability, and independent cross-checks of optimality."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from kitchen_sim.core.actions import ACTIONS
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.search import PlanningError, plan, shortest_path
from kitchen_sim.scenes import KITCHEN_NAMES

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
    assert len(lines) == 1 and f"{spec}: the task cannot be completed from the start pose" in lines[0], lines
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


def test_shortest_path_breaks_ties_toward_the_deeper_state():
    # S -> X1 -> X2 -> G under an exact bound, and five dead ends Y beside X1 of the same estimate.
    # Preferring the deeper of equal estimates walks straight down X; first-come order would expand
    # every Y before X2.
    edges = {"S": ["X1", "Y1", "Y2", "Y3", "Y4", "Y5"], "X1": ["X2"], "X2": ["G"]}
    bounds = {"S": 3, "X1": 2, "X2": 1, **{f"Y{k}": 2 for k in range(1, 6)}}

    def successors(state):
        for nxt in edges.get(state, []):
            yield f"{state}->{nxt}", nxt, nxt == "G"

    _, states, expanded = shortest_path("S", successors, bounds.__getitem__, 100)
    assert states == ["S", "X1", "X2", "G"] and expanded == 3


# -- the bound on multi-sub-goal tasks ---------------------------------------------------------------

CARRY_REACH = 1.0
"""Metres: a short reach keeps the carry-ahead kitchen's optimum, and its breadth-first search, small."""


def carry_ahead_kitchen():
    """A corridor: a cup by the start, a light switch on the far wall and a coffee machine beside it.

    The task is switch off, pick up the cup, switch the machine on. Done in that order, the robot
    walks the corridor three times; picking the cup up first, as a distractor, and carrying it to
    the far end is shorter, so any bound that makes the cup's visit wait for the switch is too high.
    """
    from kitchen_sim.authoring.builder import Kitchen

    return (Kitchen("carry-ahead", "Switch off the light, take the cup, switch the coffee machine on.")
            .room([(0, 0), (3.0, 0), (3.0, 1.5), (0, 1.5)])
            .robot(start=(0.5, 0.5), heading=0)
            .task("ToggleObjectOff", "LightSwitch")
            .task("PickupObject", "Cup")
            .task("ToggleObjectOn", "CoffeeMachine")
            .counter(id="counter-west", center=(0.5, 1.2), size=(1.0, 0.6, 0.9), facing="south")
            .counter(id="counter-east", center=(2.5, 1.2), size=(1.0, 0.6, 0.9), facing="south")
            .coffee_machine(on="counter-east", id="coffee-machine", center=(2.5, 1.25), facing="south")
            .light_switch(id="light-switch", wall=1, at=0.5, height=1.2)
            .object("Cup", id="cup", on="counter-west"))


@pytest.fixture(scope="module")
def carry_spec(tmp_path_factory):
    return carry_ahead_kitchen().save(tmp_path_factory.mktemp("carry") / "carry-ahead.toml")


@pytest.fixture(scope="module")
def carry_bfs(carry_spec):
    """The carry-ahead kitchen's optimum by plain breadth-first search."""
    return plan(KitchenEnv(carry_spec, reach_distance=CARRY_REACH), heuristic=False)


COFFEE_TASKS = {
    "toggle-pick-toggle": [("ToggleObjectOn", "CoffeeMachine"), ("PickupObject", "Cup"),
                           ("ToggleObjectOff", "CoffeeMachine")],
    "pick-toggle-drop": [("PickupObject", "Cup"), ("ToggleObjectOn", "CoffeeMachine"), ("DropHandObject", "Cup")],
}


def _bounds_along(env: KitchenEnv, actions) -> list[float]:
    """The heuristic's bound at every state of an action sequence, start first, terminal excluded."""
    from kitchen_sim.planner.search import _Searcher, _TaskBound

    search = _Searcher(env)
    bound = _TaskBound(env, search.snapshots)
    key, found = env.state_key, []
    for action in actions:
        found.append(bound(key))
        key, _, failed = search.step(key, action)
        assert not failed
    return found


@pytest.mark.parametrize("task", COFFEE_TASKS)
def test_astar_agrees_with_breadth_first_search_on_three_sub_goal_tasks(task):
    bfs = plan(KitchenEnv("coffee-on", task=COFFEE_TASKS[task]), heuristic=False)
    astar = plan(KitchenEnv("coffee-on", task=COFFEE_TASKS[task]))
    assert astar.length == bfs.length
    assert astar.expanded <= bfs.expanded
    left = [bfs.length - t for t in range(bfs.length)]
    assert all(b <= n for b, n in zip(_bounds_along(KitchenEnv("coffee-on", task=COFFEE_TASKS[task]), bfs.actions),
                                      left, strict=True))


def test_astar_agrees_with_breadth_first_search_when_carrying_an_object_ahead_pays(carry_spec, carry_bfs):
    astar = plan(KitchenEnv(carry_spec, reach_distance=CARRY_REACH))
    assert astar.length == carry_bfs.length
    assert astar.expanded < carry_bfs.expanded / 10
    # The bound never exceeds the actions left along the breadth-first optimum.
    bounds = _bounds_along(KitchenEnv(carry_spec, reach_distance=CARRY_REACH), carry_bfs.actions)
    assert all(b <= carry_bfs.length - t for t, b in enumerate(bounds)), bounds


def test_the_carry_ahead_optimum_is_below_a_bound_that_keeps_the_sub_goal_order(carry_spec, carry_bfs):
    """The kitchen exercises the rule that lets a movable object's visit come early."""
    from kitchen_sim.planner.search import _pose_distances, _relaxed_goal_poses

    env = KitchenEnv(carry_spec, reach_distance=CARRY_REACH)
    env.reset()
    goals = [_relaxed_goal_poses(env, g.object_type) for g in env.task]
    distances = [_pose_distances(env, g) for g in goals]
    in_order = distances[0][env.world.start_pose] + sum(
        min(distances[m].get(p, math.inf) for p in goals[m - 1]) for m in (1, 2)) + len(env.task)
    assert carry_bfs.length < in_order
    # The optimum picks the cup up while the switch is still on.
    env.reset()
    for action in carry_bfs.actions:
        _, _, _, _, info = env.step(action)
        if info["target"] == "cup":
            assert info["subgoal"] == 0
            break
    else:
        pytest.fail("the optimum never picks up the cup before the switch is off")
    env.close()


def test_the_three_step_example_plans_with_the_walk_between_sub_goals_in_the_bound():
    from kitchen_sim.planner.search import _pose_distances, _relaxed_goal_poses

    spec = Path(__file__).resolve().parents[1] / "examples" / "t_shaped_three_step.toml"
    result = plan(spec)
    assert result.length == 23
    # With only the walk to the current sub-goal in the bound, this ran out of 400,000 states.
    assert result.expanded < 1_000
    env = KitchenEnv(spec)
    bounds = _bounds_along(env, result.actions)
    assert all(b <= result.length - t for t, b in enumerate(bounds)), bounds
    env.reset()
    first_only = _pose_distances(env, _relaxed_goal_poses(env, "Fridge"))[env.world.start_pose] + len(env.task)
    assert bounds[0] > first_only
    env.close()
