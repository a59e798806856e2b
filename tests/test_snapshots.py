"""World snapshots: what `set_state` refuses, that a refusal changes nothing, what `invalidate_caches` reads back."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kitchen_sim.core.actions import Actions
from kitchen_sim.core.mdp import Pose
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.settling import PARK
from kitchen_sim.sim.world import DROP_AHEAD
from tests.test_world import _holding, cached


def _copy(state: dict) -> dict:
    return json.loads(json.dumps(state))


def _set(path: str, value):
    """An edit that sets one field of a snapshot, by a dotted path."""
    def edit(state: dict) -> None:
        *parents, last = path.split(".")
        node = state
        for key in parents:
            node = node[key]
        node[last] = value
    return edit


BAD = {
    "pose": _set("pose", ["a", 1, 0]),
    "pose, three integers": _set("pose", [1.5, 1, 0]),
    "held": _set("held", "table"),
    "bodies.table": _set("bodies.table", {"position": [0, 0, 0], "orientation": [0, 0, 0, 1]}),
    "bodies.egg.position": _set("bodies.egg.position", [1.0, "x", 1.0]),
    "bodies.egg.orientation": _set("bodies.egg.orientation", [0.0, 0.0, 1.0]),
    "joints.fridge": _set("joints.fridge", float("nan")),
    "joints.sink": _set("joints.sink", 0.0),
    "states.ghost": _set("states.ghost", {}),
    "states.egg.isWet": _set("states.egg.isWet", True),
    "states.egg.isToggled": _set("states.egg.isToggled", 1),
    "states.egg.isOpen": _set("states.egg.isOpen", True),
    "states.egg.isPickedUp": _set("states.egg.isPickedUp", True),
    "states.fridge.isOpen": _set("states.fridge.isOpen", True),
}


@pytest.mark.parametrize("field", sorted(BAD))
def test_a_refused_snapshot_names_its_field_and_changes_nothing(world_factory, field):
    world = world_factory("fridge-apple")
    fresh = world_factory("fridge-apple")
    before = world.get_state()
    poses = [Pose(i, j, h) for i, j in sorted(world.reachable_cells()) for h in range(4)][::9]
    seen = [world.percept(p) for p in poses]
    snapshot = _copy(before)
    # A valid change that a half-applied snapshot would leave behind.
    snapshot["bodies"]["apple"]["position"] = [1.0, 1.0, 1.0]
    snapshot["pose"] = [world.start_pose.i, world.start_pose.j, 2]
    BAD[field](snapshot)
    with pytest.raises(ValueError, match=field.split(",")[0].replace(".", r"\.")):
        world.set_state(snapshot)
    assert world.get_state() == before
    assert [world.percept(p) for p in poses] == seen == [fresh.percept(p) for p in poses]
    position = pybullet.getBasePositionAndOrientation(world.objects["apple"].uid, physicsClientId=world.client)[0]
    assert list(position) == pytest.approx(before["bodies"]["apple"]["position"])


def test_a_held_object_must_wait_parked_and_be_marked_picked_up(world_factory):
    world = world_factory("fridge-apple")
    state = _copy(world.get_state())
    state["held"] = "egg"
    with pytest.raises(ValueError, match=r"states\.egg\.isPickedUp"):
        world.set_state(state)
    state["states"]["egg"]["isPickedUp"] = True
    with pytest.raises(ValueError, match=r"bodies\.egg\.position: the held object waits at"):
        world.set_state(state)
    state["bodies"]["egg"] = {"position": list(PARK), "orientation": [0.0, 0.0, 0.0, 1.0]}
    world.set_state(state)
    assert world.held == "egg" and world.get_state() == state


def test_an_open_door_is_a_door_at_an_angle(world_factory):
    world = world_factory("fridge-apple")
    state = _copy(world.get_state())
    state["joints"]["fridge"] = 0.7
    with pytest.raises(ValueError, match=r"states\.fridge\.isOpen: False while its door is at 0\.7 rad"):
        world.set_state(state)
    state["states"]["fridge"]["isOpen"] = True
    world.set_state(state)
    assert world.objects["fridge"].states["isOpen"] and world.get_state() == state


def test_invalidate_caches_reads_the_flags_back_with_the_bodies(request, world_factory):
    world = cached(request, "fridge-apple")
    fresh = world_factory("fridge-apple")
    fridge = world.objects["fridge"]
    pybullet.resetJointState(fridge.uid, fridge.door_joint, 1.2, physicsClientId=world.client)
    state = _copy(world.get_state())
    world.set_state({**state, "held": "egg", "states": {**state["states"], "egg": {**state["states"]["egg"],
                     "isPickedUp": True}}, "bodies": {**state["bodies"], "egg": {"position": list(PARK),
                                                                                "orientation": [0, 0, 0, 1]}}})
    egg = world.objects["egg"].uid
    pybullet.resetBasePositionAndOrientation(egg, (1.0, 1.0, 1.0), (0, 0, 0, 1), physicsClientId=world.client)
    world.invalidate_caches()
    moved = world.get_state()
    assert moved["joints"]["fridge"] == 1.2 and moved["states"]["fridge"]["isOpen"]
    # The held egg was moved out of where held objects wait, so it is no longer held.
    assert moved["held"] is None and not moved["states"]["egg"]["isPickedUp"]
    assert moved["bodies"]["egg"]["position"] == [1.0, 1.0, 1.0]
    fresh.set_state(moved)
    poses = [Pose(i, j, h) for i, j in sorted(fresh.reachable_cells()) for h in range(4)][::7]
    assert [world.percept(p) for p in poses] == [fresh.percept(p) for p in poses]


def _step_both(cached: KitchenEnv, fresh: KitchenEnv, actions) -> list[dict]:
    infos = []
    for a in actions:
        one, two = cached.step(int(a)), fresh.step(int(a))
        np.testing.assert_array_equal(one[0], two[0])
        assert one[1:] == two[1:]
        infos.append(one[4])
    return infos


@pytest.mark.parametrize("change", ["world.set_state", "world.pose", "invalidate_caches"])
def test_an_env_follows_its_world_changed_from_outside(change):
    # The env's transition table is keyed by the state it last saw; a world changed behind its back
    # must not replay transitions from that state (which would move the apple back, say).
    cached, fresh = KitchenEnv("grab-apple"), KitchenEnv("grab-apple", cache=False)
    rng = np.random.default_rng(11)
    warm = rng.integers(12, size=400)
    cached.reset(seed=0)
    for a in [Actions.RotateLeft, *warm]:
        cached.step(int(a))
    cached.reset(seed=0)
    world = cached.world
    if change == "world.set_state":
        state = _copy(world.get_state())
        state["bodies"]["apple"]["position"] = [1.0, 1.0, 1.0]
        world.set_state(state)
    elif change == "world.pose":
        world.pose = Pose(world.start_pose.i, world.start_pose.j, 2)
    else:
        pybullet.resetBasePositionAndOrientation(world.objects["apple"].uid, (1.0, 1.0, 1.0), (0, 0, 0, 1),
                                                 physicsClientId=world.client)
        world.invalidate_caches()
    fresh.reset(seed=0)
    fresh.set_state(cached.get_state())
    _step_both(cached, fresh, [Actions.RotateLeft, *warm[:300]])
    cached.close()
    fresh.close()


def test_furniture_moved_through_pybullet_voids_the_cached_transitions():
    # A chair carried into the robot's way: the signature holds only movable bodies, so only the
    # epoch that `invalidate_caches` starts keeps the env from replaying moves through it.
    cached, fresh = KitchenEnv("grab-apple"), KitchenEnv("grab-apple", cache=False)
    ahead = [Actions.MoveAhead] * 3
    for env in (cached, fresh):
        env.reset(seed=0)
        assert not any(info["failed"] for *_, info in (env.step(a) for a in ahead))
        env.reset(seed=0)
        world = env.world
        chair = world.uid_of("chair-1")
        (_, _, z), quat = pybullet.getBasePositionAndOrientation(chair, physicsClientId=world.client)
        x, y = world.cell_xy((world.start_pose.i + 2, world.start_pose.j))
        pybullet.resetBasePositionAndOrientation(chair, (x, y, z), quat, physicsClientId=world.client)
        world.invalidate_caches()
    infos = _step_both(cached, fresh, [*ahead, *np.random.default_rng(3).integers(12, size=300)])
    assert [info["fail_reason"] for info in infos[:3]] == ["collision"] * 3
    cached.close()
    fresh.close()


@pytest.mark.parametrize("caching", [False, True])
def test_drops_after_invalidate_caches_land_on_furniture_moved_through_pybullet(request, world_factory, caching):
    # The settling clients load the scene's files, which still have the table where it was; and a
    # caching world must not answer from before the move.
    world = cached(request, "grab-apple") if caching else world_factory("grab-apple")
    table = world.uid_of("table")
    top = pybullet.getAABB(table, -1, physicsClientId=world.client)[1][2]
    (_, _, z), quat = pybullet.getBasePositionAndOrientation(table, physicsClientId=world.client)
    world.set_state(_holding(world.get_state(), "egg", world.start_pose))
    assert _drop_height(world) < 0.2, "the egg should land on the floor in front of the start"
    x, y = world.cell_xy(world.start_pose.cell)
    pybullet.resetBasePositionAndOrientation(table, (x + DROP_AHEAD, y, z), quat, physicsClientId=world.client)
    world.invalidate_caches()
    world.set_state(_holding(world.get_state(), "egg", world.start_pose))
    assert _drop_height(world) > top - 0.05


def _drop_height(world) -> float:
    outcome = world.drop()
    assert outcome.ok, outcome.reason
    return world.get_state()["bodies"][outcome.target]["position"][2]


def _carry(world, name: str, xy: tuple[float, float]) -> None:
    """Move a static body through PyBullet, keeping its height and turn, and tell the world."""
    uid = world.uid_of(name)
    (_, _, z), quat = pybullet.getBasePositionAndOrientation(uid, physicsClientId=world.client)
    pybullet.resetBasePositionAndOrientation(uid, (*xy, z), quat, physicsClientId=world.client)
    world.invalidate_caches()


def test_a_state_from_before_invalidate_caches_comes_back_under_a_new_signature():
    # world.reset() brings back the start recorded before the chair moved; under its old signature
    # the env would take it for the state it left and replay the move through the chair.
    env = KitchenEnv("grab-apple")
    env.reset(seed=0)
    assert not env.step(Actions.MoveAhead)[4]["failed"]
    env.reset(seed=0)
    world = env.world
    before = world.signature
    _carry(world, "chair-1", world.cell_xy((world.start_pose.i + 2, world.start_pose.j)))
    world.reset()
    assert world.signature != before and world.pose == world.start_pose
    info = env.step(Actions.MoveAhead)[4]
    assert info["failed"] and info["fail_reason"] == "collision"
    env.close()


def test_subgoal_starts_are_worked_out_again_after_invalidate_caches():
    # The garbage can carried into the fridge door's swing: the door can no longer be opened from
    # anywhere, so the start at sub-goal 1 (the fridge open) no longer exists.
    env = KitchenEnv("fridge-apple")
    env.reset(seed=0, options={"subgoal": 1})
    assert env.world.objects["fridge"].states["isOpen"]
    env.reset(seed=0)
    _carry(env.world, "garbage-can", (5.65, 4.85))
    with pytest.raises(ValueError, match=r"sub-goal 0 \(OpenObject\(Fridge\)\) cannot be done from any reachable pose"):
        env.reset(seed=0, options={"subgoal": 1})
    env.close()


def test_a_spec_cannot_start_an_object_held(tmp_path):
    from kitchen_sim.authoring.builder import template
    from kitchen_sim.core.errors import SpecError

    spec = tmp_path / "held.toml"
    text = template("held")
    at = text.index("[[objects]]")
    spec.write_text(text[:at] + text[at:].replace("\n", "\nstates = {isPickedUp = true}\n", 1))
    with pytest.raises(SpecError, match=r"objects\[0\]\.states\.isPickedUp: an object starts in the kitchen"):
        KitchenEnv(str(spec))
