"""KitchenEnv: the Gymnasium contract, the observation bits, the Figure-1 reward, sub-goals and caching."""

from __future__ import annotations

import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import kitchen_sim
from kitchen_sim.core.actions import Actions, to_action
from kitchen_sim.core.vocabulary import (
    IDX_TO_PROPERTY,
    IDX_TO_TYPE,
    OBJECT_TYPES,
    PROPERTIES,
    PROPERTY_TO_IDX,
    TYPE_TO_IDX,
    decode_type,
    encode_type,
)
from kitchen_sim.env.encoding import GOAL_SIZE, PAPER_SIZE, ROW, decode_visible, encode, index_table
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES, spec_path

IDS = [k.env_id for k in BUNDLED.values()]


def _follow(env: KitchenEnv, actions):
    out = []
    for a in actions:
        out.append(env.step(a))
    return out


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped)
    env.close()


def test_check_env_passes_for_a_spec_path():
    env = gymnasium.make("KitchenSim/Kitchen-v0", scene=str(spec_path("grab-apple")))
    check_env(env.unwrapped)
    assert env.spec.max_episode_steps == 100
    env.close()


def test_registered_ids_truncate_at_100_steps():
    env = gymnasium.make("KitchenSim/GrabApple-v0")
    env.reset(seed=0)
    truncated = False
    steps = 0
    while not truncated:
        _, _, terminated, truncated, _ = env.step(int(Actions.RotateLeft))
        assert not terminated
        steps += 1
    assert steps == kitchen_sim.MAX_EPISODE_STEPS
    env.close()


def test_actions_follow_the_seed_order_and_unknown_actions_raise():
    assert [a.name for a in Actions] == [
        "MoveAhead", "MoveBack", "MoveRight", "MoveLeft", "RotateRight", "RotateLeft", "PickupObject",
        "DropHandObject", "OpenObject", "CloseObject", "ToggleObjectOn", "ToggleObjectOff"]
    env = KitchenEnv("grab-apple")
    assert env.action_space == gymnasium.spaces.Discrete(12)
    env.reset(seed=0)
    for bad in (12, -1, 2.5, "Fly", None):
        with pytest.raises(ValueError, match="Unknown action"):
            env.step(bad)
    assert to_action(np.int64(3)) is Actions.MoveLeft and to_action("PickupObject") is Actions.PickupObject
    env.close()


def test_vocabulary_tables_round_trip():
    assert len(OBJECT_TYPES) == 18 and len(PROPERTIES) == 13
    assert all(decode_type(encode_type(t)) == t for t in OBJECT_TYPES)
    assert all(IDX_TO_TYPE[TYPE_TO_IDX[t]] == t for t in OBJECT_TYPES)
    assert all(IDX_TO_PROPERTY[PROPERTY_TO_IDX[p]] == p for p in PROPERTIES)
    assert PAPER_SIZE == 18 * 14 + 3 == 255
    assert GOAL_SIZE == 255 + 4 + 18 + 6 + 18
    assert len(index_table("paper")) == PAPER_SIZE and len(index_table("goal")) == GOAL_SIZE
    obs = encode("paper", [("Cup", True, {p: p == "isDirty" for p in PROPERTIES})], (1.0, 2.0, 1.2))
    assert decode_visible(obs) == {"Cup": {"reachable": True, "isDirty": True}}
    with pytest.raises(ValueError):
        encode_type("Spoon")


