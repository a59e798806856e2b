"""Cost of the PyBullet queries behind one env step: a collision query, a visibility query, a drop.

Collision and visibility are timed uncached (`KitchenWorld`: PyBullet answers) against the cached
look-up (`CachedWorld`, warmed), side by side, on every bundled kitchen, over all of its reachable
poses. ``moved us`` times visibility again from every pose once one object has been lifted by a
millimetre: a new world, in which each pose's percept casts rays again, but the sight lines to the
objects that never move come from the ``static_lines`` cache. A drop (release, free-space check and settling) is timed
uncached over the poses where it succeeds, from up to 200 poses: ``drop us`` for those that settled
in the client without the doors (`kitchen_sim.sim.settling`), ``door-free`` their share, and
``beside us`` for the rest, which settle in a client with the doors that is reset and reloaded
first. Untimed drops make both clients first.

Run: python benchmarks/world_queries.py
"""

from __future__ import annotations

import time

from kitchen_sim.core.mdp import Pose
from kitchen_sim.scenes import KITCHEN_NAMES
from kitchen_sim.sim.cached_world import CachedWorld
from kitchen_sim.sim.world import KitchenWorld


def _time(fn, items) -> float:
    start = time.perf_counter()
    for item in items:
        fn(item)
    return (time.perf_counter() - start) / len(items) * 1e6


def _drop_us(world: KitchenWorld, poses: list[Pose]) -> tuple[float, float, float]:
    """Mean microseconds of a successful uncached drop of the first object the robot can pick up,
    away from the doors and beside them, and the share of those drops settled away from them."""
    held = next((pose, oid) for pose in poses for oid in world.percept(pose).reachable
                if world.objects[oid].pickupable)
    world.pose = held[0]
    world.pickup(held[1])
    holding = world.get_state()
    tried = poses[:: max(1, len(poses) // 200)]
    # Untimed drops first, until each settling client has been made (connecting costs 11 ms).
    for pose in tried:
        if len(world.settled_drops()) == 2:
            break
        world.set_state({**holding, "pose": list(pose)})
        world.drop()
    spent = {False: [0.0, 0], True: [0.0, 0]}
    for pose in tried:
        world.set_state(holding)
        world.pose = pose
        before = world.settled_drops()
        start = time.perf_counter()
        if world.drop().ok:
            took = time.perf_counter() - start
            beside = world.settled_drops().get(True) != before.get(True)
            spent[beside][0] += took
            spent[beside][1] += 1
    (away, n_away), (beside, n_beside) = spent[False], spent[True]
    return away / max(n_away, 1) * 1e6, beside / max(n_beside, 1) * 1e6, n_away / max(n_away + n_beside, 1)


def _moved_us(world: CachedWorld, poses: list[Pose]) -> float:
    """Mean microseconds of a cached percept from each pose after the first movable object is lifted 1 mm."""
    state = world.get_state()
    movable = next(name for name, obj in world.objects.items() if obj.pickupable)
    state["bodies"][movable]["position"][2] += 0.001
    world.set_state(state)
    return _time(world.percept, poses)


def main() -> None:
    print(f"{'kitchen':<14}{'poses':>7}{'collide us':>12}{'cached us':>11}{'visible us':>12}{'cached us':>11}"
          f"{'moved us':>10}{'rays/pose':>11}{'drop us':>10}{'door-free':>11}{'beside us':>11}")
    for name in KITCHEN_NAMES:
        world, caching = KitchenWorld(name), CachedWorld(name)
        cells = sorted(world.reachable_cells())
        poses = [Pose(i, j, h) for i, j in cells for h in range(4)]
        collide = _time(world.collides, cells)
        visible = _time(world.percept, poses)
        for pose in poses:
            caching.percept(pose)
        for cell in cells:
            caching.collides(cell)
        collide_hit = _time(caching.collides, cells)
        visible_hit = _time(caching.percept, poses)
        moved = _moved_us(caching, poses)
        caching.close()
        rays = sum(len(o.samples) for o in world.objects.values())
        drop, beside, door_free = _drop_us(world, poses)
        print(f"{name:<14}{len(poses):>7}{collide:>12.1f}{collide_hit:>11.2f}{visible:>12.1f}{visible_hit:>11.2f}"
              f"{moved:>10.1f}{rays:>11}{drop:>10.0f}{door_free:>11.0%}{beside:>11.0f}")
        world.close()
    print("rays/pose is the most a visibility query casts; the field-of-view test culls most before ray casting.")


if __name__ == "__main__":
    main()
