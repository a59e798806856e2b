"""The robot camera's view of the world, rendered by PyBullet's software renderer (no display, no GPU)."""

from __future__ import annotations

import math

import numpy as np

from kitchen_sim.core.visibility import HEADING_VECTORS
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.world import KitchenWorld

CAMERA_SIZE = (320, 240)
"""Width and height of the robot camera view, in pixels."""
NEAR, FAR = 0.08, 20.0
"""Clip planes in metres; the near plane clears the robot's own camera housing (5 cm ahead of the eye)."""

def rgba_to_rgb(image: object, width: int, height: int) -> np.ndarray:
    """The RGB channels of a PyBullet camera image, as an (height, width, 3) uint8 array."""
    return np.asarray(image, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


def camera_frame(world: KitchenWorld, size: tuple[int, int] = CAMERA_SIZE) -> np.ndarray:
    """Render the robot camera's view at the world's current pose.

    The horizontal field of view is the world's camera field of view; the vertical one follows
    from the aspect ratio.

    Args:
        world: The world.
        size: (width, height) in pixels.

    Returns:
        An (height, width, 3) uint8 image.
    """
    width, height = size
    world.sync_robot()
    eye = world.eye(world.pose)
    fx, fy = HEADING_VECTORS[world.pose.heading]
    view = pybullet.computeViewMatrix(eye.tolist(), [eye[0] + fx, eye[1] + fy, eye[2]], [0, 0, 1])
    half = math.radians(world.camera.fov_deg) / 2
    vertical = math.degrees(2 * math.atan(math.tan(half) * height / width))
    projection = pybullet.computeProjectionMatrixFOV(vertical, width / height, NEAR, FAR)
    image = pybullet.getCameraImage(width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER,
                                    flags=pybullet.ER_NO_SEGMENTATION_MASK, physicsClientId=world.client)
    return rgba_to_rgb(image[2], width, height)
