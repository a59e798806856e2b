"""The registered Gymnasium ids: the paper's and the trainable setting, and the kitchen given by ``scene=``."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import kitchen_sim
from kitchen_sim import CUSTOM_NAME, SETTINGS, env_id
from kitchen_sim.core.actions import Actions
from kitchen_sim.core.errors import UnknownKitchenError
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.scenes import BUNDLED, KITCHEN_NAMES, spec_path

TRAIN_IDS = [env_id(name, "-Train") for name in KITCHEN_NAMES]
PAPER_IDS = [BUNDLED[name].env_id for name in KITCHEN_NAMES]
WALK = [Actions.RotateLeft, Actions.MoveAhead, Actions.MoveRight, Actions.PickupObject, Actions.MoveBack,
        Actions.ToggleObjectOn, Actions.RotateRight, Actions.MoveAhead, Actions.OpenObject, Actions.MoveLeft]
"""A fixed mix of moves and interactions (some of which fail) to compare two envs step by step."""


def _pose(env: gymnasium.Env, seed: int, options: dict | None = None) -> tuple[int, int, int]:
    _, info = env.reset(seed=seed, options=options)
    return info["pose"]


def test_every_kitchen_is_registered_in_every_setting_and_nothing_else():
    registered = {i for i in gymnasium.registry if i.startswith("KitchenSim/")}
    expected = {env_id(name, setting) for name in (*KITCHEN_NAMES, CUSTOM_NAME) for setting in SETTINGS}
    assert registered == expected
    assert len(expected) == 2 * (len(KITCHEN_NAMES) + 1)
    assert env_id("grab-apple", "-Train") == "KitchenSim/GrabApple-Train-v0"
    assert env_id(CUSTOM_NAME, "-Train") == "KitchenSim/Kitchen-Train-v0"


def test_env_id_refuses_an_unknown_setting_or_kitchen():
    with pytest.raises(KeyError, match="unknown setting"):
        env_id("grab-apple", "-Fast")
    with pytest.raises(KeyError):
        env_id("moon-base")


@pytest.mark.parametrize("train_id", TRAIN_IDS)
def test_trainable_ids_use_the_potential_reward_and_random_starts(train_id):
    env = gymnasium.make(train_id)
    try:
        inner = env.unwrapped
        assert (inner.reward_mode, inner.start, inner.obs_mode) == ("potential", "random", "goal")
        assert env.spec.max_episode_steps == kitchen_sim.MAX_EPISODE_STEPS
        first, again, other = _pose(env, 1), _pose(env, 1), _pose(env, 2)
        assert first == again
        assert first != other
        # Resets without options, as SB3 calls them, leave the spec's start pose.
        assert {_pose(env, seed) for seed in range(5)} - {tuple(inner.world.start_pose)}
    finally:
        env.close()


@pytest.mark.parametrize("name", ["grab-apple", "fridge-apple"])
def test_a_trainable_id_is_the_env_with_its_settings_kwargs(name):
    """The id behaves step by step as `KitchenEnv` given `SETTINGS["-Train"]`, the start as the reset option."""
    made = gymnasium.make(env_id(name, "-Train"))
    by_hand = KitchenEnv(name, **SETTINGS["-Train"])
    reference = KitchenEnv(name, reward="potential", obs_mode="goal")
    try:
        for seed in (3, 4):
            a, _ = made.reset(seed=seed)
            b, _ = by_hand.reset(seed=seed)
            c, _ = reference.reset(seed=seed, options={"start": "random"})
            np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(a, c)
            for action in WALK:
                steps = [env.step(action) for env in (made, by_hand, reference)]
                for obs, reward, terminated, _, info in steps[1:]:
                    np.testing.assert_array_equal(obs, steps[0][0])
                    assert (reward, terminated, info["pose"]) == (steps[0][1], steps[0][2], steps[0][4]["pose"])
                if steps[0][2]:
                    break
    finally:
        for env in (made, by_hand, reference):
            env.close()


def test_a_reset_option_overrides_the_constructor_start():
    env = gymnasium.make("KitchenSim/GrabApple-Train-v0")
    try:
        start = tuple(env.unwrapped.world.start_pose)
        assert {_pose(env, seed, {"start": "fixed"}) for seed in range(4)} == {start}
    finally:
        env.close()
    fixed = KitchenEnv("grab-apple")
    try:
        assert len({_pose(fixed, seed, {"start": "random"}) for seed in range(4)}) > 1
    finally:
        fixed.close()


def test_an_unknown_start_is_refused():
    with pytest.raises(ValueError, match="Unknown start: 'sideways'"):
        KitchenEnv("grab-apple", start="sideways")


@pytest.mark.parametrize("name", ["grab-apple", "coffee-on"])
def test_gymnasium_check_env_passes_for_a_trainable_id(name):
    env = gymnasium.make(env_id(name, "-Train"))
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


@pytest.mark.parametrize("paper_id", PAPER_IDS)
def test_paper_ids_keep_their_defaults(paper_id):
    env = gymnasium.make(paper_id)
    try:
        inner = env.unwrapped
        assert env.spec.kwargs == {"scene": inner.world.name}
        assert (inner.reward_mode, inner.start, inner.obs_mode, inner.interaction_target) == (
            "paper", "fixed", "paper", "nearest")
        assert inner.gamma == 0.99
        start = tuple(inner.world.start_pose)
        assert _pose(env, 1) == _pose(env, 2) == start
    finally:
        env.close()


@pytest.mark.parametrize("custom_id", ["KitchenSim/Kitchen-v0", "KitchenSim/Kitchen-Train-v0"])
def test_a_kitchen_without_scene_is_refused(custom_id):
    with pytest.raises(UnknownKitchenError) as caught:
        gymnasium.make(custom_id)
    message = str(caught.value)
    assert "scene=" in message
    assert "KitchenSim/Kitchen-v0" in message
    assert "\n" not in message


def test_a_kitchen_given_by_scene_is_made():
    env = gymnasium.make("KitchenSim/Kitchen-v0", scene=str(spec_path("coffee-on")))
    try:
        inner = env.unwrapped
        assert isinstance(inner, KitchenEnv)
        assert inner.world.name == "coffee-on"
        assert (inner.reward_mode, inner.start) == ("paper", "fixed")
        assert env.spec.max_episode_steps == kitchen_sim.MAX_EPISODE_STEPS
    finally:
        env.close()
    env = gymnasium.make("KitchenSim/Kitchen-Train-v0", scene="coffee-on")
    try:
        inner = env.unwrapped
        assert (inner.world.name, inner.reward_mode, inner.start, inner.obs_mode) == (
            "coffee-on", "potential", "random", "goal")
    finally:
        env.close()
