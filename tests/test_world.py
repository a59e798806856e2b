"""Physics of KitchenWorld on the real bundled kitchens: each assertion fails if the physics is wrong."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from kitchen_sim.authoring.compiler import OPEN_ANGLE
from kitchen_sim.core.errors import SceneError, SpecError, UnknownKitchenError
from kitchen_sim.core.mdp import Pose
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import KITCHEN_NAMES, resolve_scene
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.cache import BoundedCache
from kitchen_sim.sim.cached_world import CachedWorld
from kitchen_sim.sim.world import PARK, RAY_MASK, KitchenWorld

DATA = Path(__file__).parent / "data"


def cached(request, name: str, **kwargs) -> CachedWorld:
    """A caching world, closed after the test."""
    world = CachedWorld(name, **kwargs)
    request.addfinalizer(world.close)
    return world


def _beside_the_doors_everywhere(monkeypatch, world: KitchenWorld) -> None:
    """Make every drop settle as if beside the doors: one door's box is made to meet every region."""
    door = next(o.uid for o in world.objects.values() if o.openable)
    boxes = world._door_boxes
    monkeypatch.setattr(world, "_door_boxes", lambda: (*boxes(), (door, ((-1e9, -1e9, -1e9), (1e9, 1e9, 1e9)))))

TABLE1 = {"grab-apple": 399, "lights-off": 690, "coffee-on": 532, "open-fridge": 360, "fridge-apple": 399}


def _poses(world: KitchenWorld):
    for i, j in sorted(world.reachable_cells()):
        for h in range(4):
            yield Pose(i, j, h)


def _goto_plan_step(name: str, plans, upto_action: str) -> KitchenEnv:
    """An env that has followed the optimal plan up to (not including) the first given action."""
    env = KitchenEnv(name)
    env.reset(seed=0)
    for action in plans(name).actions:
        if action.name == upto_action:
            break
        env.step(action)
    return env


@pytest.mark.parametrize("name", KITCHEN_NAMES)
def test_reachable_cells_match_table1(world_factory, name):
    count = len(world_factory(name).reachable_cells())
    assert abs(count - TABLE1[name]) <= 0.02 * TABLE1[name], (name, count)


def test_wall_blocks_move(world_factory):
    world = world_factory("grab-apple")
    world.pose = Pose(1, 10, 2)  # x = 0.25 m, facing the west wall at x = 0
    assert (1, 10) in world.reachable_cells()
    outcome = world.move(-1, 0)
    assert not outcome.ok and outcome.reason == "collision"
    assert world.pose == Pose(1, 10, 2)
    # The wall is what blocks: with the room body moved away, the same cell is free.
    pybullet.resetBasePositionAndOrientation(world.room, (50, 50, 0), (0, 0, 0, 1), physicsClientId=world.client)
    assert not world.collides((0, 10))


def test_cabinet_hides_object_behind_it(world_factory):
    world = world_factory("lights-off")
    pose = Pose(21, 24, 2)  # facing west along the north wall, cabinet-1 between the robot and the sink
    sink = world.objects["sink"]
    in_view, dist = world.camera.in_view(world.eye(pose), pose.heading, sink.samples)
    assert in_view.all() and (dist <= world.camera.visibility_distance).all()
    assert "sink" not in [s.object_id for s in world.percept(pose).visible]
    rays = pybullet.rayTestBatch([world.eye(pose).tolist()] * 9, sink.samples.tolist(), collisionFilterMask=RAY_MASK,
                                 physicsClientId=world.client)
    assert {r[0] for r in rays} == {world.objects["cabinet-1"].uid}
    pybullet.resetBasePositionAndOrientation(world.objects["cabinet-1"].uid, (50, 50, 0), (0, 0, 0, 1),
                                             physicsClientId=world.client)
    world.invalidate_caches()
    assert "sink" in [s.object_id for s in world.percept(pose).visible]