def test_observation_bits_at_a_known_pose(plans):
    env = KitchenEnv("grab-apple")
    env.reset(seed=0)
    actions = plans("grab-apple").actions
    _follow(env, actions[:-1])
    obs, _, _, _, info = env.step(Actions.RotateLeft)
    obs, _, _, _, info = env.step(Actions.RotateRight)
    i, j, heading = info["pose"]
    apple = TYPE_TO_IDX["Apple"] * ROW
    assert "apple" in info["reachable"]
    assert obs[apple] == 1.0  # reachable bit
    assert obs[apple + 1 + PROPERTY_TO_IDX["isInteractable"]] == 1.0
    assert obs[apple + 1 + PROPERTY_TO_IDX["isPickedUp"]] == 0.0
    assert obs[apple + 1 + PROPERTY_TO_IDX["isOpen"]] == 0.0
    np.testing.assert_array_equal(obs[252:255], np.array([i * 0.25, j * 0.25, 1.2], dtype=np.float32))
    visible_types = {env.world.objects[o].type for o in info["visible"]}
    for t, name in IDX_TO_TYPE.items():
        assert obs[t * ROW:(t + 1) * ROW].any() == (name in visible_types), name
    # After the pickup the apple is held: its picked-up bit is set.
    obs, reward, terminated, _, info = env.step(actions[-1])
    assert terminated and reward == 1.0 and info["success"]
    assert obs[apple + 1 + PROPERTY_TO_IDX["isPickedUp"]] == 1.0
    env.close()


def test_goal_mode_adds_heading_held_type_and_subgoal():
    env = KitchenEnv("fridge-apple", obs_mode="goal")
    obs, _ = env.reset(seed=0)
    assert obs.shape == (GOAL_SIZE,)
    heading = env.world.start_pose.heading
    assert obs[PAPER_SIZE + heading] == 1.0 and obs[PAPER_SIZE:PAPER_SIZE + 4].sum() == 1.0
    assert obs[PAPER_SIZE + 4:PAPER_SIZE + 22].sum() == 0.0  # hands empty
    sub_action = obs[PAPER_SIZE + 22:PAPER_SIZE + 28]
    sub_type = obs[PAPER_SIZE + 28:]
    assert sub_action.argmax() == 2 and sub_action.sum() == 1.0  # OpenObject is the 3rd interaction
    assert sub_type.argmax() == TYPE_TO_IDX["Fridge"] and sub_type.sum() == 1.0
    env.close()


def test_reward_cases_follow_figure_1(plans):
    env = KitchenEnv("fridge-apple")
    obs0, info0 = env.reset(seed=0)
    # A failed action: -1, and the state is unchanged.
    obs, reward, _, _, info = env.step(Actions.PickupObject)
    assert reward == -1.0 and info["failed"] and isinstance(info["fail_reason"], str) and info["fail_reason"]
    assert info0["fail_reason"] is None  # null when nothing failed, as episode files write it
    np.testing.assert_array_equal(obs, obs0)
    assert info["pose"] == info0["pose"]
    # Nothing of the goal's type visible: 0.
    obs, reward, _, _, info = env.step(Actions.RotateRight)
    obs, reward, _, _, info = env.step(Actions.RotateRight)
    assert not info["goal_visible"] and reward == 0.0
    env.reset(seed=0)
    seen_visible = seen_reachable = False
    for action in plans("fridge-apple").actions:
        _, reward, _, _, info = env.step(action)
        if info["subgoal_completed"]:
            assert reward == 1.0
        elif info["goal_reachable"]:
            seen_reachable = True
            assert reward == 0.5
        elif info["goal_visible"]:
            seen_visible = True
            goal_type = env.task[info["subgoal"]].object_type
            ids = set(env.world.object_ids(goal_type))
            distance = min(s.distance for s in env.world.percept().visible if s.object_id in ids)
            assert reward == pytest.approx(0.5 / distance) and 0 < reward < 0.5
        else:
            assert reward == 0.0
    assert seen_visible and seen_reachable
    env.close()


def _figure_1_goal_term(env: KitchenEnv) -> float:
    """Figure 1's goal term from the world's percept, worked out here: 0.5 reachable, 0.5 / d seen, else 0."""
    goal = env.current_subgoal
    if goal is None:
        return 0.0
    ids = set(env.world.object_ids(goal.object_type))
    percept = env.world.percept()
    if ids & set(percept.reachable):
        return 0.5
    distances = [s.distance for s in percept.visible if s.object_id in ids]
    return 0.5 / min(distances) if distances else 0.0


