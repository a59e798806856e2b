"""An L-shaped kitchen with the light switch behind the fridge, written with `kitchen_sim.authoring.builder`.

None of the five bundled kitchens has a non-rectangular room, or a goal hidden behind furniture:
here the fridge stands out from the wall at the inner corner of the L, so the switch on the wall
behind it cannot be seen from the lower leg, nor from the start, where the robot faces away from it
at the foot of the upper leg. It must back up past the fridge and turn to face the wall behind it.

    python examples/l_shaped_kitchen.py            # writes examples/l_shaped_kitchen.toml, validates, plans
    kitchen-sim scene show examples/l_shaped_kitchen.toml --out l_shaped.png
    kitchen-sim train --kitchens examples/l_shaped_kitchen.toml --seed 0 --out runs/l-shaped
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kitchen_sim.authoring.builder import Kitchen

HERE = Path(__file__).resolve().parent

#: Corners, anticlockwise. Edge k runs from corner k to corner k + 1:
#: 0 south wall, 1 east wall of the lower leg, 2 its north wall, 3 the east wall of the upper leg,
#: 4 the north wall, 5 the west wall.
OUTLINE = [(0.0, 0.0), (7.0, 0.0), (7.0, 3.0), (3.0, 3.0), (3.0, 6.0), (0.0, 6.0)]


def l_shaped_kitchen(name: str = "l-shaped-lights-off") -> Kitchen:
    """Return the L-shaped kitchen.

    Args:
        name: The kitchen name.

    Returns:
        The builder, ready to save, validate or build.
    """
    return (
        Kitchen(name, "Switch off the light on the wall behind the fridge, round the corner of an L-shaped room.")
        .room(OUTLINE)
        .robot(start=(1.25, 3.5), heading=270)
        .task("ToggleObjectOff", "LightSwitch")
        # The lower leg: a run of counters and a sink along the south wall.
        .counter(id="counter-1", center=(1.5, 0.3), size=(3.0, 0.6, 0.9), facing="north",
                 comment="The lower leg: counters and a sink along the south wall.")
        .sink(id="sink", center=(3.5, 0.3), facing="north")
        .counter(id="counter-2", center=(4.9, 0.3), size=(1.8, 0.6, 0.9), facing="north")
        .toaster(on="counter-2", id="toaster", center=(5.5, 0.3), facing="north")
        .garbage_can(id="garbage-can", center=(6.7, 2.7))
        # The fridge stands against the east wall of the upper leg, its door facing the lower leg,
        # and hides the stretch of wall behind it from anywhere south of it.
        .fridge(id="fridge", center=(2.6, 3.75), size=(0.8, 0.7, 1.8), facing="south", hinge="left",
                comment="The upper leg: the fridge at the inner corner, the switch on the wall behind it.")
        .light_switch(id="light-switch", wall=3, at=1.7, height=1.2)
        .table(id="table", center=(1.1, 5.0), size=(1.2, 0.8, 0.75))
        .chair(id="chair-1", center=(1.1, 4.25), facing="south")
        .object("Apple", id="apple", on="counter-2", at=(-0.4, 0.0))
        .object("Bread", id="bread", on="counter-1", at=(0.5, 0.05))
        .object("Cup", id="cup", on="table", at=(0.3, 0.1))
        .object("Egg", id="egg", inside="fridge")
    )


def main(argv: list[str] | None = None) -> int:
    """Write the kitchen's TOML, validate it (planner included) and print the optimal plan."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(HERE / "l_shaped_kitchen.toml"), help="the spec to write")
    parser.add_argument("--no-plan", action="store_true", help="skip the planner")
    args = parser.parse_args(argv)

    from kitchen_sim.checks.validate import validate_file
    from kitchen_sim.planner.search import plan

    kitchen = l_shaped_kitchen()
    out = kitchen.save(args.out, header="l-shaped-lights-off: written by examples/l_shaped_kitchen.py; edit the "
                                        "script, not this file.\nAn L-shaped room; the light switch hides behind "
                                        "the fridge.")
    report = validate_file(out, plan=not args.no_plan)
    print(report.to_text())
    if not report.valid:
        return 2
    if not args.no_plan:
        result = plan(out)
        print(f"optimal plan ({result.length} actions): {' '.join(a.name for a in result.actions)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