def test_partly_hidden_object_still_counts(world_factory):
    world = world_factory("coffee-on")
    found = []
    for pose in _poses(world):
        eye = world.eye(pose)
        for sighting in world.percept(pose).visible:
            obj = world.objects[sighting.object_id]
            mask, _ = world.camera.in_view(eye, pose.heading, obj.samples)
            targets = obj.samples[mask]
            rays = pybullet.rayTestBatch([eye.tolist()] * len(targets), targets.tolist(),
                                         collisionFilterMask=RAY_MASK, physicsClientId=world.client)
            if any(r[0] not in (obj.uid, -1) for r in rays):
                found.append((pose, obj.id))
    assert any(oid.startswith("cup") or oid == "coffee-machine" for _, oid in found), found[:5]


def test_closed_fridge_hides_apple_and_open_fridge_shows_it(plans):
    env = _goto_plan_step("fridge-apple", plans, "PickupObject")
    world = env.world
    assert world.objects["fridge"].states["isOpen"]
    pose = world.pose
    assert "apple" in world.percept().reachable
    open_state = world.get_state()
    closed = json.loads(json.dumps(open_state))
    closed["joints"]["fridge"] = 0.0
    closed["states"]["fridge"]["isOpen"] = False
    world.set_state(closed)
    assert world.pose == pose
    mask, _ = world.camera.in_view(world.eye(pose), pose.heading, world.objects["apple"].samples)
    assert mask.any()
    assert "apple" not in [s.object_id for s in world.percept().visible]
    world.set_state(open_state)
    assert "apple" in world.percept().reachable
    env.close()


def test_open_door_blocks_the_cell_it_swings_into(plans):
    env = _goto_plan_step("fridge-apple", plans, "OpenObject")
    world = env.world
    closed = world.get_state()
    before = world.reachable_cells()
    assert world.set_door("fridge", True).ok
    after = world.reachable_cells()
    blocked = sorted(before - after)
    assert blocked, "opening the door blocked no cell"
    cell = blocked[0]
    assert world.collides(cell)
    fridge = world.objects["fridge"]
    world._place_robot(cell)
    assert pybullet.getClosestPoints(world.robot, fridge.uid, 0.0, linkIndexB=fridge.door_joint,
                                     physicsClientId=world.client)
    world.sync_robot()
    world.set_state(closed)
    assert not world.collides(cell)
    env.close()


def test_opening_fails_from_the_blocked_side_in_open_fridge(world_factory):
    world = world_factory("open-fridge")
    start = world.get_state()
    results = []
    for pose in _poses(world):
        world.pose = pose
        if "fridge" in world.percept().reachable:
            outcome = world.set_door("fridge", True)
            results.append(outcome)
            if outcome.ok:
                world.set_state(start)
            else:
                assert world.objects["fridge"].states["isOpen"] is False
                assert pybullet.getJointState(world.objects["fridge"].uid, 0, physicsClientId=world.client)[0] == 0
    blocked = [r for r in results if not r.ok]
    assert any(r.ok for r in results)
    assert blocked and all(r.reason == "door swing blocked by robot" for r in blocked)


def test_toggle_into_current_state_fails(plans):
    env = _goto_plan_step("lights-off", plans, "ToggleObjectOff")
    world = env.world
    assert world.objects["light-switch"].states["isToggled"]
    outcome = world.toggle("light-switch", True)
    assert not outcome.ok and "already on" in outcome.reason
    assert world.toggle("light-switch", False).ok
    outcome = world.toggle("light-switch", False)
    assert not outcome.ok and "already off" in outcome.reason
    env.close()