def test_the_potential_reward_is_figure_1_as_a_potential(plans):
    # r = task + gamma * phi(s') - phi(s), with phi = 0 once the task is done; gamma is not 1, so a
    # reward that dropped it would show.
    env = KitchenEnv("fridge-apple", reward="potential", gamma=0.9)
    env.reset(seed=0)
    actions = list(plans("fridge-apple").actions)
    # A failure at the start, and a detour of turns, among the plan's steps.
    script = [Actions.PickupObject, Actions.RotateLeft, Actions.RotateRight, *actions[:3], Actions.CloseObject,
              *actions[3:]]
    phis = [_figure_1_goal_term(env)]
    for action in script:
        _, reward, terminated, _, info = env.step(action)
        task = -1.0 if info["failed"] else 1.0 if info["subgoal_completed"] else 0.0
        phis.append(0.0 if terminated else _figure_1_goal_term(env))
        assert reward == pytest.approx(task + 0.9 * phis[-1] - phis[-2]), (action, info)
    assert terminated and info["success"]
    assert 0.5 in phis and any(0 < phi < 0.5 for phi in phis) and phis[0] == 0.0


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"task": [("MoveAhead", "Apple")]}, r"task\[0\]: MoveAhead is not an interaction action"),
    ({"task": [("PickupObject", "Apple"), ("RotateLeft", "Fridge")]}, r"task\[1\]: RotateLeft"),
    ({"reach_distance": 0.9}, "reach_distance must be at least 1.0 m"),
])
def test_configs_that_break_the_task_or_figure_1_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        KitchenEnv("grab-apple", obs_mode="goal", **kwargs)


def test_subgoal_advance_in_fridge_apple(plans):
    env = KitchenEnv("fridge-apple")
    env.reset(seed=0)
    events = []
    for action in plans("fridge-apple").actions:
        _, reward, terminated, _, info = env.step(action)
        if info["subgoal_completed"]:
            events.append((action, reward, terminated, info["subgoal"]))
    assert events == [(Actions.OpenObject, 1.0, False, 1), (Actions.PickupObject, 1.0, True, 2)]
    env.close()


def _rollout(env, seed, n=300):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [(obs.tobytes(), None, info)]
    for a in rng.integers(12, size=n):
        obs, reward, terminated, truncated, info = env.step(int(a))
        trace.append((obs.tobytes(), reward, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs.tobytes(), None, info))
    return trace


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_actions_give_identical_rollouts(env_id):
    a = gymnasium.make(env_id)
    b = gymnasium.make(env_id)
    assert _rollout(a, 7) == _rollout(b, 7)
    a.close()
    b.close()


def test_goal_target_rule_is_seeded():
    traces = []
    for _ in range(2):
        env = KitchenEnv("coffee-on", interaction_target="goal")
        traces.append(_rollout(env, 5, 200))
        env.close()
    assert traces[0] == traces[1]


def test_random_start_comes_from_the_seed():
    env = KitchenEnv("lights-off")
    starts = [env.reset(seed=s, options={"start": "random"})[1]["pose"] for s in (1, 1, 2)]
    assert starts[0] == starts[1] != starts[2]
    with pytest.raises(ValueError, match="start"):
        env.reset(options={"start": "anywhere"})
    env.close()


