"""Each validation check, one by one: a valid spec with one mistake gives that problem, at its field path."""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable
from typing import Any

import pytest

from kitchen_sim.authoring.builder import Kitchen, template
from kitchen_sim.authoring.spec import Problem
from kitchen_sim.authoring.static_checks import Report
from kitchen_sim.checks.validate import validate_data

# The template's furniture, by index: 0 counter-1, 1 coffee-machine, 2 fridge, 3 light-switch, 4 table.
# Its objects: 0 apple (on counter-1), 1 egg (in fridge), 2 bowl (position, on the table).
BASE = tomllib.loads(template("base"))


def check(mutate: Callable[[dict[str, Any]], None] | None = None, *, plan: bool = False) -> Report:
    data = copy.deepcopy(BASE)
    if mutate is not None:
        mutate(data)
    return validate_data(data, source="test.toml", plan=plan)


def only(report: Report, severity: str = "error") -> Problem:
    found = [p for p in report.problems if p.severity == severity]
    assert len(found) == 1, report.to_text()
    return found[0]


def test_template_is_valid_without_warnings_and_solvable() -> None:
    report = check(plan=True)
    assert report.valid and not report.problems, report.to_text()
    assert report.optimal_actions is not None and report.optimal_actions > 0


def test_unknown_kind_is_reported_with_its_path() -> None:
    report = check(lambda d: d["furniture"][4].update(kind="sofa"))
    problem = only(report)
    assert problem.field == "furniture[4].kind"
    assert "'sofa'" in problem.message and "counter" in problem.message


def test_unknown_fields_are_reported_everywhere_at_once() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["lighting"] = "dim"
        d["furniture"][0]["colour"] = "red"
        d["objects"][1]["weight"] = 2
        d["robot"]["speed"] = 1

    report = check(mutate)
    assert {p.field for p in report.errors} == {"lighting", "furniture[0].colour", "objects[1].weight",
                                               "robot.speed"}
    assert all("unknown field" in p.message for p in report.errors)


def test_overlapping_furniture() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["furniture"][4].update(center=[1.2, 3.3])
        d["objects"][2].update(position=[1.2, 3.05, 0.75])

    problem = only(check(mutate))
    assert problem.field == "furniture[4].center"
    assert "'table' overlaps 'counter-1'" in problem.message


def test_touching_furniture_does_not_overlap() -> None:
    # The counter's front edge is at y = 3.4; a table 0.8 m deep centred at y = 3.0 just touches it.
    report = check(lambda d: d["furniture"][4].update(center=[1.2, 3.0]))
    assert not any("overlaps" in p.message for p in report.problems), report.to_text()


def test_an_appliance_may_overlap_its_support_but_not_overhang_it() -> None:
    assert not check().problems
    problem = only(check(lambda d: d["furniture"][1].update(center=[0.4, 3.45])))
    assert problem.field == "furniture[1].center"
    assert "overhangs its support 'counter-1'" in problem.message


def test_appliance_on_missing_or_unsuitable_support() -> None:
    problem = only(check(lambda d: d["furniture"][1].update(on="nowhere")))
    assert (problem.field, problem.message) == ("furniture[1].on", "no furniture with id 'nowhere'")
    problem = only(check(lambda d: d["furniture"][1].update(on="fridge", center=[3.9, 3.6])))
    assert problem.field == "furniture[1].on" and "inside it" in problem.message


def test_furniture_reaching_into_a_wall() -> None:
    problem = only(check(lambda d: d["furniture"][0].update(center=[1.2, 3.85])))
    assert problem.field == "furniture[0].center"
    assert "reaches into a wall" in problem.message


def test_furniture_in_the_missing_corner_of_an_l_shaped_room() -> None:
    kitchen = (Kitchen("l").room([(0, 0), (4, 0), (4, 2), (2, 2), (2, 4), (0, 4)])
               .robot((1.0, 1.0)).task("ToggleObjectOff", "LightSwitch").light_switch(wall=0, at=1.0)
               .table(center=(3.0, 3.0), id="table"))
    problem = only(validate_data(kitchen.to_dict(), plan=False))
    assert problem.field == "furniture[1].center" and "wall" in problem.message