def test_pickup_and_drop_round_trip(plans):
    env = _goto_plan_step("grab-apple", plans, "PickupObject")
    world = env.world
    start_pos = pybullet.getBasePositionAndOrientation(world.objects["apple"].uid, physicsClientId=world.client)[0]
    assert world.pickup("apple").ok
    assert world.held == "apple" and world.objects["apple"].states["isPickedUp"]
    assert not world.pickup("bowl").ok  # hands full
    # The held apple has left the scene's collision set: nothing overlaps where it was.
    lo = np.array(start_pos) - 0.05
    hits = pybullet.getOverlappingObjects(lo.tolist(), (lo + 0.1).tolist(), physicsClientId=world.client) or []
    assert world.objects["apple"].uid not in {b for b, _ in hits}
    world.rotate(2)  # face away from the island, onto free floor
    assert world.drop().ok
    assert world.held is None and not world.objects["apple"].states["isPickedUp"]
    pos = np.array(pybullet.getBasePositionAndOrientation(world.objects["apple"].uid, physicsClientId=world.client)[0])
    x, y = world.cell_xy(world.pose.cell)
    fx, fy = (1, 0, -1, 0)[world.pose.heading], (0, 1, 0, -1)[world.pose.heading]
    assert np.allclose(pos[:2], [x + 0.45 * fx, y + 0.45 * fy], atol=0.05)
    assert 0.03 <= pos[2] <= 0.06  # resting on the floor: radius 0.04
    assert world.pickup("apple").ok, "the dropped apple can be picked up again"
    env.close()


def test_a_drop_fails_with_nothing_held_or_facing_a_wall_close_by(world_factory):
    world = world_factory("grab-apple")
    world.pose = Pose(8, 8, 0)
    world.pose = Pose(world.start_pose.i, world.start_pose.j, 0)
    world.held = None
    assert world.drop().reason == "nothing held"
    world.set_state(_holding(world.get_state(), "bowl", Pose(1, 10, 2)))  # facing the west wall, 0.25 m away
    outcome = world.drop()
    assert not outcome.ok and outcome.reason == "the way in front is blocked"
    assert world.held == "bowl"


def test_get_state_set_state_round_trip(world_factory):
    world = world_factory("fridge-apple")
    env = KitchenEnv("fridge-apple")
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for a in rng.integers(12, size=60):
        env.step(int(a))
    snapshot = json.loads(json.dumps(env.world.get_state()))
    percept = env.world.percept()
    for a in rng.integers(12, size=60):
        env.step(int(a))
    env.world.set_state(snapshot)
    assert env.world.get_state() == snapshot
    assert env.world.percept() == percept
    del world
    env.close()


def test_same_actions_give_bit_identical_states():
    states = []
    for _ in range(2):
        env = KitchenEnv("grab-apple", cache=False)
        env.reset(seed=0)
        rng = np.random.default_rng(11)
        trace = []
        for a in rng.integers(12, size=400):
            _, r, term, _, info = env.step(int(a))
            trace.append((r, info["fail_reason"]))
            if term:
                env.reset()
        states.append((json.dumps(env.world.get_state()), trace))
        env.close()
    assert states[0] == states[1]


def _holding(state: dict, oid: str, pose: Pose) -> dict:
    """A snapshot with one object picked up (parked, as `pickup` leaves it) and the robot at a pose."""
    state = json.loads(json.dumps(state))
    state["held"], state["pose"] = oid, list(pose)
    state["states"][oid]["isPickedUp"] = True
    state["bodies"][oid] = {"position": list(PARK), "orientation": [0.0, 0.0, 0.0, 1.0]}
    return state


