"""The egocentric observation: bits pinned by hand, rotation, translation invariance, and its caches."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from kitchen_sim.authoring.builder import Kitchen
from kitchen_sim.core.actions import Actions
from kitchen_sim.core.mdp import OBS_MODES
from kitchen_sim.core.vocabulary import TYPE_TO_IDX
from kitchen_sim.env.encoding import (
    EGO_GOAL_OFFSET,
    EGO_LAST_ACTION_OFFSET,
    EGO_LAST_GOAL_OFFSET,
    EGO_MARKOV_SIZE,
    EGO_PATCH_OFFSET,
    EGO_SEEN_OFFSET,
    EGO_SIZE,
    EGO_TYPE_ROW,
    EGO_VISITED_OFFSET,
    EGO_VISITS_OFFSET,
    MEMORY_SIDE,
    index_table,
    obs_size,
    patch_offsets,
    robot_frame,
    world_offset,
)
from kitchen_sim.env.kitchen_env import KitchenEnv


def _kitchen(path: Path, ox: float = 0.0, oy: float = 0.0, heading: int = 0,
             apple: tuple[float, float] = (0.75, 0.25)) -> Path:
    """A 4 x 3 m room, the robot at (2, 1.5) facing ``heading`` degrees, an apple on the floor at an offset
    from it, a fridge and a counter; the whole layout shifted by (ox, oy)."""
    kitchen = (Kitchen("ego", "Pick up the apple.").room([(ox, oy), (ox + 4, oy), (ox + 4, oy + 3), (ox, oy + 3)])
               .robot((ox + 2.0, oy + 1.5), heading).task("PickupObject", "Apple")
               .fridge((ox + 0.45, oy + 2.6), facing="south")
               .counter((ox + 3.0, oy + 2.7), facing="south")
               .object("Cup", on="counter-1")
               .object("Apple", position=(ox + 2.0 + apple[0], oy + 1.5 + apple[1], 0.0)))
    return kitchen.save(path)


def _row(obs: np.ndarray, otype: str) -> np.ndarray:
    base = TYPE_TO_IDX[otype] * EGO_TYPE_ROW
    return obs[base:base + 4]


def test_mode_is_defined_once_and_every_index_is_named() -> None:
    assert "egocentric" in OBS_MODES
    table = index_table("egocentric")
    assert [i for i, _ in table] == list(range(obs_size("egocentric"))) == list(range(EGO_SIZE))
    assert len({meaning for _, meaning in table}) == EGO_SIZE
    # No absolute coordinate or heading is among them.
    assert not [m for _, m in table if "(m)" in m or "heading" in m]


def test_robot_frame_turns_with_the_heading() -> None:
    # A world offset of 3 cells along +x and 1 along +y, seen from each heading.
    assert [robot_frame(3, 1, h) for h in range(4)] == [(3, 1), (1, -3), (-3, -1), (-1, 3)]
    for h in range(4):
        for ahead, left in [(2, 0), (0, 1), (-1, 2)]:
            assert robot_frame(*world_offset(ahead, left, h), h) == (ahead, left)


def test_an_object_ahead_left_shows_at_its_offset_and_turns_with_the_robot(tmp_path: Path) -> None:
    env = KitchenEnv(str(_kitchen(tmp_path / "a.toml")), obs_mode="egocentric")
    try:
        obs, _ = env.reset(seed=0)
        assert env.world.pose == (8, 6, 0)
        # The apple stands 0.75 m along +x and 0.25 m along +y: 3 cells ahead, 1 to the left.
        np.testing.assert_array_equal(_row(obs, "Apple"), [1, 1, 3, 1])
        np.testing.assert_array_equal(obs[EGO_GOAL_OFFSET:EGO_MARKOV_SIZE], [1, 1, 3, 1, 1])
        np.testing.assert_array_equal(obs[EGO_LAST_GOAL_OFFSET:EGO_LAST_ACTION_OFFSET], [1, 3, 1])
        assert env.observation_space.contains(obs)
        # Turned left (now facing +y), the apple is out of view; the memory has it 1 ahead, 3 to the right.
        obs, *_ = env.step(Actions.RotateLeft)
        np.testing.assert_array_equal(_row(obs, "Apple"), [0, 0, 0, 0])
        np.testing.assert_array_equal(obs[EGO_GOAL_OFFSET:EGO_MARKOV_SIZE], [0, 0, 0, 0, 0])
        np.testing.assert_array_equal(obs[EGO_LAST_GOAL_OFFSET:EGO_LAST_ACTION_OFFSET], [1, 1, -3])
        # Turned back, the same observation as at the start, but for the last action and the visits.
        again, *_ = env.step(Actions.RotateRight)
        first, _ = env.reset(seed=0)
        np.testing.assert_array_equal(again[:EGO_LAST_ACTION_OFFSET], first[:EGO_LAST_ACTION_OFFSET])
    finally:
        env.close()
    # The same scene turned by 90 degrees (robot facing +y, the apple 3 ahead and 1 left of it) looks the same.
    turned = KitchenEnv(str(_kitchen(tmp_path / "b.toml", heading=90, apple=(-0.25, 0.75))), obs_mode="egocentric")
    try:
        obs, _ = turned.reset(seed=0)
        np.testing.assert_array_equal(_row(obs, "Apple"), [1, 1, 3, 1])
    finally:
        turned.close()


def test_patch_and_visited_memory(tmp_path: Path) -> None:
    env = KitchenEnv(str(_kitchen(tmp_path / "a.toml")), obs_mode="egocentric")
    try:
        obs, _ = env.reset(seed=0)
        world, pose = env.world, env.world.pose
        expected = [world.collides((pose.i + di, pose.j + dj)) for di, dj in
                    (world_offset(a, b, pose.heading) for a, b in patch_offsets())]
        np.testing.assert_array_equal(obs[EGO_PATCH_OFFSET:EGO_PATCH_OFFSET + 25], expected)
        centre = MEMORY_SIDE // 2 * (MEMORY_SIDE + 1)
        visited = obs[EGO_VISITED_OFFSET:EGO_SEEN_OFFSET]
        assert visited.sum() == 1 and visited[centre] == 1
        # Two cells back is still the centre block (cells -1..1); one more leaves it ahead of the robot.
        for _ in range(2):
            obs, _, _, _, info = env.step(Actions.MoveBack)
            assert not info["failed"]
        visited = obs[EGO_VISITED_OFFSET:EGO_SEEN_OFFSET]
        assert visited.sum() == 2 and visited[centre] == 1 and visited[centre - MEMORY_SIDE] == 1
        env.reset(seed=0)
        obs, _ = env.reset(seed=0)
        assert obs[EGO_VISITED_OFFSET:EGO_SEEN_OFFSET].sum() == 1  # reset forgets the episode
    finally:
        env.close()


def test_last_action_failure_and_visits_memory(tmp_path: Path) -> None:
    for cache in (True, False):
        env = KitchenEnv(str(_kitchen(tmp_path / "a.toml")), obs_mode="egocentric", cache=cache)
        try:
            def memory(obs: np.ndarray) -> tuple[list[int], float, float]:
                last = obs[EGO_LAST_ACTION_OFFSET:EGO_VISITS_OFFSET]
                return [int(a) for a in np.flatnonzero(last[:-1])], float(last[-1]), float(obs[EGO_VISITS_OFFSET])

            obs, _ = env.reset(seed=0)
            assert memory(obs) == ([], 0.0, 0.25)
            # Back and forth between two cells: each return counts, up to four visits.
            seen = []
            for action in [Actions.MoveBack, Actions.MoveAhead] * 4:
                obs, _, _, _, info = env.step(action)
                assert not info["failed"]
                seen.append(memory(obs))
            assert seen[:4] == [([Actions.MoveBack], 0.0, 0.25), ([Actions.MoveAhead], 0.0, 0.5),
                                ([Actions.MoveBack], 0.0, 0.5), ([Actions.MoveAhead], 0.0, 0.75)]
            assert seen[-1] == ([Actions.MoveAhead], 0.0, 1.0)
            # Nothing is in reach to drop: the failure shows, and the cell counts again.
            obs, _, _, _, info = env.step(Actions.DropHandObject)
            assert info["failed"]
            assert memory(obs) == ([Actions.DropHandObject], 1.0, 1.0)
            obs, _ = env.reset(seed=0)
            assert memory(obs) == ([], 0.0, 0.25)
        finally:
            env.close()


# The second case puts the apple's centre on a half cell and shifts by an odd number of cells, where
# rounding halves to even would bin the remembered apple a cell off.
@pytest.mark.parametrize(("apple", "shift"), [((0.75, 0.25), (1.25, -2.5)), ((0.375, 0.125), (0.25, 0.0))])
def test_a_translated_kitchen_gives_equal_observations(tmp_path: Path, apple: tuple[float, float],
                                                         shift: tuple[float, float]) -> None:
    envs = [KitchenEnv(str(_kitchen(tmp_path / f"{k}.toml", ox, oy, apple=apple)), obs_mode="egocentric")
            for k, (ox, oy) in enumerate([(0.0, 0.0), shift])]
    try:
        rng = np.random.default_rng(3)
        first = [env.reset(seed=0)[0] for env in envs]
        np.testing.assert_array_equal(*first)
        poses = [env.world.pose for env in envs]
        assert poses[0] != poses[1]
        for _ in range(150):
            action = int(rng.integers(12))
            steps = [env.step(action) for env in envs]
            np.testing.assert_array_equal(steps[0][0], steps[1][0])
            assert steps[0][1:4] == steps[1][1:4]
            if steps[0][2]:
                first = [env.reset(seed=0)[0] for env in envs]
                np.testing.assert_array_equal(*first)
    finally:
        for env in envs:
            env.close()


@pytest.mark.parametrize("scene", ["fridge-apple"])
def test_cached_equals_uncached_in_egocentric_mode(scene: str) -> None:
    """The memory part is the episode's: the caches must never replay it from another episode."""
    cached = KitchenEnv(scene, obs_mode="egocentric", start="random")
    uncached = KitchenEnv(scene, obs_mode="egocentric", start="random", cache=False)
    try:
        rng = np.random.default_rng(0)
        replays = 0
        for episode in range(12):
            a, _ = cached.reset(seed=episode % 3)
            b, _ = uncached.reset(seed=episode % 3)
            np.testing.assert_array_equal(a, b)
            for _ in range(100):
                action = int(rng.integers(12))
                hits = cached.world.caches["transitions"].stats().hits
                sa, sb = cached.step(action), uncached.step(action)
                replays += cached.world.caches["transitions"].stats().hits - hits
                np.testing.assert_array_equal(sa[0], sb[0])
                assert sa[1:4] == sb[1:4]
                assert sa[4] == sb[4]
                if sa[2]:
                    break
        assert replays > 200  # the comparison covered replayed transitions, not only fresh ones
    finally:
        cached.close()
        uncached.close()
