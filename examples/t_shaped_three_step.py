"""A T-shaped kitchen with a three-step task, written with `kitchen_sim.authoring.builder`.

The robot starts in the T's stem, facing the bar. The fridge stands in the west wing with a potato
inside it, and the sink, whose faucet is the last goal, at the end of the east wing: open the
fridge, take the potato, then walk the whole bar to turn the tap on (23 actions). A cup beside the
fridge, bread beside the sink, and an apple and a cup on the table in the stem are distractors:
each can be picked up and dropped anywhere, and every drop makes a new world for the planner.
Keep them away from the potato's line of sight: a pickup takes the reachable object nearest the
centre of view, so a cup there would have to be carried off first. This is the planner's
benchmark for multi-sub-goal tasks (`benchmarks/planner_speed.py`).

    python examples/t_shaped_three_step.py         # writes examples/t_shaped_three_step.toml, validates, plans
    kitchen-sim scene show examples/t_shaped_three_step.toml --out t_shaped.png
    kitchen-sim plan examples/t_shaped_three_step.toml
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kitchen_sim.authoring.builder import Kitchen

HERE = Path(__file__).resolve().parent

#: Corners, anticlockwise. Edge k runs from corner k to corner k + 1:
#: 0 the foot of the stem, 1 the stem's east wall, 2 the south wall of the east wing, 3 the east
#: wall, 4 the north wall, 5 the west wall, 6 the south wall of the west wing, 7 the stem's west wall.
OUTLINE = [(1.75, 0.0), (3.25, 0.0), (3.25, 1.5), (5.0, 1.5), (5.0, 3.75), (0.0, 3.75), (0.0, 1.5), (1.75, 1.5)]


def t_shaped_three_step(name: str = "t-shaped-three-step") -> Kitchen:
    """Return the T-shaped three-step kitchen.

    Args:
        name: The kitchen name.

    Returns:
        The builder, ready to save, validate or build.
    """
    return (
        Kitchen(name, "Open the fridge, take the potato inside it, then turn the tap on, in a T-shaped room.")
        .room(OUTLINE)
        .robot(start=(2.5, 1.25), heading=90)
        .task("OpenObject", "Fridge")
        .task("PickupObject", "Potato")
        .task("ToggleObjectOn", "Faucet")
        # The west wing: the fridge in the corner, a counter beside it.
        .fridge(id="fridge", center=(0.45, 3.35), size=(0.8, 0.7, 1.8), facing="south", hinge="left",
                comment="The west wing: the fridge in the corner, with the potato inside.")
        .counter(id="counter-west", center=(1.6, 3.45), size=(1.4, 0.6, 0.9), facing="south")
        # The east wing: a counter and the sink at the far end of the bar.
        .counter(id="counter-east", center=(3.35, 3.45), size=(1.2, 0.6, 0.9), facing="south",
                 comment="The east wing: the sink at the far end, its faucet the last goal.")
        .sink(id="sink", center=(4.5, 3.45), size=(1.0, 0.6, 0.9), facing="south")
        # The stem: a table against its west wall.
        .table(id="table", center=(2.0, 0.5), size=(0.4, 0.8, 0.75),
               comment="The stem: a table against its west wall.")
        .object("Potato", id="potato", inside="fridge", at=(0.0, 0.05))
        .object("Cup", id="cup-1", on="counter-west", at=(0.5, 0.0))
        .object("Apple", id="apple", on="table", at=(0.0, -0.2))
        .object("Bread", id="bread", on="counter-east", at=(0.0, 0.0))
        .object("Cup", id="cup-2", on="table", at=(0.0, 0.2))
    )


def main(argv: list[str] | None = None) -> int:
    """Write the kitchen's TOML, validate it (planner included) and print the optimal plan."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "t_shaped_three_step.toml"), help="the spec to write")
    parser.add_argument("--no-plan", action="store_true", help="skip the planner")
    args = parser.parse_args(argv)

    from kitchen_sim.checks.validate import validate_file
    from kitchen_sim.planner.search import plan

    kitchen = t_shaped_three_step()
    out = kitchen.save(args.out, header="t-shaped-three-step: written by examples/t_shaped_three_step.py; edit the "
                                        "script, not this file.\nA T-shaped room; open the fridge, take the potato, "
                                        "turn the tap on.")
    report = validate_file(out, plan=not args.no_plan)
    print(report.to_text())
    if not report.valid:
        return 2
    if not args.no_plan:
        result = plan(out)
        print(f"optimal plan ({result.length} actions, {result.expanded} states expanded): "
              f"{' '.join(a.name for a in result.actions)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