@pytest.mark.slow
def test_a_drop_lands_alike_whatever_the_world_went_through(world_factory):
    # Bullet's solver used to stop on the residual of every constraint in the world, so where a
    # dropped object landed depended, rarely and in the last digits, on the drops before it; with
    # that, a restored snapshot did not always carry on as the original world did.
    worn = world_factory("grab-apple")
    poses = list(_poses(worn))
    movable = sorted(k for k, o in worn.objects.items() if o.pickupable)
    rng = np.random.default_rng(0)
    dropped = 0
    for _ in range(400):
        oid = movable[int(rng.integers(len(movable)))]
        before = worn.get_state()
        worn.set_state(_holding(before, oid, poses[int(rng.integers(len(poses)))]))
        if worn.drop().ok:
            dropped += 1
        else:
            worn.set_state(before)
    state = worn.get_state()
    fresh = world_factory("grab-apple")
    fresh.set_state(state)
    assert dropped > 200
    landed = {"worn": [], "fresh": []}
    for oid in movable:
        for pose in poses[::9]:
            for name, world in (("worn", worn), ("fresh", fresh)):
                world.set_state(_holding(state, oid, pose))
                outcome = world.drop()
                landed[name].append((outcome.ok, world.get_state()["bodies"][oid]))
    assert sum(ok for ok, _ in landed["fresh"]) > 500
    assert landed["worn"] == landed["fresh"]


def test_a_drop_onto_a_carcass_lands_alike_after_other_drops_beside_the_doors(world_factory, monkeypatch):
    # Every drop here settles in the client with the doors; in one client that is not reset, the first
    # drop (onto the floor, metres away) moved where the second lands on cabinet-2's carcass.
    case = json.loads((DATA / "carcass_drop_history.json").read_text())
    oid = case["object"]
    landed = []
    for history in ((), ("first",)):
        world = world_factory("open-fridge")
        _beside_the_doors_everywhere(monkeypatch, world)
        for step in (*history, "second"):
            world.set_state(_holding(case[step]["state"], oid, Pose(*case[step]["pose"])))
            assert world.drop().ok
        landed.append(world.get_state()["bodies"][oid])
        assert world._settlers[True].drops == len(history) + 1 and False not in world._settlers
    assert landed[0]["position"][2] > 0.9, "it lands on the carcass"
    assert landed[1] == landed[0]


def test_drops_beside_open_doors_land_as_in_a_fresh_world(world_factory):
    # In front of open-fridge's fridge with every door open, each object lands on the floor where the
    # shut door would have been; a client that kept its doors shut would push it aside.
    world = world_factory("open-fridge")
    state = world.get_state()
    for door in world._openable:
        state["joints"][door] = OPEN_ANGLE
        state["states"][door]["isOpen"] = True
    pose = Pose(9, 5, 0)
    for oid in ("apple", "egg", "cup", "potato"):
        world.set_state(_holding(state, oid, pose))
        assert world.drop().ok
        # A fresh world's first drop, settled in its own client: no history, doors as the snapshot has them.
        fresh = world_factory("open-fridge")
        fresh._settlers = {True: None, False: None}
        fresh.set_state(_holding(state, oid, pose))
        assert fresh.drop().ok
        assert world.get_state()["bodies"][oid] == fresh.get_state()["bodies"][oid]
    assert world._settlers[True].drops == 4 and False not in world._settlers


@pytest.mark.slow
def test_drops_away_from_the_doors_land_as_they_would_beside_the_doors(world_factory, monkeypatch):
    # Such drops settle in a second client without the openable bodies; it must change no bit.
    split = world_factory("fridge-apple")
    whole = world_factory("fridge-apple")
    _beside_the_doors_everywhere(monkeypatch, whole)
    state = split.get_state()
    movable = sorted(k for k, o in split.objects.items() if o.pickupable)
    landed = {"split": [], "whole": []}
    for oid in movable:
        for pose in list(_poses(split))[::23]:
            for name, world in (("split", split), ("whole", whole)):
                world.set_state(_holding(state, oid, pose))
                outcome = world.drop()
                landed[name].append((outcome.ok, world.get_state()["bodies"][oid]))
    assert False not in whole._settlers
    assert split._settlers[False].drops > 300, "most drops are away from the doors"
    assert landed["split"] == landed["whole"]


def test_unknown_kitchen_is_a_typed_error():
    with pytest.raises(UnknownKitchenError, match="no-such-kitchen"):
        KitchenWorld("no-such-kitchen")