def test_closed_door_overlapping_furniture() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["furniture"].append({"id": "bin", "kind": "garbage_can", "center": [3.9, 3.05]})

    report = check(mutate)
    fields = {p.field for p in report.errors}
    assert fields == {"furniture[2].facing"}, report.to_text()
    assert "closed door of 'fridge' overlaps 'bin'" in report.errors[0].message


def test_blocked_door_swing_is_a_warning() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["furniture"].append({"id": "bin", "kind": "garbage_can", "center": [3.9, 2.8]})

    report = check(mutate)
    assert report.valid
    (problem,) = [p for p in report.warnings if p.field == "furniture[2].hinge"]
    assert "cannot swing fully open" in problem.message and "'bin'" in problem.message


def test_wall_mounted_piece_on_a_missing_wall_or_off_its_wall() -> None:
    problem = only(check(lambda d: d["furniture"][3].update(wall=9)))
    assert problem.field == "furniture[3].wall" and "outline has 4 edges" in problem.message
    problem = only(check(lambda d: d["furniture"][3].update(at=9.0)))
    assert problem.field == "furniture[3].at" and "lies off wall 3" in problem.message
    problem = only(check(lambda d: d["furniture"][3].update(at=0.01)))
    assert problem.field == "furniture[3].at" and "runs past the end of wall 3" in problem.message
    problem = only(check(lambda d: d["furniture"][3].update(height=2.48)))
    assert problem.field == "furniture[3].height" and "outside the wall" in problem.message


def test_self_crossing_outline() -> None:
    problem = only(check(lambda d: d["room"].update(outline=[[0, 0], [4, 0], [4, 4], [2, 4], [2, -1], [0, -1]])))
    assert problem.field == "room.outline" and "crosses" in problem.message


def test_object_floating_above_its_surface() -> None:
    problem = only(check(lambda d: d["objects"][2].update(position=[1.45, 1.0, 1.0])))
    assert problem.field == "objects[2].position"
    assert "'bowl' floats 0.25 m above 'table'" in problem.message


def test_object_floating_above_the_floor() -> None:
    problem = only(check(lambda d: d["objects"][2].update(position=[2.5, 2.5, 0.3])))
    assert problem.field == "objects[2].position" and "floats 0.30 m above the floor" in problem.message


def test_object_sunk_into_its_surface() -> None:
    problem = only(check(lambda d: d["objects"][2].update(position=[1.45, 1.0, 0.72])))
    assert problem.field == "objects[2].position"
    assert "'bowl' is sunk" in problem.message and "'table'" in problem.message


def test_object_sunk_into_the_floor() -> None:
    problem = only(check(lambda d: d["objects"][2].update(position=[2.5, 2.5, -0.03])))
    assert problem.field == "objects[2].position" and "sunk 0.03 m into the floor" in problem.message


def test_object_placed_inside_a_wall() -> None:
    problem = only(check(lambda d: d["objects"][2].update(position=[-0.02, 2.0, 0.0])))
    assert problem.field == "objects[2].position" and "inside a wall" in problem.message


def test_object_pushed_off_its_receptacle_into_a_wall_or_off_the_edge() -> None:
    problem = only(check(lambda d: d["objects"][0].update(at=[0.6, 0.32])))
    assert problem.field == "objects[0].at" and "'apple'" in problem.message and "inside a wall" in problem.message
    problem = only(check(lambda d: d["objects"][0].update(at=[0.6, -0.5])))
    assert problem.field == "objects[0].at" and "floats 0.90 m above the floor" in problem.message


def test_objects_overlapping_each_other() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["objects"].append({"id": "cup", "type": "Cup", "position": [1.47, 1.0, 0.75]})

    problem = only(check(mutate))
    assert problem.field == "objects[3].position" and "'cup' overlaps 'bowl' (objects[2])" in problem.message


def test_object_in_or_on_the_wrong_furniture() -> None:
    problem = only(check(lambda d: d["objects"][1].update({"in": "table"})))
    assert problem.field == "objects[1].in" and "nothing goes in" in problem.message
    problem = only(check(lambda d: d["objects"][0].update(on="ghost")))
    assert (problem.field, problem.message) == ("objects[0].on", "no furniture with id 'ghost'")


