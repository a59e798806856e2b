"""Settling a dropped object: a short fixed-step simulation in which it is the only body that moves.

The solver runs its full iteration count (`kitchen_sim.bullet.connect`) and bodies at rest pair
with nothing (`kitchen_sim.bodies`), so where a falling body lands depends on the bodies it touches
and their places, not on what else is in the client. A drop that cannot reach an openable body
therefore settles in a second client holding the kitchen without them (`DoorlessClient`): the door
multibodies are most of a settling step's cost, and leaving them out changes no bit of the answer.
Such a drop does not depend on earlier drops either. One that touches an openable body (a
multibody) still can, rarely and by micrometres: some state of the multibody solver outlives a
drop, and it is not known which.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kitchen_sim.bodies import GROUP_MOVABLE, MASK_FALLING, MASK_RESTING, load_scene
from kitchen_sim.bullet import connect, pybullet

SETTLE_STEPS = 24
SETTLE_DT = 1.0 / 120.0
PARK = (100.0, 100.0, 0.5)
"""Where held objects wait, far outside any kitchen, out of every query."""

BodyPose = tuple[tuple[float, ...], tuple[float, ...]]
"""A body's position and orientation quaternion."""


def settle(client: int, uid: int, release: BodyPose) -> BodyPose:
    """Let a body fall from a pose for `SETTLE_STEPS` steps of `SETTLE_DT`, and return where it rests.

    The body is made dynamic for the fall and static again after it, at rest.

    Args:
        client: The PyBullet client.
        uid: The body.
        release: Where it is let go.

    Returns:
        Its pose after the last step, as PyBullet reports it.
    """
    c = client
    # Contact manifolds persist between steps and warm-start the solver; dropping the body's old
    # pairs first makes the settled pose depend only on where it was released.
    pybullet.resetBasePositionAndOrientation(uid, PARK, (0, 0, 0, 1), physicsClientId=c)
    pybullet.performCollisionDetection(physicsClientId=c)
    pybullet.resetBasePositionAndOrientation(uid, *release, physicsClientId=c)
    pybullet.setGravity(0, 0, -9.81, physicsClientId=c)
    pybullet.setTimeStep(SETTLE_DT, physicsClientId=c)
    pybullet.changeDynamics(uid, -1, mass=0.2, physicsClientId=c)
    pybullet.setCollisionFilterGroupMask(uid, -1, GROUP_MOVABLE, MASK_FALLING, physicsClientId=c)
    pybullet.resetBaseVelocity(uid, (0, 0, 0), (0, 0, 0), physicsClientId=c)
    for _ in range(SETTLE_STEPS):
        pybullet.stepSimulation(physicsClientId=c)
    pybullet.changeDynamics(uid, -1, mass=0.0, physicsClientId=c)
    # Changing the mass re-adds the body to the world under Bullet's default filter group.
    pybullet.setCollisionFilterGroupMask(uid, -1, GROUP_MOVABLE, MASK_RESTING, physicsClientId=c)
    pybullet.resetBaseVelocity(uid, (0, 0, 0), (0, 0, 0), physicsClientId=c)
    pos, quat = pybullet.getBasePositionAndOrientation(uid, physicsClientId=c)
    return tuple(pos), tuple(quat)


class DoorlessClient:
    """A second headless client with a kitchen's bodies but the openable ones, for settling drops.

    It loads the same bodies in the same order as the world (`kitchen_sim.bodies.load_scene`), and
    before each drop takes the world's robot pose and movable bodies' poses.

    Args:
        scene_dir: The compiled scene directory.
        manifest: Its manifest.

    Raises:
        SceneError: If a URDF cannot be loaded (the client is disconnected first).

    Attributes:
        drops: How many drops it has settled.
    """

    def __init__(self, scene_dir: Path, manifest: dict[str, Any]) -> None:
        self.client = connect()
        try:
            scene = load_scene(self.client, scene_dir, manifest, openable=False)
        except BaseException:
            self.close()
            raise
        self._robot, self._uids = scene.robot, scene.uids
        # What each movable body was last placed at here, so a drop moves only what changed.
        self._placed: dict[str, BodyPose] = {}
        self.drops = 0

    def settle(self, name: str, release: BodyPose, bodies: dict[str, BodyPose], robot: BodyPose) -> BodyPose:
        """Settle one body here, with the others and the robot where the world has them.

        Args:
            name: The falling body's id.
            release: Where it is let go.
            bodies: Every movable body's pose in the world (the falling one's is ignored).
            robot: The robot's pose.

        Returns:
            Where the body rests, as PyBullet reports it.
        """
        c = self.client
        for other, pose in bodies.items():
            if other != name and self._placed.get(other) != pose:
                pybullet.resetBasePositionAndOrientation(self._uids[other], *pose, physicsClientId=c)
                self._placed[other] = pose
        pybullet.resetBasePositionAndOrientation(self._robot, *robot, physicsClientId=c)
        # The falling body ends wherever it landed here; the next drop places it again.
        self._placed.pop(name, None)
        self.drops += 1
        return settle(c, self._uids[name], release)

    def close(self) -> None:
        """Disconnect the client."""
        if self.client >= 0:
            pybullet.disconnect(physicsClientId=self.client)
            self.client = -1
