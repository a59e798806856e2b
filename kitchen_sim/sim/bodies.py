"""Loading a compiled kitchen's URDFs into a PyBullet client, with the collision groups queries rely on.

`KitchenWorld` loads every body; the clients that settle drops (`kitchen_sim.sim.settling`) load the
same bodies, in the same order, with or without the openable ones.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

from kitchen_sim.core.errors import SceneError
from kitchen_sim.core.paths import assets_dir
from kitchen_sim.sim.bullet import pybullet, quiet_stdout

ROBOT_HOVER = 0.005
"""The base floats this far above the floor, so touching the floor is not a collision."""
DOOR_LINK = 0
"""An openable body's door: its one joint, and the link that joint moves."""

#: Collision filter groups: rays see static structure and movable things (small objects, doors), never
#: the robot. Bullet's defaults (1 dynamic, 2 static) are overridden on every body.
GROUP_STATIC, GROUP_MOVABLE, GROUP_ROBOT = 8, 16, 32
RAY_MASK = GROUP_STATIC | GROUP_MOVABLE
#: Dynamics pairs: PyBullet pairs two bodies when either one's mask admits the other's group (its
#: default filter mode is OR). Bodies at rest admit no group but the rays', so they never pair with
#: each other: while a dropped object settles, the solver and the narrow phase see only the pairs of
#: the falling body, whose mask admits everything. (Two bodies at rest never exchange forces, and
#: with the solver run to its full iteration count, see `kitchen_sim.sim.bullet.configure`, their pairs
#: change no settled pose: they only cost time.) Queries (closest points, rays) ignore these masks.
#: Bit 1 is the group PyBullet gives a ray, which a body's mask must admit for rays to hit it.
RAY_GROUP = 1
MASK_RESTING = RAY_GROUP
MASK_FALLING = GROUP_STATIC | GROUP_MOVABLE | GROUP_ROBOT | RAY_GROUP


class LoadedScene(NamedTuple):
    """The PyBullet body ids of a loaded kitchen.

    Attributes:
        robot: The robot's body.
        room: The walls and floor.
        uids: Each manifest body's id, by its own id, in manifest order.
    """

    robot: int
    room: int
    uids: dict[str, int]


def load_urdf(client: int, path: Path, position: tuple[float, ...], yaw_deg: float, fixed: bool = True,
              maximal: bool = False) -> int:
    """Load one URDF, turned about the vertical axis.

    Args:
        client: The PyBullet client.
        path: The URDF file.
        position: Where its base goes, metres.
        yaw_deg: Its turn, degrees.
        fixed: Whether its base is fixed.
        maximal: Whether to load it as a plain rigid body rather than a multibody.

    Returns:
        The body id.

    Raises:
        SceneError: If the file is missing or PyBullet cannot load it.
    """
    if not path.is_file():
        raise SceneError(f"{path}: URDF file not found")
    quat = pybullet.getQuaternionFromEuler((0.0, 0.0, math.radians(yaw_deg)))
    try:
        with quiet_stdout():
            return pybullet.loadURDF(str(path), position, quat, useFixedBase=fixed,
                                     useMaximalCoordinates=maximal, physicsClientId=client)
    except pybullet.error:
        raise SceneError(f"{path}: PyBullet cannot load this URDF (malformed XML or missing mesh)") from None


def load_scene(client: int, scene_dir: Path, manifest: dict[str, Any], *, openable: bool = True) -> LoadedScene:
    """Load the robot, the room and a manifest's bodies, each with its collision group and dynamics.

    Args:
        client: The PyBullet client.
        scene_dir: The compiled scene directory.
        manifest: Its manifest, checked by `kitchen_sim.core.manifest.read_manifest`.
        openable: Whether to load the openable bodies (fridges, cabinets) too.

    Returns:
        The body ids.

    Raises:
        SceneError: For a URDF that cannot be loaded.
    """
    c = client
    robot = load_urdf(c, assets_dir() / "robot" / "robot.urdf", (0.0, 0.0, ROBOT_HOVER), 0.0, maximal=True)
    pybullet.setCollisionFilterGroupMask(robot, -1, GROUP_ROBOT, MASK_RESTING, physicsClientId=c)
    room = load_urdf(c, scene_dir / "room.urdf", (0.0, 0.0, 0.0), 0.0, maximal=True)
    pybullet.setCollisionFilterGroupMask(room, -1, GROUP_STATIC, MASK_RESTING, physicsClientId=c)
    uids: dict[str, int] = {}
    for body in manifest["bodies"]:
        ident, pickupable, opens = body["id"], body["pickupable"], body["openable"]
        if opens and not openable:
            continue
        # Bodies without a joint load as plain rigid bodies: a multibody costs the solver even when fixed.
        uid = load_urdf(c, scene_dir / body["urdf"], tuple(body["position"]), float(body["yaw"]),
                        fixed=not pickupable, maximal=not opens)
        # Bullet files fixed bodies under its own static group (2) unless told otherwise; name the
        # groups explicitly so rays can tell structure from movable things.
        if pickupable:
            # Friction and damping are set once, here: were they set at a body's first drop, a body
            # never dropped would touch a falling one differently.
            pybullet.changeDynamics(uid, -1, mass=0.0, rollingFriction=0.01, spinningFriction=0.01,
                                    linearDamping=0.5, angularDamping=0.5, physicsClientId=c)
            pybullet.setCollisionFilterGroupMask(uid, -1, GROUP_MOVABLE, MASK_RESTING, physicsClientId=c)
        else:
            pybullet.setCollisionFilterGroupMask(uid, -1, GROUP_STATIC, MASK_RESTING, physicsClientId=c)
        if opens:
            pybullet.setCollisionFilterGroupMask(uid, DOOR_LINK, GROUP_MOVABLE, MASK_RESTING, physicsClientId=c)
        uids[ident] = uid
    return LoadedScene(robot, room, uids)