def test_start_off_the_grid() -> None:
    problem = only(check(lambda d: d["robot"].update(start=[2.6, 1.5])))
    assert problem.field == "robot.start" and "off the 0.25 m grid" in problem.message
    assert "[2.5, 1.5]" in problem.message


def test_start_in_collision() -> None:
    problem = only(check(lambda d: d["robot"].update(start=[1.25, 1.0])))
    assert problem.field == "robot.start" and "collides with 'table'" in problem.message


def test_start_outside_the_room() -> None:
    report = check(lambda d: d["robot"].update(start=[6.0, 1.0]))
    assert any(p.field == "robot.start" and "outside the room" in p.message for p in report.errors)


def test_goal_of_the_wrong_kind_for_its_action() -> None:
    problem = only(check(lambda d: d["task"][0].update(object="Fridge")))
    assert problem.field == "task[0].action"
    assert "PickupObject needs a pickupable object, and a Fridge is not pickupable" in problem.message
    problem = only(check(lambda d: d["task"][0].update(action="ToggleObjectOn", object="Apple")))
    assert problem.field == "task[0].action" and "toggleable" in problem.message


def test_goal_object_missing_from_the_kitchen() -> None:
    problem = only(check(lambda d: d["task"][0].update(object="Potato")))
    assert problem.field == "task[0].object" and "no Potato in the kitchen" in problem.message


def test_goal_types_include_furniture_and_the_sinks_faucet() -> None:
    def mutate(d: dict[str, Any]) -> None:
        d["furniture"][0].update(kind="sink")
        d["furniture"][0].pop("size")
        d["furniture"][1].update(center=[1.2, 3.7])
        d["objects"][0].update(at=[0.3, 0.05])
        d["task"] = [{"action": "ToggleObjectOn", "object": "Faucet"}, {"action": "OpenObject", "object": "Fridge"}]

    assert not check(mutate).errors, check(mutate).to_text()


def pen_kitchen(apple_in_pen: bool) -> Kitchen:
    """The robot starts in a pen of counters in the south-west corner; the apple lies in or out of it."""
    kitchen = (Kitchen("pen").room([(0, 0), (4, 0), (4, 4), (0, 4)]).robot((0.75, 0.75), 0)
               .task("PickupObject", "Apple")
               .counter(id="north", center=(0.9, 1.55), size=(1.8, 0.5, 0.9))
               .counter(id="east", center=(1.55, 0.65), size=(1.3, 0.5, 0.9), facing="east")
               .counter(id="far", center=(3.0, 3.7), size=(1.6, 0.6, 0.9), facing="south")
               .garbage_can(id="bin", center=(3.5, 1.0)))
    return kitchen.object("Apple", on="north" if apple_in_pen else "far")


def test_unsolvable_task_is_an_error_at_task() -> None:
    report = validate_data(pen_kitchen(apple_in_pen=False).to_dict(), plan=True)
    assert not report.valid
    problem = only(report)
    assert problem.field == "task" and "planner cannot complete the task" in problem.message
    assert report.optimal_actions is None


def test_split_floor_is_a_warning_and_the_spec_stays_valid() -> None:
    report = validate_data(pen_kitchen(apple_in_pen=True).to_dict(), plan=True)
    problem = only(report, "warning")
    assert report.valid and report.optimal_actions is not None
    assert problem.field == "room" and "cannot be reached from robot.start" in problem.message


def test_planner_is_skipped_after_an_error() -> None:
    report = validate_data(pen_kitchen(apple_in_pen=False).robot((0.8, 0.75)).to_dict(), plan=True)
    assert [p.field for p in report.errors] == ["robot.start"]


def test_unreadable_and_malformed_files(tmp_path: Any) -> None:
    from kitchen_sim.checks.validate import validate_file

    report = validate_file(tmp_path / "missing.toml")
    assert not report.valid and "cannot read spec" in report.errors[0].message
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    report = validate_file(bad)
    assert not report.valid and "not valid TOML" in report.errors[0].message
    assert str(bad) not in report.errors[0].message


@pytest.mark.parametrize("name", ["grab-apple", "fridge-apple"])
def test_bundled_kitchens_have_no_errors(name: str) -> None:
    from kitchen_sim.checks.validate import validate_file
    from kitchen_sim.scenes import spec_path

    report = validate_file(spec_path(name), plan=False)
    assert report.valid, report.to_text()
