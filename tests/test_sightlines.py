"""Sight lines per object: both ways of drawing them agree, and per-object caching casts only what changed."""

from __future__ import annotations

import pybullet
import pytest

from kitchen_sim import sightlines
from kitchen_sim.sightlines import Target, TargetSet, _scalar_lines, _vector_lines
from kitchen_sim.world import KitchenWorld, Pose


def _poses(world: KitchenWorld):
    for i, j in sorted(world.reachable_cells()):
        for h in range(4):
            yield Pose(i, j, h)


@pytest.mark.parametrize("name", ["coffee-on", "open-fridge"])
def test_scalar_and_numpy_sight_lines_are_the_same_bits(world_factory, name):
    world = world_factory(name)
    targets = TargetSet([Target(k, oid, world.objects[oid].uid, oid, world.objects[oid].samples)
                         for k, oid in enumerate(world._order)])
    drawn = 0
    for pose in _poses(world):
        eye = world.eye(pose)
        vector = _vector_lines(world.camera, eye, pose.heading, targets)
        scalar = [_scalar_lines(world.camera, eye, pose.heading, t) for t in targets.targets]
        assert scalar == vector, pose
        drawn += sum(line is not None for line in scalar)
    assert drawn > 1000


def _rays_cast(monkeypatch) -> list[int]:
    """Count the rays every `rayTestBatch` call of the sight-line caster sends."""
    counts: list[int] = []
    original = pybullet.rayTestBatch

    def counting(starts, ends, **kwargs):
        counts.append(len(ends))
        return original(starts, ends, **kwargs)

    monkeypatch.setattr(sightlines.pybullet, "rayTestBatch", counting)
    return counts


def test_moving_one_object_recasts_only_the_rays_it_can_change(world_factory, monkeypatch):
    world = world_factory("grab-apple")
    fresh = world_factory("grab-apple", cache=False)
    poses = list(_poses(world))
    for pose in poses:
        world.percept(pose)
    state = world.get_state()
    state["bodies"]["apple"]["position"][2] += 0.001
    world.set_state(state)
    fresh.set_state(state)
    counts = _rays_cast(monkeypatch)
    seen = [world.percept(pose) for pose in poses]
    cached = sum(counts)
    counts.clear()
    assert seen == [fresh.percept(pose) for pose in poses]
    # The uncached world casts to every object in view from every pose; the cached one only to the
    # apple and the objects whose rays pass near it.
    assert 0 < cached < sum(counts) / 5, (cached, sum(counts))