def test_subgoal_start_applies_the_earlier_subgoals(plans):
    env = KitchenEnv("fridge-apple", obs_mode="goal")
    fixed = env.reset(seed=3)
    assert env.subgoal == 0 and not env.world.objects["fridge"].states["isOpen"]
    obs, info = env.reset(seed=3, options={"subgoal": 1})
    assert env.subgoal == info["subgoal"] == 1 and env.world.objects["fridge"].states["isOpen"]
    assert info["pose"] == fixed[1]["pose"]  # the fixed start pose, with the door already open
    # The rest of the optimal plan (after OpenObject) completes the task from the state it reaches.
    plan = plans("fridge-apple")
    rest = plan.actions[plan.actions.index(Actions.OpenObject) + 1:]
    state = env.get_state()
    state["world"]["pose"] = list(plan.poses[plan.actions.index(Actions.OpenObject) + 1])
    env.set_state(state)
    assert [env.step(a)[2] for a in rest][-1]
    random = [env.reset(seed=s, options={"start": "random", "subgoal": 1})[1]["pose"] for s in (1, 1, 2)]
    assert random[0] == random[1] != random[2] and env.subgoal == 1
    # The default is untouched: sub-goal 0, the door closed, the same first observation as before.
    again = env.reset(seed=3)
    assert env.subgoal == 0 and not env.world.objects["fridge"].states["isOpen"]
    assert np.array_equal(again[0], fixed[0])
    for bad in (2, -1, True, "1"):
        with pytest.raises(ValueError, match="subgoal"):
            env.reset(options={"subgoal": bad})
    env.close()


@pytest.mark.parametrize("name", ["fridge-apple", "grab-apple"])
def test_state_round_trip_gives_the_same_observation(name):
    env = KitchenEnv(name, obs_mode="goal")
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for a in rng.integers(12, size=40):
        env.step(int(a))
    state = env.get_state()
    obs, *_ = env.step(Actions.RotateLeft)
    expected = [env.step(int(a))[:3] for a in (0, 2, 6, 8)]
    for a in rng.integers(12, size=40):
        env.step(int(a))
    env.set_state(state)
    obs2, *_ = env.step(Actions.RotateLeft)
    np.testing.assert_array_equal(obs, obs2)
    again = [env.step(int(a))[:3] for a in (0, 2, 6, 8)]
    for (o1, r1, t1), (o2, r2, t2) in zip(expected, again, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1) == (r2, t2)
    env.close()


def test_a_fresh_env_given_a_snapshot_carries_on_as_the_original():
    # Uncached, so both ask PyBullet afresh; the original's world has a history of drops, the
    # restored one's has none, and where dropped objects land must not depend on that.
    original, restored = KitchenEnv("coffee-on", cache=False), KitchenEnv("coffee-on", cache=False)
    original.reset(seed=0)
    restored.reset(seed=0)
    rng = np.random.default_rng(5)
    drops = 0
    for _ in range(6):
        for a in rng.integers(12, size=150):
            original.step(int(a))
        restored.set_state(original.get_state())
        for a in rng.integers(12, size=150):
            one, two = original.step(int(a)), restored.step(int(a))
            np.testing.assert_array_equal(one[0], two[0])
            assert one[1:] == two[1:]
            drops += a == Actions.DropHandObject and not one[4]["failed"]
    assert original.get_state() == restored.get_state()
    assert drops >= 10
    original.close()
    restored.close()


def test_set_state_restores_subgoal_progress(plans):
    env = KitchenEnv("fridge-apple")
    env.reset(seed=0)
    actions = plans("fridge-apple").actions
    k = actions.index(Actions.OpenObject)
    _follow(env, actions[:k + 1])
    state = env.get_state()
    assert state["subgoal"] == 1
    env.reset(seed=0)
    env.set_state(state)
    results = _follow(env, actions[k + 1:])
    assert results[-1][2] and results[-1][4]["success"]
    with pytest.raises(ValueError):
        env.set_state({"version": 99})


def test_cache_never_returns_a_stale_answer_after_a_door_opens(plans):
    cached = KitchenEnv("fridge-apple")
    fresh = KitchenEnv("fridge-apple", cache=False)
    for env in (cached, fresh):
        env.reset(seed=0)
    actions = plans("fridge-apple").actions
    k = actions.index(Actions.OpenObject)
    # Visit the pose after the open with the door closed first, so the cache holds that answer.
    probe = [actions[k + 1], Actions(actions[k + 1] ^ 1) if actions[k + 1] < 4 else Actions.RotateLeft]
    for env in (cached, fresh):
        _follow(env, actions[:k])
        closed_obs = env.step(probe[0])[0]
        env.step(probe[1])
    for env in (cached, fresh):
        env.step(Actions.OpenObject)
    obs_cached = cached.step(probe[0])[0]
    obs_fresh = fresh.step(probe[0])[0]
    np.testing.assert_array_equal(obs_cached, obs_fresh)
    assert not np.array_equal(obs_cached, closed_obs), "opening the door changed nothing the robot sees"
    # And the cached collision answers follow the door: the open door blocks cells the closed one did not.
    assert cached.world.reachable_cells() == fresh.world.reachable_cells()
    cached.close()
    fresh.close()


