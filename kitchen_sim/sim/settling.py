"""Settling a dropped object: a short fixed-step simulation in which it is the only body that moves.

The solver runs its full iteration count (`kitchen_sim.sim.bullet.configure`) and bodies at rest pair
with nothing (`kitchen_sim.sim.bodies`), so where a falling body lands on rigid bodies depends on the
bodies it touches and their places, not on what else is in the client, nor on the drops before it;
a multibody needs more (below). In a kitchen with openable bodies, drops settle in clients of their
own (`SettlingClient`), not in the world's:

- A drop that cannot reach an openable body settles in a client holding the kitchen without them.
  The door multibodies are most of a settling step's cost, and leaving them out changes no bit.
- A drop beside an openable body (a multibody: a fridge or cabinet with its door) settles in a
  client holding every body, reset and loaded again before each such drop. A contact with a
  multibody reads state that earlier drops leave behind and that nothing short of a reset clears
  (not a fresh solver, not ``restoreState``, not reloading the multibodies): an object landing on a
  carcass after other drops in one client landed micrometres away from where a fresh world puts it.
  It also depends, in the last digits, on which other bodies the client holds, even far ones,
  though not on where they stand; so the client holds the whole kitchen, as the world does, and the
  drop cache may still key a landing by the bodies near it. A reset client is then a fresh world,
  and every drop lands as in a world that never dropped anything; the reload costs about 12 ms, and
  few drops are beside a door.

Where the scene's files are gone, drops settle in the world's own client instead (see
`KitchenWorld._settle`), and the rare dependence on earlier drops beside a door returns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kitchen_sim.core.errors import SceneError
from kitchen_sim.sim.bodies import DOOR_LINK, GROUP_MOVABLE, MASK_FALLING, MASK_RESTING, load_scene
from kitchen_sim.sim.bullet import configure, connect, pybullet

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


class SettlingClient:
    """A headless client for settling drops: the kitchen without its openable bodies, or a fresh world.

    It loads the same bodies in the same order as the world (`kitchen_sim.sim.bodies.load_scene`), but
    the openable ones unless ``fresh``; a fresh one is reset and loaded again before every drop but
    its first (see the module docstring), so it reads the scene's files each time. Before each drop
    it takes the world's robot pose, movable bodies' poses and door angles.

    Args:
        scene_dir: The compiled scene directory.
        manifest: Its manifest.
        fresh: Whether to reset before every drop and load the openable bodies too.

    Raises:
        SceneError: If a URDF cannot be loaded (the client is disconnected first).

    Attributes:
        fresh: Whether it is reset before every drop.
        drops: How many drops it has settled.
    """

    def __init__(self, scene_dir: Path, manifest: dict[str, Any], *, fresh: bool) -> None:
        self.fresh = fresh
        self._scene_dir, self._manifest = scene_dir, manifest
        self.client = connect()
        self._load()
        self.drops = 0

    def _load(self) -> None:
        try:
            scene = load_scene(self.client, self._scene_dir, self._manifest, openable=self.fresh)
        except BaseException:
            self.close()
            raise
        self._robot, self._uids = scene.robot, scene.uids
        # What each movable body was last placed at here, so a drop moves only what changed.
        self._placed: dict[str, BodyPose] = {}

    def settle(self, name: str, release: BodyPose, bodies: dict[str, BodyPose], robot: BodyPose,
               doors: dict[str, float]) -> BodyPose:
        """Settle one body here, with the others, the robot and the doors where the world has them.

        Args:
            name: The falling body's id.
            release: Where it is let go.
            bodies: Every movable body's pose in the world (the falling one's is ignored).
            robot: The robot's pose.
            doors: Each openable body's door angle, radians (a client without them ignores them).

        Returns:
            Where the body rests, as PyBullet reports it.

        Raises:
            SceneError: If a fresh client cannot load the scene (it is disconnected first), or the
                client was closed.
        """
        if self.client < 0:
            raise SceneError(f"{self._scene_dir}: this settling client was closed")
        c = self.client
        if self.fresh:
            if self.drops:
                pybullet.resetSimulation(physicsClientId=c)
                configure(c)
                self._load()
            for door, angle in doors.items():
                pybullet.resetJointState(self._uids[door], DOOR_LINK, angle, physicsClientId=c)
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
