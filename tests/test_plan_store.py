"""The plan cache: hits skip the search, anything that changes the MDP misses, bad files are recomputed."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

import kitchen_sim.planner.store as store
from kitchen_sim.core.actions import Actions
from kitchen_sim.core.mdp import Pose
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.search import Plan, PlanningError, plan
from kitchen_sim.scenes import resolve_scene


@pytest.fixture
def searches(monkeypatch, tmp_path):
    """A fresh plan cache under tmp_path, and the kitchens the planner is run on, in order."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    calls = []

    def counted(env, **kwargs):
        calls.append(env.world.name)
        return plan(env, **kwargs)

    monkeypatch.setattr(store, "plan", counted)
    return calls


def _cached_files():
    return sorted(store.cache_dir().glob("*.json"))


def test_a_second_call_is_answered_from_the_cache(searches):
    first = store.optimal_plan("coffee-on")
    assert searches == ["coffee-on"] and len(_cached_files()) == 1
    second = store.optimal_plan("coffee-on")
    assert second == first and searches == ["coffee-on"]
    assert store.stored_plan("coffee-on") == first
    # The same kitchen, task and MDP handed over as an env share the entry.
    env = KitchenEnv("coffee-on")
    assert store.optimal_plan(env) == first and searches == ["coffee-on"]
    env.close()


def test_the_stored_plan_is_the_planners_plan_with_its_poses(searches):
    stored = store.optimal_plan("fridge-apple")
    again = store.optimal_plan("fridge-apple")
    assert again.poses == stored.poses and len(again.poses) == again.length + 1
    assert again.actions == plan("fridge-apple").actions


def test_a_changed_task_or_fov_misses(searches):
    default = store.optimal_plan("coffee-on")
    # The spec's own task, spelled out, is the same MDP.
    env = KitchenEnv("coffee-on")
    spec_task = [(g.action.name, g.object_type) for g in env.task]
    env.close()
    assert store.optimal_plan("coffee-on", task=spec_task) == default and len(searches) == 1
    cup = store.optimal_plan("coffee-on", task=[("PickupObject", "Cup")])
    assert len(searches) == 2 and cup.actions[-1].name == "PickupObject"
    store.optimal_plan("coffee-on", fov=60.0)
    store.optimal_plan("coffee-on", reach_distance=1.2)
    assert len(searches) == 4 and len(_cached_files()) == 4
    store.optimal_plan("coffee-on", fov=60)  # the same number
    assert len(searches) == 4
    # Each is a hit from now on.
    assert store.optimal_plan("coffee-on", task=[("PickupObject", "Cup")]) == cup and len(searches) == 4


def test_an_env_parameter_outside_the_mdp_is_refused(searches):
    with pytest.raises(TypeError, match="obs_mode"):
        store.optimal_plan("coffee-on", obs_mode="goal")


def test_a_changed_scene_file_misses(searches, tmp_path):
    scene = tmp_path / "scene"
    shutil.copytree(resolve_scene("coffee-on"), scene)
    store.optimal_plan(scene)
    store.optimal_plan(scene)
    assert len(searches) == 1
    urdf = next(scene.glob("*.urdf"))
    urdf.write_text(urdf.read_text() + "\n")
    store.optimal_plan(scene)
    assert len(searches) == 2


