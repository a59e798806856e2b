"""World snapshots: checking one against a kitchen and against itself before any of it is applied.

A snapshot (`KitchenWorld.get_state`) is JSON: the robot's pose, the held object, the movable
bodies' poses, the doors' angles and the objects' dynamic properties. One read from a file may be
damaged or hand-made, so `parse_snapshot` checks every field and that the fields agree (a door's
angle with its ``isOpen``, the held object with ``isPickedUp`` and with where it waits) before the
world changes anything: a refused snapshot leaves the world as it was.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from kitchen_sim.core.manifest import is_number
from kitchen_sim.core.vocabulary import CAPABILITY_OF_STATE, DYNAMIC_PROPERTIES
from kitchen_sim.sim.settling import PARK, BodyPose

ROUND = 5
"""Decimals kept for settled object poses and door angles, so snapshots and signatures are exact."""


class SnapshotObject(Protocol):
    """What a snapshot check needs to know of an object (`kitchen_sim.sim.world.WorldObject` has it)."""

    states: dict[str, bool]

    def can_change(self, state: str) -> bool:
        """Whether an action can change a dynamic property of the object."""


@dataclass(frozen=True)
class Snapshot:
    """A checked snapshot, its numbers rounded as the world keeps them.

    Attributes:
        pose: The robot's (i, j, heading), heading in 0..3.
        held: The held object's id, or None.
        bodies: The movable bodies' poses that the snapshot gives.
        joints: The door angles it gives, radians.
        states: Per object, the dynamic properties it gives.
    """

    pose: tuple[int, int, int]
    held: str | None
    bodies: dict[str, BodyPose]
    joints: dict[str, float]
    states: dict[str, dict[str, bool]]


def rounded(values: Any, n: int, where: str) -> tuple[float, ...]:
    """Return ``n`` finite numbers rounded to `ROUND` decimals.

    Args:
        values: A list of numbers.
        n: How many there must be.
        where: The field's name, for the error.

    Returns:
        The rounded numbers.

    Raises:
        ValueError: If ``values`` is not ``n`` finite numbers.
    """
    if not isinstance(values, list | tuple) or len(values) != n or not all(is_number(v) for v in values):
        raise ValueError(f"{where}: expected {n} finite numbers, got {values!r}")
    return tuple(round(float(v), ROUND) for v in values)


def _mapping(state: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = state[key]
    if not isinstance(value, Mapping):
        raise ValueError(f"{key}: expected a mapping, got {value!r}")
    return value


def parse_snapshot(state: Any, objects: Mapping[str, SnapshotObject], bodies: Mapping[str, BodyPose],
                   joints: Mapping[str, float]) -> Snapshot:
    """Check a snapshot against a kitchen's current state and convert it; nothing is changed.

    A snapshot may leave bodies, doors or objects out; they keep their current values, and the
    check covers the state that results.

    Args:
        state: The snapshot, as `KitchenWorld.get_state` writes it.
        objects: The kitchen's objects by id, as they are now.
        bodies: The movable bodies' current poses, by id.
        joints: The doors' current angles, by openable object id.

    Returns:
        The checked snapshot.

    Raises:
        ValueError: Naming the field at fault, if a field is missing, malformed or unknown to the
            kitchen, or if fields disagree with each other.
    """
    if not isinstance(state, Mapping):
        raise ValueError(f"expected a mapping, got {type(state).__name__}")
    for key in ("pose", "held", "bodies", "joints", "states"):
        if key not in state:
            raise ValueError(f"missing field {key!r}")
    pose = state["pose"]
    if (not isinstance(pose, list | tuple) or len(pose) != 3
            or not all(isinstance(v, int) and not isinstance(v, bool) for v in pose)):
        raise ValueError(f"pose: expected three integers [i, j, heading], got {pose!r}")
    held = state["held"]
    if held is not None and (not isinstance(held, str) or held not in bodies or held not in objects):
        raise ValueError(f"held: {held!r} is not a pickupable object of this kitchen")
    new_bodies: dict[str, BodyPose] = {}
    for name, body in _mapping(state, "bodies").items():
        if name not in bodies:
            raise ValueError(f"bodies.{name}: not a movable body of this kitchen")
        if not isinstance(body, Mapping) or not {"position", "orientation"} <= body.keys():
            raise ValueError(f"bodies.{name}: expected a position and an orientation")
        new_bodies[name] = (rounded(body["position"], 3, f"bodies.{name}.position"),
                            rounded(body["orientation"], 4, f"bodies.{name}.orientation"))
    new_joints: dict[str, float] = {}
    for name, angle in _mapping(state, "joints").items():
        if name not in joints:
            raise ValueError(f"joints.{name}: not an openable object of this kitchen")
        new_joints[name] = rounded([angle], 1, f"joints.{name}")[0]
    new_states: dict[str, dict[str, bool]] = {}
    for name, props in _mapping(state, "states").items():
        if name not in objects:
            raise ValueError(f"states.{name}: not an object of this kitchen")
        if not isinstance(props, Mapping):
            raise ValueError(f"states.{name}: expected a mapping, got {props!r}")
        new_states[name] = {}
        for prop, value in props.items():
            where = f"states.{name}.{prop}"
            if prop not in DYNAMIC_PROPERTIES:
                raise ValueError(f"{where}: not a dynamic property (expected one of {sorted(DYNAMIC_PROPERTIES)})")
            if not isinstance(value, bool):
                raise ValueError(f"{where}: expected true or false, got {value!r}")
            obj = objects[name]
            if value != obj.states[prop] and not obj.can_change(prop):
                raise ValueError(f"{where}: {name} is not {CAPABILITY_OF_STATE[prop].name}")
            new_states[name][prop] = value
    _check_agreement(held, {**bodies, **new_bodies}, {**joints, **new_joints},
                     {k: {**o.states, **new_states.get(k, {})} for k, o in objects.items()})
    i, j, heading = pose
    return Snapshot((i, j, heading % 4), held, new_bodies, new_joints, new_states)


def _check_agreement(held: str | None, bodies: Mapping[str, BodyPose], joints: Mapping[str, float],
                     states: Mapping[str, Mapping[str, bool]]) -> None:
    """Refuse a state whose fields disagree: cached answers are keyed by angles and poses, not by the flags."""
    for name in bodies:
        if name in states and states[name]["isPickedUp"] != (name == held):
            raise ValueError(f"states.{name}.isPickedUp: {states[name]['isPickedUp']} while held is {held!r}")
    if held is not None and bodies[held][0] != PARK:
        raise ValueError(f"bodies.{held}.position: the held object waits at {list(PARK)}, "
                         f"not {list(bodies[held][0])}")
    for name, angle in joints.items():
        if states[name]["isOpen"] != (angle != 0.0):
            raise ValueError(f"states.{name}.isOpen: {states[name]['isOpen']} while its door is at {angle} rad")