def test_malformed_spec_names_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\nname = "x"\n[room]\noutline = [[0, 0], [1, 0]]\n[robot]\nstart = [0.5, 0.5]\n'
                   '[[task]]\naction = "PickupObject"\nobject = "Apple"\n')
    with pytest.raises(SpecError, match=r"bad.toml: room.outline"):
        KitchenWorld(str(bad))


@pytest.mark.parametrize("damage", ["missing", "malformed"])
def test_missing_or_malformed_urdf_names_the_file(tmp_path, damage):
    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene("grab-apple"), scene)
    target = scene / "island.urdf"
    if damage == "missing":
        target.unlink()
    else:
        target.write_text("<robot><link")
    with pytest.raises(SceneError, match="island.urdf"):
        KitchenWorld(str(scene))


def _edited_scene(tmp_path, name: str, edit) -> str:
    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene(name), scene)
    manifest = json.loads((scene / "scene.json").read_text())
    edit(manifest["bodies"])
    (scene / "scene.json").write_text(json.dumps(manifest))
    return str(scene)


def test_malformed_body_entries_name_the_field(tmp_path):
    def no_kind(bodies):
        del bodies[0]["kind"]

    def typeless_fridge(bodies):
        next(b for b in bodies if b["id"] == "fridge")["type"] = None

    def pickupable_fridge(bodies):
        next(b for b in bodies if b["id"] == "fridge")["pickupable"] = True

    with pytest.raises(SceneError, match=r"scene.json: bodies\[0\]\.kind: missing"):
        KitchenWorld(_edited_scene(tmp_path / "a", "fridge-apple", no_kind))
    with pytest.raises(SceneError, match=r"bodies\[\d+\]\.type: an openable body needs an object type"):
        KitchenWorld(_edited_scene(tmp_path / "b", "fridge-apple", typeless_fridge))
    with pytest.raises(SceneError, match=r"bodies\[\d+\]: a body cannot be both openable and pickupable"):
        KitchenWorld(_edited_scene(tmp_path / "c", "fridge-apple", pickupable_fridge))

    def twin_apple(bodies):
        bodies.append({**next(b for b in bodies if b["id"] == "apple"), "position": [1.0, 1.0, 0.9]})

    with pytest.raises(SceneError, match=r"bodies\[\d+\]\.id: duplicate id 'apple'"):
        KitchenWorld(_edited_scene(tmp_path / "d", "fridge-apple", twin_apple))


@pytest.mark.parametrize(("field", "value", "message"), [
    ("robot", "x", r"robot: expected"),
    ("bodies", None, r"bodies: expected a list, got None"),
    ("outline", [], r"outline: expected at least three \[x, y\] points"),
    ("task", [{"action": "Jump", "object": "Apple"}], r"task\[0\]\.action: unknown action 'Jump'"),
    ("name", 3, r"name: expected a non-empty string"),
])
def test_a_damaged_manifest_names_the_file_and_field(tmp_path, capsys, field, value, message):
    from kitchen_sim.cli import main

    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene("grab-apple"), scene)
    manifest = json.loads((scene / "scene.json").read_text())
    manifest[field] = value
    (scene / "scene.json").write_text(json.dumps(manifest))
    with pytest.raises(SceneError, match=f"{scene / 'scene.json'}: {message}"):
        KitchenWorld(str(scene))
    assert main(["plan", str(scene)]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and "scene.json: " in errors[0]


def test_drops_still_settle_when_the_scene_files_are_gone(tmp_path):
    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene("grab-apple"), scene)
    gone = KitchenWorld(str(scene))
    here = KitchenWorld("grab-apple")
    shutil.rmtree(scene)
    state = gone.get_state()
    for pose in _poses(here):  # the first pose whose drop settles away from the doors
        here.set_state(_holding(state, "apple", pose))
        if here.drop().ok and here._settlers.get(False) is not None:
            break
    gone.set_state(_holding(state, "apple", pose))
    assert gone.drop().ok and gone.held is None
    assert gone.get_state()["bodies"]["apple"] == here.get_state()["bodies"]["apple"]
    assert gone._settlers == {False: None}, "settled in the world's own client"
    gone.close()
    here.close()