def test_cache_follows_a_moved_object(plans):
    # A task the script never completes, so the episode goes on after the pickup.
    task = [("OpenObject", "Fridge")]
    cached = KitchenEnv("grab-apple", task=task)
    fresh = KitchenEnv("grab-apple", task=task, cache=False)
    script = [Actions.RotateLeft, Actions.RotateRight, *plans("grab-apple").actions, Actions.RotateLeft,
              Actions.RotateLeft, Actions.DropHandObject, Actions.RotateRight, Actions.RotateRight,
              Actions.RotateLeft, Actions.RotateLeft, Actions.PickupObject]
    for env in (cached, fresh):
        env.reset(seed=0)
    out_c = [cached.step(a) for a in script]
    out_f = [fresh.step(a) for a in script]
    for c, f in zip(out_c, out_f, strict=True):
        np.testing.assert_array_equal(c[0], f[0])
        assert c[1:4] == f[1:4] and c[4] == f[4]
    assert out_c[-1][4]["target"] == "apple" and not out_c[-1][4]["failed"]
    cached.close()
    fresh.close()


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_envs_run_the_kitchens(vector):
    fns = [lambda name=name: gymnasium.make(BUNDLED[name].env_id) for name in KITCHEN_NAMES[:3]]
    venv = gymnasium.vector.SyncVectorEnv(fns) if vector == "sync" else gymnasium.vector.AsyncVectorEnv(fns)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, PAPER_SIZE)
    for _ in range(20):
        obs, reward, terminated, truncated, _ = venv.step(venv.action_space.sample())
    assert obs.shape == (3, PAPER_SIZE) and reward.shape == (3,)
    venv.close()


@pytest.mark.parametrize("name", [*KITCHEN_NAMES, "grab-apple, caches of 50 entries"])
def test_cached_env_matches_physics_on_every_step_of_a_long_random_run(name):
    """Every caching layer (transitions, percepts, geometry, restores) against PyBullet asked afresh."""
    name, _, small = name.partition(", ")
    cached, fresh = KitchenEnv(name), KitchenEnv(name, cache=False)
    if small:
        # Full caches evict all the time: answers recomputed after an eviction must be the same too.
        for table in cached.world.caches:
            cached.world.caches[table].resize(50)
    rng = np.random.default_rng(42)
    for env in (cached, fresh):
        env.reset(seed=0)
    steps = 0
    for a in rng.integers(12, size=1500):
        one, two = cached.step(int(a)), fresh.step(int(a))
        np.testing.assert_array_equal(one[0], two[0])
        assert one[1:] == two[1:], (steps, Actions(int(a)))
        steps += 1
        if one[2] or steps % 100 == 0:
            cached.reset()
            fresh.reset()
    if small:
        stats = cached.world.caches.stats()
        assert all(s.size <= 50 for s in stats.values())
        assert stats["transitions"].evictions > 0 and stats["percepts"].evictions > 0
    cached.close()
    fresh.close()


def test_making_and_stepping_an_env_leaves_the_mesh_libraries_unimported():
    # trimesh (with scipy and networkx) is for compiling scenes; importing it would cost every env
    # process most of a second, and triple the heap the garbage collector walks.
    code = ("import sys, gymnasium, kitchen_sim\n"
            "env = gymnasium.make('KitchenSim/FridgeApple-v0')\n"
            "env.reset(seed=0)\n"
            "for a in range(12):\n"
            "    env.step(a)\n"
            "print(sorted(m for m in ('trimesh', 'scipy', 'networkx') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]"
