"""Regenerate the README's top-down kitchen pictures: python docs/make_maps.py."""

from __future__ import annotations

from pathlib import Path

from kitchen_sim.kitchens import KITCHEN_NAMES
from kitchen_sim.maps import draw_map
from kitchen_sim.planner import plan
from kitchen_sim.world import KitchenWorld

OUT = Path(__file__).resolve().parent / "images"


def main() -> None:
    """Draw every bundled kitchen with its optimal path."""
    for name in KITCHEN_NAMES:
        world = KitchenWorld(name)
        result = plan(name)
        goals = [g["object"] for g in world.manifest["task"]]
        title = f"{name}: {len(world.reachable_cells())} reachable cells, optimal plan {result.length} actions"
        draw_map(world, OUT / f"{name}.png", optimal=result.poses, goal_types=goals, title=title)
        world.close()
        print(OUT / f"{name}.png")


if __name__ == "__main__":
    main()