def test_drops_beside_the_doors_still_settle_when_the_scene_files_go_later(tmp_path, monkeypatch):
    # The client for drops beside the doors reloads the scene before every drop but its first.
    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene("open-fridge"), scene)
    world = KitchenWorld(str(scene))
    _beside_the_doors_everywhere(monkeypatch, world)
    state = world.get_state()
    poses = iter(_poses(world))
    landed = []
    for step in range(2):
        for pose in poses:
            world.set_state(_holding(state, "apple", pose))
            if world.drop().ok:
                landed.append(world.get_state()["bodies"]["apple"])
                break
        if step == 0:
            settler = world._settlers[True]
            assert settler.drops == 1
            shutil.rmtree(scene)
    assert len(landed) == 2 and world.held is None
    assert world._settlers[True] is None and settler.client < 0, "closed, and the world's own client settled"
    world.close()
    # That client had settled nothing before, so the drop lands as in a fresh world.
    fresh = KitchenWorld("open-fridge")
    fresh.set_state(_holding(state, "apple", pose))
    assert fresh.drop().ok and fresh.get_state()["bodies"]["apple"] == landed[1]
    fresh.close()


def test_lights_off_switch_is_out_of_sight_from_the_crowded_start(world_factory):
    world = world_factory("lights-off")
    assert "light-switch" not in [s.object_id for s in world.percept().visible]
    # The start lies in the crowded west half; the switch is over the open east half.
    free = world.reachable_cells()
    xs = [p[0] for p in world.manifest["outline"]]
    ys = [p[1] for p in world.manifest["outline"]]
    middle = (min(xs) + max(xs)) / 2
    inside = [(i, j) for i in range(1, round(max(xs) / 0.25)) for j in range(1, round(max(ys) / 0.25))]

    def blocked(west: bool) -> float:
        cells = [c for c in inside if (c[0] * 0.25 < middle) == west]
        return 1 - sum(c in free for c in cells) / len(cells)

    assert world.start_pose.i * 0.25 < middle < world.objects["light-switch"].center[0]
    assert blocked(west=True) > 0.3 > 0.05 > blocked(west=False)


def test_coffee_machine_is_ringed_by_cups(world_factory):
    world = world_factory("coffee-on")
    machine = world.objects["coffee-machine"].center
    cups = [o for o in world.objects.values() if o.type == "Cup" and np.linalg.norm(o.center[:2] - machine[:2]) < 0.6]
    assert len(cups) >= 4
    sides = {np.sign(round(c.center[0] - machine[0], 2)) for c in cups}
    assert {-1.0, 1.0} <= sides


def test_fridge_apple_starts_inside_the_closed_fridge(world_factory):
    world = world_factory("fridge-apple")
    lo, hi = pybullet.getAABB(world.objects["fridge"].uid, -1, physicsClientId=world.client)
    apple = world.objects["apple"].center
    assert all(lo[k] < apple[k] < hi[k] for k in range(3))
    assert not world.objects["fridge"].states["isOpen"]


def test_open_fridge_is_skinny(world_factory):
    world = world_factory("open-fridge")
    outline = np.array(world.manifest["outline"])
    width, length = sorted(outline.max(axis=0) - outline.min(axis=0))
    assert width <= 3.5 and length / width >= 3


def test_kitchens_are_furnished_and_use_the_seed_types_as_distractors():
    from kitchen_sim.core.vocabulary import OBJECT_TYPES

    seen = set()
    for name in KITCHEN_NAMES:
        manifest = json.loads((resolve_scene(name) / "scene.json").read_text())
        kinds = {b["kind"] for b in manifest["bodies"]}
        types = {b["type"] for b in manifest["bodies"] if b["type"]}
        assert {"counter", "cabinet", "sink", "faucet", "fridge", "light_switch"} <= kinds, name
        # The galley of open-fridge is too skinny for a table; every other kitchen has one.
        assert ("table" in kinds) == (name != "open-fridge"), name
        assert len(types) >= 13, (name, types)
        seen |= types
    assert seen == set(OBJECT_TYPES)


