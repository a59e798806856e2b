"""Caches keyed by what lies near a query: the regions are conservative, and every cached answer equals PyBullet's."""

from __future__ import annotations

import numpy as np
import pytest

from kitchen_sim.core.mdp import Pose
from kitchen_sim.core.regions import box_around, in_view_volume, overlapping, shifted
from kitchen_sim.core.visibility import Camera
from kitchen_sim.sim.sightlines import RAY_OVERSHOOT
from kitchen_sim.sim.world import KitchenWorld
from tests.test_world import cached


def _poses(world: KitchenWorld):
    for i, j in sorted(world.reachable_cells()):
        for h in range(4):
            yield Pose(i, j, h)


def _inside(points: np.ndarray, box) -> np.ndarray:
    lo, hi = np.array(box[0]), np.array(box[1])
    return ((points >= lo) & (points <= hi)).all(axis=1)


def test_overlapping_keeps_touching_boxes_and_drops_the_rest():
    bodies = ((7, ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))), (8, ((2.0, 2.0, 0.0), (3.0, 3.0, 1.0))),
              (9, ((1.0, 0.5, 0.5), (1.5, 0.6, 0.6))))
    assert overlapping(bodies, ((0.5, 0.5, 0.5), (1.0, 1.0, 1.0))) == (7, 9)
    assert overlapping(bodies, ((1.6, 1.6, 2.0), (1.9, 1.9, 3.0))) == ()
    assert overlapping(bodies, shifted(((0.0, 0.0, 0.0), (0.5, 0.5, 0.5)), 1.6, 1.6)) == (8,)
    assert overlapping(bodies, box_around(2.5, 2.5, 0.1, 0.0, 0.2)) == (8,)


@pytest.mark.parametrize("fov", [90.0, 150.0])
def test_view_volume_keeps_every_box_a_ray_of_the_camera_can_touch(world_factory, fov):
    world = world_factory("coffee-on", fov=fov)
    reach = world.camera.visibility_distance + RAY_OVERSHOOT
    seen = 0
    for pose in _poses(world):
        eye = world.eye(pose)
        normals = world.camera.side_normals(pose.heading)
        points = np.vstack([obj.samples for obj in world.objects.values()])
        mask, dist = world.camera.in_view(eye, pose.heading, points)
        ends = eye + (points[mask] - eye) * (1.0 + RAY_OVERSHOOT / dist[mask, None])
        # A body that one point of a ray passes through keeps that point's box: the volume holds the
        # rays' ends, and it is convex with the eye at its apex, so it holds the whole rays.
        boxes = tuple((k, (tuple(p), tuple(p))) for k, p in enumerate(np.vstack([eye, ends]).tolist()))
        assert in_view_volume(boxes, tuple(eye), normals, reach) == tuple(range(len(boxes))), pose
        seen += int(mask.sum())
    assert seen > 1000


def test_view_volume_drops_boxes_behind_beside_or_beyond_the_view():
    camera = Camera(fov_deg=90.0, visibility_distance=2.0)
    eye = (0.0, 0.0, 1.2)
    normals = camera.side_normals(0)  # facing +x, pitched 30 degrees down
    boxes = (
        (1, ((0.8, -0.1, 0.6), (1.0, 0.1, 0.8))),   # ahead, on the optical axis
        (2, ((-1.0, -0.1, 1.0), (-0.8, 0.1, 1.2))),  # behind
        (3, ((0.2, 1.5, 1.0), (0.4, 1.7, 1.2))),     # far to the left of a 45-degree half-angle
        (4, ((2.5, -0.1, 0.0), (2.7, 0.1, 0.2))),    # ahead, out of reach
        (5, ((0.5, -0.1, 2.0), (0.7, 0.1, 2.2))),    # above the view: its top plane tilts down by 15 degrees
        (6, ((-0.3, -0.3, 0.0), (0.3, 0.3, 0.4))),   # under the robot: the steepest rays reach it
        (7, ((1.0, -3.0, 0.5), (1.1, 3.0, 0.6))),    # a rail across the view: every corner outside it
    )
    assert in_view_volume(boxes, eye, normals, 2.02) == (1, 6, 7)
    # Seen from the opposite heading, only the box behind is ahead; the one underneath is still in view.
    assert in_view_volume(boxes, eye, camera.side_normals(2), 2.02) == (2, 6)


def _lifted(world: KitchenWorld, oid: str, metres: float) -> dict:
    state = world.get_state()
    state["bodies"][oid]["position"][2] += metres
    return state


def test_a_cached_world_follows_an_object_moved_a_millimetre(request, world_factory):
    # Answers cached before the move are shared where the apple cannot matter, and must be PyBullet's
    # everywhere, including where its distance changed.
    world = cached(request, "grab-apple")
    fresh = world_factory("grab-apple")
    before = {pose: world.percept(pose) for pose in _poses(world)}
    blocked = {cell: world.collides(cell) for cell in world.reachable_cells()}
    state = _lifted(world, "apple", 0.001)
    world.set_state(state)
    fresh.set_state(state)
    changed = 0
    for pose, old in before.items():
        new = world.percept(pose)
        assert new == fresh.percept(pose), pose
        changed += new != old
    assert changed > 0
    for cell in blocked:
        assert world.collides(cell) == fresh.collides(cell), cell
