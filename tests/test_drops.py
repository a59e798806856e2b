"""A drop needs a clear way from the robot to the release column, and a release point inside the room."""

from __future__ import annotations

import pytest

from kitchen_sim.authoring.compiler import OPEN_ANGLE
from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.outline import point_in_outline
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.world import KitchenWorld
from tests.test_world import _holding, _poses

L_SHAPED = "examples/l_shaped_kitchen.toml"
KITCHENS = ["grab-apple", "lights-off", "coffee-on", "open-fridge", "fridge-apple", L_SHAPED]


def _cup(world: KitchenWorld) -> str:
    """A small object to drop: the cup where there is one, else the first pickupable object."""
    movable = sorted(k for k, o in world.objects.items() if o.pickupable)
    return "cup" if "cup" in movable else movable[0]


def _refused_unchanged(world: KitchenWorld, pose: Pose) -> None:
    cup = _cup(world)
    before = world.get_state()
    world.set_state(_holding(before, cup, pose))
    held = world.get_state()
    outcome = world.drop()
    assert not outcome.ok and outcome.reason == "the way in front is blocked"
    assert world.get_state() == held


def test_a_drop_facing_the_inner_wall_of_an_l_shaped_room_is_refused(world_factory):
    # 0.05 m from the inner corner's wall, facing it: the release point lies outside the outline.
    _refused_unchanged(world_factory(L_SHAPED), Pose(11, 18, 0))


@pytest.mark.parametrize("pose", [Pose(22, 20, 1), Pose(20, 22, 0)], ids=["door", "side-wall"])
def test_a_drop_into_a_closed_fridge_is_refused(world_factory, pose):
    world = world_factory("fridge-apple")
    assert world.objects["fridge"].states["isOpen"] is False
    _refused_unchanged(world, pose)


def test_a_drop_into_an_open_fridge_lands_on_its_shelf(world_factory):
    # The door case's pose with the door open: the way is clear, and the cup lands inside.
    world = world_factory("fridge-apple")
    state = world.get_state()
    state["joints"]["fridge"], state["states"]["fridge"]["isOpen"] = OPEN_ANGLE, True
    cup = _cup(world)
    world.set_state(_holding(state, cup, Pose(22, 20, 1)))
    assert world.drop().ok
    x, y, z = world.get_state()["bodies"][cup]["position"]
    lo, hi = pybullet.getAABB(world.objects["fridge"].uid, -1, physicsClientId=world.client)
    assert lo[0] < x < hi[0] and lo[1] < y < hi[1] and 0.5 < z < hi[2]


@pytest.mark.slow
@pytest.mark.parametrize("kitchen", KITCHENS)
def test_every_successful_drop_lands_inside_the_room_and_outside_closed_openables(world_factory, kitchen):
    world = world_factory(kitchen)
    cup = _cup(world)
    outline = world.manifest["outline"]
    closed = [pybullet.getAABB(o.uid, -1, physicsClientId=world.client)
              for o in world.objects.values() if o.openable and not o.states["isOpen"]]
    start = world.get_state()
    dropped = 0
    for pose in _poses(world):
        world.set_state(_holding(start, cup, pose))
        if not world.drop().ok:
            continue
        dropped += 1
        x, y, z = world.get_state()["bodies"][cup]["position"]
        assert point_in_outline(outline, x, y), f"{kitchen}: dropped from {pose}, landed at {(x, y, z)}"
        for lo, hi in closed:
            inside = all(lo[k] < v < hi[k] for k, v in enumerate((x, y, z)))
            assert not inside, f"{kitchen}: dropped from {pose} into a closed openable at {(x, y, z)}"
    assert dropped > 50


def test_a_clear_way_to_a_spot_too_tight_for_the_object_is_still_refused(world_factory):
    # Facing the south wall from 0.5 m: the release point is inside the room, 0.05 m from the wall,
    # and the bowl would overlap it.
    world = world_factory("grab-apple")
    world.set_state(_holding(world.get_state(), "bowl", Pose(1, 2, 3)))
    held = world.get_state()
    outcome = world.drop()
    assert not outcome.ok and outcome.reason == "no free space in front"
    assert world.get_state() == held