@pytest.mark.parametrize("damage", [
    lambda text: text[: len(text) // 2],  # truncated
    lambda text: "",  # empty
    lambda text: "[1, 2",  # not JSON
    lambda text: json.dumps([]),  # JSON, not a plan
    lambda text: json.dumps({**json.loads(text), "actions": ["MoveBack"] * 3}),  # altered: the digest fails
    lambda text: json.dumps({**json.loads(text), "format": 99}),  # another format
    lambda text: b"\xff\xfe\x00",  # not even text
])
def test_a_corrupt_cache_file_is_recomputed(searches, damage):
    good = store.optimal_plan("coffee-on")
    [path] = _cached_files()
    damaged = damage(path.read_text())
    path.write_bytes(damaged if isinstance(damaged, bytes) else damaged.encode())
    assert store.stored_plan("coffee-on") is None
    assert store.optimal_plan("coffee-on") == good and len(searches) == 2
    # And stored whole again.
    assert store.optimal_plan("coffee-on") == good and len(searches) == 2


def test_a_plan_of_another_key_is_not_taken(searches):
    store.optimal_plan("coffee-on")
    [path] = _cached_files()
    other = store.cache_dir() / (store._key_of("coffee-on", None, {"fov": 60.0}) + ".json")
    shutil.copy(path, other)
    store.optimal_plan("coffee-on", fov=60.0)
    assert len(searches) == 2


def test_an_unwritable_cache_still_plans(monkeypatch, tmp_path, searches):
    # A file where the cache directory should be: no directory can be made there, even by root.
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    first = store.optimal_plan("coffee-on")
    assert store.optimal_plan("coffee-on") == first == plan("coffee-on")
    assert len(searches) == 2  # nothing could be kept, so both calls planned


def test_use_cache_false_plans_and_keeps_nothing(searches):
    store.optimal_plan("coffee-on", use_cache=False)
    assert searches == ["coffee-on"] and _cached_files() == []


def test_run_plans_keep_each_kitchen_in_the_run_and_reuse_it(searches, monkeypatch, tmp_path):
    run = tmp_path / "run"
    plans = store.run_plans(["coffee-on", "grab-apple"], run)
    assert [p.kitchen for p in plans] == ["coffee-on", "grab-apple"] and len(searches) == 2
    assert sorted(p.name for p in (run / "plans").iterdir()) == ["coffee-on.json", "grab-apple.json"]
    # With the user's cache gone, the run's own copies answer.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "other-cache"))
    assert store.run_plans(["coffee-on", "grab-apple"], run) == plans and len(searches) == 2


def test_a_kitchen_that_cannot_be_planned_leaves_no_run_behind(searches, tmp_path):
    from tests.test_validate import pen_kitchen

    spec = pen_kitchen(apple_in_pen=False).save(tmp_path / "pen.toml")
    run = tmp_path / "run"
    with pytest.raises(PlanningError, match="cannot be completed"):
        store.run_plans(["coffee-on", spec], run)
    assert not run.exists()


def test_the_cli_answers_from_the_cache(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    command = [sys.executable, "-m", "kitchen_sim", "plan", "coffee-on", "--json"]
    first = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    [path] = _cached_files()
    # Swap in another valid plan under the same key: a command that reads the cache prints it.
    stored = json.loads(path.read_text())
    other = plan(KitchenEnv("coffee-on", task=[("PickupObject", "Cup")]))
    assert store.write_plan(path, other, stored["key"])
    second = json.loads(subprocess.run(command, capture_output=True, text=True, check=True).stdout)
    assert first["length"] == 3 and second["actions"] == [a.name for a in other.actions] != first["actions"]


def test_training_keeps_its_plans_and_evaluation_judges_by_them(searches, tmp_path):
    pytest.importorskip("torch")
    from agent.config import TrainConfig
    from agent.evaluate import evaluate_run
    from agent.train import train

    run = tmp_path / "run"
    train(TrainConfig(kitchens=("grab-apple",), episodes=2, max_steps=10, checkpoint_interval=2, buffer_size=200),
          run)
    path = run / "plans" / "grab-apple.json"
    key = json.loads(path.read_text())["key"]
    assert store.read_plan(path, key) == store.optimal_plan("grab-apple")
    # Planned once: the run's closing evaluation and the call above found the plan kept.
    assert searches == ["grab-apple"]
    # A later evaluation takes the run's own plan: one swapped in under its key is what it reports.
    longer = Plan("grab-apple", (Actions.RotateLeft,) * 4 + (Actions.RotateRight,) * 4,
                  tuple(Pose(0, 0, 0) for _ in range(9)), 0)
    assert store.write_plan(path, longer, key)
    assert evaluate_run(run, episodes=False)["kitchens"][0]["optimal_actions"] == 8


def test_the_code_digest_covers_the_code_that_makes_the_mdp_and_not_its_presentation(monkeypatch):
    import kitchen_sim.planner.store as store

    hashed: list = []
    monkeypatch.setattr(store, "_hash_files", lambda digest, root, paths: hashed.extend(paths))
    store._code_digest.__wrapped__()
    names = {str(p.relative_to(store._PACKAGE)) for p in hashed if p.is_relative_to(store._PACKAGE)}
    # The world reads door swings and grid points from the compiler, so it counts as MDP code.
    assert {"authoring/compiler.py", "scenes.py", "sim/world.py", "env/kitchen_env.py", "planner/search.py",
            "core/mdp.py"} <= names
    assert not {n for n in names if n.startswith(("cli/", "media/", "episodes/", "generate/"))}