def test_invalidate_caches_reads_back_bodies_moved_through_pybullet(request, world_factory):
    world = cached(request, "grab-apple")
    fresh = world_factory("grab-apple")
    start = world.get_state()
    uid = world.objects["apple"].uid
    pybullet.resetBasePositionAndOrientation(uid, (1.0, 1.0, 1.0), (0.0, 0.0, 0.0, 1.0), physicsClientId=world.client)
    world.invalidate_caches()
    moved = world.get_state()
    assert moved["bodies"]["apple"]["position"] == [1.0, 1.0, 1.0]
    fresh.set_state(moved)
    poses = [Pose(i, j, h) for i, j in sorted(world.reachable_cells()) for h in range(4)][::5]
    assert [world.percept(p) for p in poses] == [fresh.percept(p) for p in poses]
    # The start was recorded before the move, and is still restorable.
    world.reset()
    assert world.get_state() == start
    position = pybullet.getBasePositionAndOrientation(uid, physicsClientId=world.client)[0]
    assert list(position) == pytest.approx(start["bodies"]["apple"]["position"])


# -- the caching layer ------------------------------------------------------------------------


def test_a_bounded_cache_evicts_the_oldest_entry_and_counts_look_ups():
    cache = BoundedCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1
    cache.put("c", 3)
    assert "a" not in cache and cache.get("a", "gone") == "gone"
    assert cache.get("b") == 2 and cache.get("c") == 3
    stats = cache.stats()
    assert (stats.size, stats.limit, stats.hits, stats.misses, stats.evictions) == (2, 2, 3, 1, 1)
    assert stats.hit_rate == 0.75
    off = BoundedCache(0)
    assert off.put("a", 1) == 1 and off.get("a") is None and len(off) == 0


def test_a_caching_world_counts_its_hits_and_misses_and_stays_within_its_bounds(request, world_factory):
    world = cached(request, "grab-apple")
    fresh = world_factory("grab-apple")
    poses = list(_poses(world))[:40]
    first = [world.percept(p) for p in poses]
    stats = world.caches.stats()["percepts"]
    assert (stats.hits, stats.misses, stats.size) == (0, len(poses), len(poses))
    assert [world.percept(p) for p in poses] == first
    assert world.caches.stats()["percepts"].hits == len(poses)
    for table in world.caches:
        world.caches[table].resize(5)
    assert [world.percept(p) for p in poses[::-1]] == [fresh.percept(p) for p in poses[::-1]]
    assert all(s.size <= 5 for s in world.caches.stats().values())
    assert world.caches.stats()["percepts"].evictions > 0


def test_invalidate_caches_makes_a_caching_world_ask_pybullet_again(request):
    world, walled = cached(request, "lights-off"), cached(request, "grab-apple")
    pose = Pose(21, 24, 2)  # cabinet-1 hides the sink (test_cabinet_hides_object_behind_it)
    assert "sink" not in [s.object_id for s in world.percept(pose).visible]
    assert walled.collides((0, 10))  # the west wall (test_wall_blocks_move)
    pybullet.resetBasePositionAndOrientation(world.objects["cabinet-1"].uid, (50, 50, 0), (0, 0, 0, 1),
                                             physicsClientId=world.client)
    pybullet.resetBasePositionAndOrientation(walled.room, (50, 50, 0), (0, 0, 0, 1), physicsClientId=walled.client)
    world.invalidate_caches()
    walled.invalidate_caches()
    assert world.caches.stats()["percepts"].size == walled.caches.stats()["collisions"].size == 0
    assert "sink" in [s.object_id for s in world.percept(pose).visible]
    assert not walled.collides((0, 10))
