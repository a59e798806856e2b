"""Sight lines per object: both ways of drawing them (plain Python and numpy) give the same bits."""

from __future__ import annotations

import numpy as np
import pytest

from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.visibility import Camera, sample_points
from kitchen_sim.sim.sightlines import Target, TargetSet, _scalar_lines, _vector_lines
from kitchen_sim.sim.world import KitchenWorld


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


@pytest.mark.parametrize("fov", [30.0, 90.0, 150.0, 179.9])
@pytest.mark.parametrize("pitch", [0.0, 30.0, 89.0])
def test_scalar_and_numpy_sight_lines_agree_on_random_boxes(fov, pitch):
    # Boxes on a 5 cm grid put many sample points exactly on the field of view's edges, where the
    # two paths would disagree if their arithmetic differed in the last bit.
    rng = np.random.default_rng(int(fov * 10 + pitch))
    camera = Camera(fov_deg=fov, pitch_deg=pitch)
    drawn = 0
    for trial in range(100):
        n = int(rng.integers(3, 12))
        lo = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(-0.5, 2.0, n)])
        hi = lo + rng.uniform(0.02, 0.8, (n, 3))
        if trial % 2:
            lo, hi = np.round(lo * 20) / 20, np.round(hi * 20) / 20 + 0.05
        samples = sample_points(lo, hi)
        targets = TargetSet([Target(k, str(k), k, str(k), samples[k]) for k in range(n)])
        eye = np.array([rng.integers(-8, 8) * 0.25, rng.integers(-8, 8) * 0.25, camera.height])
        heading = int(rng.integers(4))
        scalar = [_scalar_lines(camera, eye, heading, t) for t in targets.targets]
        assert _vector_lines(camera, eye, heading, targets) == scalar, (trial, eye, heading)
        drawn += sum(line is not None for line in scalar)
    assert drawn > 0


def test_angle_to_measures_from_the_pitched_view_axis():
    camera = Camera(pitch_deg=30.0)
    eye = np.array([0.0, 0.0, 1.2])
    level_ahead = np.array([1.0, 0.0, 1.2])
    assert camera.angle_to(eye, 0, level_ahead) == pytest.approx(np.radians(30.0))
    assert camera.angle_to(eye, 0, eye + camera.axes(0)[0]) == pytest.approx(0.0, abs=1e-7)
    assert camera.angle_to(eye, 2, level_ahead) == pytest.approx(np.radians(150.0))
    assert camera.angle_to(eye, 0, eye) == 0.0
