"""Episode files: golden replays, divergence detection, bad files, videos and the evaluate hook."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kitchen_sim.core.errors import EpisodeError
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.format import (
    COMPARED_FIELDS,
    ENV_KEYS,
    FORMAT_VERSION,
    dumps,
    header_config,
    load_episode,
    parse_episode,
    write_episode,
)
from kitchen_sim.episodes.pictures import optimal_poses
from kitchen_sim.episodes.record import record_episode
from kitchen_sim.episodes.replay import replay, replay_file
from kitchen_sim.episodes.run import planned, planner_policy, random_policy, run_episode
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import KITCHEN_NAMES

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
REGENERATE = "python tests/golden/regenerate.py"


def golden(name: str) -> dict:
    path = GOLDEN / f"{name}.json"
    assert path.is_file(), f"{path} is missing: run {REGENERATE} {name}"
    return load_episode(path)


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "kitchen_sim", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=120)


def error_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("kitchen-sim: error:")]


@pytest.mark.parametrize("name", KITCHEN_NAMES)
def test_golden_planner_episode_replays_identically(name: str) -> None:
    episode = golden(name)
    assert episode["source"]["kind"] == "planner"
    assert episode["summary"]["success"]
    assert episode["summary"]["actions"] == episode["source"]["optimal_actions"]
    try:
        result = replay(episode, where=str(GOLDEN / f"{name}.json"))
    except EpisodeError as exc:
        pytest.fail(f"{exc}\nif the kitchen was rebuilt on purpose, run {REGENERATE} {name} and review the diff")
    assert result == {"steps": episode["summary"]["actions"], "identical": True, "first_divergence": None,
                      "differing_steps": 0, "scene_changed": False}


def _first_move(episode: dict) -> int:
    return next(k for k, s in enumerate(episode["steps"]) if s["action"] in ("MoveAhead", "MoveBack"))


def test_changing_one_action_diverges_at_that_step() -> None:
    episode = golden("fridge-apple")
    k = _first_move(episode)
    edited = copy.deepcopy(episode)
    # A turn instead of a move changes the pose after that step, whatever the scene looks like.
    edited["steps"][k]["action"] = "RotateLeft"
    result = replay(edited)
    assert result["identical"] is False
    div = result["first_divergence"]
    assert div["step"] == k + 1
    assert div["field"] in COMPARED_FIELDS
    assert div["recorded"] == episode["steps"][k][div["field"]]
    assert div["recorded"] != div["replayed"]


def test_an_edited_recorded_field_is_reported_with_both_values() -> None:
    episode = golden("lights-off")
    edited = copy.deepcopy(episode)
    edited["steps"][4]["reward"] = 0.25
    result = replay(edited)
    assert result["first_divergence"] == {"step": 5, "field": "reward", "recorded": 0.25,
                                          "replayed": episode["steps"][4]["reward"]}
    assert result["differing_steps"] == 1


def test_changed_scene_is_refused_unless_forced(tmp_path: Path) -> None:
    path = tmp_path / "stale.json"
    episode = golden("grab-apple")
    episode["scene_sha256"] = "0" * 64
    write_episode(episode, path)
    with pytest.raises(EpisodeError, match="changed since recording.*--force"):
        replay_file(path)
    result = replay_file(path, force=True)
    assert result["scene_changed"] is True and result["identical"] is True


def test_random_episode_with_failures_replays_identically() -> None:
    policy = random_policy(3)
    env = KitchenEnv("fridge-apple")
    episode = run_episode(env, policy, source={"kind": "random", "seed": 3}, seed=3, max_steps=40)
    env.close()
    assert episode["summary"]["fails"] > 0
    assert episode["summary"]["actions"] == len(episode["steps"]) == 40
    assert episode["steps"][-1]["truncated"]
    round_trip = parse_episode(dumps(episode))
    assert round_trip == episode
    assert replay(round_trip)["identical"] is True


def _text(name: str) -> str:
    return (GOLDEN / f"{name}.json").read_text()


def _future(text: str) -> str:
    doc = json.loads(text)
    doc["version"] = FORMAT_VERSION + 1
    return json.dumps(doc)


def _edit_step(text: str, **fields: object) -> str:
    doc = json.loads(text)
    doc["steps"][0].update(fields)
    return json.dumps(doc)


def _unknown_kitchen(text: str) -> str:
    doc = json.loads(text)
    doc["kitchen"] = doc["env"]["scene"] = "moon-base"
    return json.dumps(doc)


BAD_FILES = {
    "truncated": (lambda t: t[: len(t) - 150], "truncated"),
    "corrupt": (lambda t: t.replace('"steps": [', '"steps": [}', 1), "corrupt JSON at line"),
    "future-version": (_future, f"format version {FORMAT_VERSION + 1} is newer"),
    "unknown-kitchen": (_unknown_kitchen, "unknown kitchen 'moon-base'"),
    "wrong-type": (lambda t: _edit_step(t, action="Jump"), "steps[0].action"),
    "not-an-episode": (lambda t: '{"hello": 1}', "not a kitchen_sim episode file"),
}


@pytest.mark.parametrize("kind", ["wrong-type", "not-an-episode"])
def test_malformed_files_are_refused_in_process(kind: str) -> None:
    damage, message = BAD_FILES[kind]
    with pytest.raises(EpisodeError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_episode(damage(_text("grab-apple")), "bad.json")


@pytest.mark.parametrize("kind", ["truncated", "corrupt", "future-version", "unknown-kitchen"])
def test_bad_episode_file_gives_one_clear_line_and_exit_2(kind: str, tmp_path: Path) -> None:
    damage, message = BAD_FILES[kind]
    path = tmp_path / f"{kind}.json"
    path.write_text(damage(_text("open-fridge")))
    proc = cli("replay", str(path), "--json")
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    lines = error_lines(proc.stderr)
    assert len(lines) == 1 and str(path) in lines[0] and message in lines[0], proc.stderr
    assert proc.stderr.strip().splitlines() == lines, "a bad file must be refused with exactly one line"


def test_record_and_replay_cli_round_trip_and_refuse_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "ep.json"
    proc = cli("record", "--planner", "--kitchen", "grab-apple", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["summary"]["success"] and doc["source"]["kind"] == "planner"
    before = out.read_bytes()
    proc = cli("record", "--random", "--kitchen", "grab-apple", "--out", str(out))
    assert proc.returncode == 2 and "exists" in error_lines(proc.stderr)[0] and "--overwrite" in proc.stderr
    assert out.read_bytes() == before
    proc = cli("replay", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["identical"] is True
    edited = json.loads(before)
    edited["steps"][0]["action"] = "RotateRight"
    out.write_text(json.dumps(edited))
    proc = cli("replay", str(out), "--json")
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["first_divergence"]["step"] == 1


def test_record_episode_writes_episode_video_and_map(tmp_path: Path) -> None:
    actions = plan("lights-off").actions
    out = tmp_path / "episodes"
    result = record_episode("lights-off", planner_policy(actions), out / "lo.json", video=out / "lo.gif",
                            map_png=out / "lo.png", source={"kind": "planner", "optimal_actions": len(actions)})
    assert (result["episode"], result["video"], result["map"]) == tuple(str(out / f"lo.{x}") for x in
                                                                       ("json", "gif", "png"))
    assert result["summary"]["success"] and result["summary"]["actions"] == len(actions)
    episode = load_episode(result["episode"])
    frames = iio.imread(result["video"], index=None)[..., :3]
    assert len(frames) == result["frames"] == len(actions) + 1
    assert frames.shape[1:] == (270, 560, 3)
    assert float(frames.std()) > 20.0, "the video looks blank"
    camera = frames[:, :240, :320].astype(np.int16)
    poses = [episode["start_state"]["pose"]] + [s["pose"] for s in episode["steps"]]
    moved = [t for t in range(1, len(poses)) if poses[t] != poses[t - 1]]
    assert moved
    for t in moved:
        assert np.abs(camera[t] - camera[t - 1]).mean() > 1.0, f"camera frame {t} equals frame {t - 1}"
    png = Path(result["map"]).read_bytes()
    assert png.startswith(b"\x89PNG")
    with pytest.raises(FileExistsError):
        record_episode("lights-off", planner_policy(actions), out / "other.json", map_png=out / "lo.png",
                       source={"kind": "planner"})
    # Refused before the episode ran: nothing was written.
    assert not (out / "other.json").exists()


def test_mp4_without_the_video_extra_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import kitchen_sim.media.render as render

    monkeypatch.setattr(render.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ValueError, match=r"kitchen-sim\[video\]"):
        render.write_video(tmp_path / "a.mp4", [np.zeros((4, 4, 3), np.uint8)])
    assert not (tmp_path / "a.mp4").exists()


def test_policy_replay_reruns_the_source_and_compares_its_actions() -> None:
    env = KitchenEnv("coffee-on")
    episode = run_episode(env, random_policy(5), source={"kind": "random", "seed": 5}, seed=5, max_steps=25)
    env.close()
    assert replay(episode, policy=True)["identical"] is True
    edited = copy.deepcopy(episode)
    edited["steps"][7]["action"] = "DropHandObject" if episode["steps"][7]["action"] != "DropHandObject" else "MoveBack"
    # Replaying the recorded actions trusts them; re-running the policy notices it would act otherwise.
    assert replay(edited, policy=True)["first_divergence"]["step"] == 8
    assert replay(edited, policy=True)["first_divergence"]["field"] == "action"
    planned = golden("grab-apple")
    assert replay(planned, policy=True)["identical"] is True


_GOLDEN_TEXT = (GOLDEN / "grab-apple.json").read_text()


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cut=st.integers(min_value=0, max_value=len(_GOLDEN_TEXT)), flip=st.integers(min_value=0, max_value=255),
       at=st.integers(min_value=0, max_value=max(0, len(_GOLDEN_TEXT) - 1)))
def test_damaged_bytes_never_escape_as_anything_but_episode_error(cut: int, flip: int, at: int) -> None:
    # Through the file, so bytes that are not UTF-8 (half of the flips) are checked too.
    damaged = bytearray(_GOLDEN_TEXT[:cut].encode())
    if damaged:
        damaged[min(at, len(damaged) - 1)] = flip
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "damaged.json"
        path.write_bytes(bytes(damaged))
        try:
            episode = load_episode(path)
        except EpisodeError as exc:
            assert str(exc).startswith(f"{path}: ") and "\n" not in str(exc)
        else:
            assert isinstance(episode, dict) and isinstance(episode["steps"], list)


_SCALAR = st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5)
_JSON = st.recursive(_SCALAR, lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=6)


@settings(max_examples=150, deadline=None)
@given(path=st.lists(st.integers(min_value=0, max_value=30), min_size=1, max_size=3), value=_JSON)
def test_a_field_replaced_by_any_json_value_is_accepted_or_refused_cleanly(path: list[int], value: object) -> None:
    doc = json.loads(_GOLDEN_TEXT)
    node = doc
    for k in path[:-1]:
        if isinstance(node, dict) and node:
            node = node[sorted(node)[k % len(node)]]
        elif isinstance(node, list) and node:
            node = node[k % len(node)]
    if isinstance(node, dict) and node:
        node[sorted(node)[path[-1] % len(node)]] = value
    elif isinstance(node, list) and node:
        node[path[-1] % len(node)] = value
    try:
        parse_episode(json.dumps(doc), "edited.json")
    except EpisodeError as exc:
        assert str(exc).startswith("edited.json: ")


def test_gif_holds_its_last_frame(tmp_path: Path) -> None:
    from PIL import Image, ImageSequence

    from kitchen_sim.media.render import write_video

    frames = [np.full((270, 560, 3), 40 * k, np.uint8) for k in range(5)]
    path = write_video(tmp_path / "a.gif", frames, fps=4.0)
    with Image.open(path) as gif:
        durations = [frame.info["duration"] for frame in ImageSequence.Iterator(gif)]
    # The default hold is 2 s.
    assert durations == [250, 250, 250, 250, 2000]
    shorter = write_video(tmp_path / "b.gif", frames, fps=4.0, hold=0.1)
    with Image.open(shorter) as gif:
        # A hold shorter than a frame never shortens the last frame.
        assert [frame.info["duration"] for frame in ImageSequence.Iterator(gif)] == [250] * 5


def test_mp4_has_one_frame_per_state_and_holds_the_last_by_repeating_it(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as imageio

    from kitchen_sim.media.render import write_video

    frames = [np.full((270, 560, 3), 40 * k, np.uint8) for k in range(5)]
    path = write_video(tmp_path / "a.mp4", frames, fps=4.0, hold=2.0)
    with imageio.get_reader(path) as reader:
        levels = [float(frame.mean()) for frame in reader]
    # 2 s at 4 fps is 8 showings of the last frame: the 5 states, then 7 repeats.
    assert len(levels) == 5 + 7
    assert np.allclose(levels, [0, 40, 80, 120] + [160] * 8, atol=3)


def test_recording_is_byte_for_byte_reproducible() -> None:
    texts = []
    for _ in range(2):
        env = KitchenEnv("open-fridge")
        texts.append(dumps(run_episode(env, random_policy(11), source={"kind": "random", "seed": 11}, seed=11,
                                       max_steps=30)))
        env.close()
    assert texts[0] == texts[1]


def test_an_episode_with_a_task_override_replays_identically(tmp_path):
    # The header always stored the task, but the env config and the replay env dropped it, and the
    # replay diverged at step 2: the bowl is not the apple.
    env = KitchenEnv("grab-apple", task=[("PickupObject", "Bowl")])
    assert env.world.object_ids("Bowl"), "grab-apple has no bowl to pick up"
    policy, source = planned(env)
    twin = KitchenEnv.from_config(env.config)
    optimal = plan(twin)
    twin.close()
    path = tmp_path / "bowl.json"
    recorded = record_episode(env, policy, path, source=source)
    env.close()
    episode = load_episode(path)
    assert recorded["summary"]["success"] and episode["task"] == [["PickupObject", "Bowl"]]
    assert header_config(episode).task == (("PickupObject", "Bowl"),)
    report = replay(episode)
    assert report["identical"], report["first_divergence"]
    assert replay(episode, policy=True)["identical"]
    # The map's optimal path is the override's too: the plan ends where the bowl is picked up.
    assert optimal_poses(header_config(episode)) == optimal.poses


def test_the_header_env_is_the_env_config() -> None:
    env = KitchenEnv("lights-off", obs_mode="goal", reward="potential", gamma=0.9, fov=80.0, reach_distance=1.25)
    episode = run_episode(env, random_policy(1), source={"kind": "random", "seed": 1}, max_steps=3)
    env.close()
    config = env.config.to_dict()
    assert episode["env"] == {key: config[key] for key in ENV_KEYS}
    assert header_config(episode) == env.config.replace(task=tuple(tuple(g) for g in episode["task"]))
    twin = KitchenEnv.from_config(header_config(episode))
    twin.close()
    assert twin.config == header_config(episode)


def test_env_keys_are_version_1s_and_every_one_is_checked() -> None:
    from kitchen_sim.episodes import format as episode_format

    # Derived from EnvConfig: a new field that changes behaviour needs a format version bump.
    assert ENV_KEYS == ("scene", "obs_mode", "interaction_target", "fov", "visibility_distance", "reach_distance",
                        "reward", "gamma")
    assert FORMAT_VERSION == 1
    assert tuple(episode_format._ENV_CHECKS) == ENV_KEYS


def test_env_config_round_trips_through_json() -> None:
    config = EnvConfig(scene="fridge-apple", obs_mode="goal", fov=75.5, task=[("OpenObject", "Fridge")],
                       reward="potential", gamma=0.95, start="random", cache=False, render_mode="rgb_array")
    data = json.loads(json.dumps(config.to_dict()))
    assert EnvConfig.from_dict(data) == config
    assert EnvConfig.from_dict(EnvConfig().to_dict()) == EnvConfig()


@pytest.mark.parametrize(("changes", "field"), [
    ({"obs_mode": "pixels"}, "obs_mode"), ({"fov": 200}, "fov"), ({"reach_distance": 0.5}, "reach_distance"),
    ({"gamma": 0}, "gamma"), ({"task": [("Jump", "Apple")]}, "task"), ({"cache": "yes"}, "cache"),
    ({"colour": "red"}, "colour")])
def test_bad_env_config_values_name_their_field(changes: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        EnvConfig.from_dict({**EnvConfig().to_dict(), **changes})


@pytest.mark.parametrize(("edit", "message"), [
    (lambda doc: doc["env"].update(obs_mode="pixels"), "bad.json: env: Unknown obs_mode"),
    (lambda doc: doc["env"].update(reach_distance=0.5), "bad.json: env: reach_distance must be at least"),
    (lambda doc: doc["task"][0].__setitem__(0, "Jump"), "bad.json: task[0]: unknown action 'Jump'")])
def test_a_bad_env_value_in_a_header_is_refused_when_read(edit, message: str) -> None:
    doc = json.loads(_GOLDEN_TEXT)
    edit(doc)
    with pytest.raises(EpisodeError, match=message.replace("[", r"\[").replace("]", r"\]")):
        parse_episode(json.dumps(doc), "bad.json")
