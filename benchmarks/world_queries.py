"""Cost of the PyBullet queries behind one env step: a collision query and a visibility query.

Each query is timed uncached (PyBullet answers) against the cached look-up, side by side, on every
bundled kitchen, over all of its reachable poses.

Run: python benchmarks/world_queries.py
"""

from __future__ import annotations

import time

from kitchen_sim.kitchens import KITCHEN_NAMES
from kitchen_sim.world import KitchenWorld, Pose


def _time(fn, items) -> float:
    start = time.perf_counter()
    for item in items:
        fn(item)
    return (time.perf_counter() - start) / len(items) * 1e6


def main() -> None:
    print(f"{'kitchen':<14}{'poses':>7}{'collide us':>12}{'cached us':>11}{'visible us':>12}{'cached us':>11}"
          f"{'rays/pose':>11}")
    for name in KITCHEN_NAMES:
        world = KitchenWorld(name, cache=False)
        cells = sorted(world.reachable_cells())
        poses = [Pose(i, j, h) for i, j in cells for h in range(4)]
        collide = _time(world.collides, cells)
        visible = _time(world.percept, poses)
        world.cache = True
        for pose in poses:
            world.percept(pose)
        for cell in cells:
            world.collides(cell)
        collide_hit = _time(world.collides, cells)
        visible_hit = _time(world.percept, poses)
        rays = sum(len(o.samples) for o in world.objects.values())
        print(f"{name:<14}{len(poses):>7}{collide:>12.1f}{collide_hit:>11.2f}{visible:>12.1f}{visible_hit:>11.2f}"
              f"{rays:>11}")
        world.close()
    print("rays/pose is the most a visibility query casts; the field-of-view test culls most before ray casting.")


if __name__ == "__main__":
    main()
