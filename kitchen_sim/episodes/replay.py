"""Replaying an episode: the same actions (or the same source choosing again) in a fresh env, compared field by field.

A later change to the simulator, the scene or the policy shows up as the first step and field that
differ from the recording.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from kitchen_sim.core.actions import Actions
from kitchen_sim.core.errors import EpisodeError, KitchenSimError, UnknownKitchenError
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.format import (
    COMPARED_FIELDS,
    START_FIELDS,
    file_sha256,
    header_config,
    load_episode,
    scene_sha256,
)
from kitchen_sim.episodes.pictures import check_outputs, write_pictures
from kitchen_sim.episodes.run import Policy, RunLoader, planner_policy, random_policy, run_episode
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import resolve_scene


def episode_env(episode: dict[str, Any], where: str = "episode") -> KitchenEnv:
    """Build a fresh env from an episode header: its env block with the task it recorded.

    Args:
        episode: The episode document.
        where: The file name, for messages.

    Returns:
        The env.

    Raises:
        EpisodeError: If the kitchen is unknown or the env config is invalid.
    """
    config = header_config(episode, where)
    try:
        resolve_scene(config.scene)
    except UnknownKitchenError as exc:
        raise EpisodeError(f"{where}: env.scene: {exc}") from None
    except KitchenSimError as exc:
        raise EpisodeError(f"{where}: env.scene: kitchen {episode['kitchen']!r} cannot be loaded: {exc}") from None
    try:
        return KitchenEnv.from_config(config)
    except KitchenSimError as exc:
        raise EpisodeError(f"{where}: kitchen {episode['kitchen']!r} cannot be loaded: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise EpisodeError(f"{where}: env: {exc}") from None


def check_scene(episode: dict[str, Any], env: KitchenEnv, *, force: bool = False, where: str = "episode") -> bool:
    """Check that an env's scene is the one an episode was recorded in.

    Args:
        episode: The episode document.
        env: The env to replay in.
        force: Accept a changed scene.
        where: The file name, for messages.

    Returns:
        Whether the scene changed (only possible with ``force``).

    Raises:
        EpisodeError: If the scene changed and ``force`` is false.
    """
    current = scene_sha256(env.world.scene_dir)
    changed = current != episode["scene_sha256"]
    if changed and not force:
        raise EpisodeError(
            f"{where}: kitchen {episode['kitchen']!r} changed since recording (scene sha256 "
            f"{episode['scene_sha256'][:12]}... recorded, {current[:12]}... now); "
            "pass --force to replay against the new scene")
    return changed


def rerun(episode: dict[str, Any], env: KitchenEnv, *, policy: Policy | None = None,
          frames: list[np.ndarray] | None = None, top_down: bool = True) -> dict[str, Any]:
    """Play an episode again, with its seed and start, and record what happens now.

    Args:
        episode: The episode document.
        env: The env to play in (it is reset).
        policy: Who acts; the recorded actions, in order, if None (see `source_policy`).
        frames: If a list is given, one frame per state is appended.
        top_down: Put a top-down view beside the camera view in the frames.

    Returns:
        The new episode document; it stops early if the task now completes sooner.
    """
    if policy is None:
        policy = planner_policy([Actions[s["action"]] for s in episode["steps"]])
    return run_episode(env, policy, source=episode["source"], seed=episode["seed"], start=episode["start"],
                       max_steps=episode["max_steps"], frames=frames, top_down=top_down)


def source_policy(episode: dict[str, Any], env: KitchenEnv, *, force: bool = False,
                  where: str = "episode", load_run: RunLoader | None = None) -> Policy:
    """Rebuild the policy that recorded an episode: the same checkpoint, the planner, or the seeded random policy.

    Args:
        episode: The episode document.
        env: The env it will act in (the planner plans in it).
        force: Accept a checkpoint whose sha256 differs from the recorded one.
        where: The file name, for messages.
        load_run: Loads a run directory's policy, for a source that is a trained policy (the
            learner's ``agent.policy.load_run_policy``; the simulator does not import the learner).

    Returns:
        The policy.

    Raises:
        EpisodeError: If the source cannot be rebuilt, or its checkpoint changed and ``force`` is false.
    """
    source = episode["source"]
    if source["kind"] == "random":
        seed = source.get("seed")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise EpisodeError(f"{where}: source.seed: expected a non-negative integer for a random policy")
        return random_policy(seed)
    if source["kind"] == "planner":
        return planner_policy(plan(env).actions)
    checkpoint, run_dir = source.get("checkpoint"), source.get("run_dir")
    if not isinstance(checkpoint, str) or not isinstance(run_dir, str):
        raise EpisodeError(f"{where}: source: a policy source needs 'checkpoint' and 'run_dir' paths")
    if not Path(checkpoint).is_file():
        raise EpisodeError(f"{where}: source.checkpoint: {checkpoint} no longer exists")
    if file_sha256(checkpoint) != source.get("sha256") and not force:
        raise EpisodeError(f"{where}: source.checkpoint: {checkpoint} changed since recording (sha256 differs); "
                           "pass --force to compare the new policy")
    if load_run is None:
        raise EpisodeError(f"{where}: source: replaying a trained policy needs its loader (the learner's "
                           "agent.policy.load_run_policy)")
    return load_run(run_dir, episode["kitchen"]).act


def compare_episodes(recorded: dict[str, Any], replayed: dict[str, Any], *, actions: bool = False) -> dict[str, Any]:
    """Compare two runs field by field.

    Args:
        recorded: The recorded episode.
        replayed: The episode from `rerun`.
        actions: Compare the actions too (the policy chose them anew), before every other field.

    Returns:
        ``{"steps", "identical", "first_divergence", "differing_steps"}``; ``first_divergence`` is
        null or ``{"step", "field", "recorded", "replayed"}``, where step 0 is the state after reset
        and step t the state after the t-th action.
    """
    pairs = [(recorded["start_state"], replayed["start_state"], START_FIELDS)]
    fields = ("action", *COMPARED_FIELDS) if actions else COMPARED_FIELDS
    pairs += [(rec, new, fields) for rec, new in zip(recorded["steps"], replayed["steps"], strict=False)]
    first = None
    differing = 0
    for t, (rec, new, names) in enumerate(pairs):
        name = next((f for f in names if rec[f] != new[f]), None)
        if name is not None:
            differing += 1
            if first is None:
                first = {"step": t, "field": name, "recorded": rec[name], "replayed": new[name]}
    if first is None and len(replayed["steps"]) > len(recorded["steps"]):
        t = len(recorded["steps"])
        first = {"step": t + 1, "field": "action", "recorded": None, "replayed": replayed["steps"][t]["action"]}
        differing += 1
    return {"steps": len(recorded["steps"]), "identical": first is None, "first_divergence": first,
            "differing_steps": differing}


def replay(
    episode: dict[str, Any],
    *,
    force: bool = False,
    policy: bool = False,
    where: str = "episode",
    load_run: RunLoader | None = None,
    video: str | os.PathLike[str] | None = None,
    map_png: str | os.PathLike[str] | None = None,
    top_down: bool = True,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Re-run an episode in a fresh env and compare every recorded field; optionally draw the replay.

    Args:
        episode: A checked episode document (see `load_episode`).
        force: Compare even though the scene (or the checkpoint) changed since recording.
        policy: Let the recorded source choose the actions again (see `source_policy`) and compare
            them too, instead of replaying the recorded actions.
        where: The file name, for messages.
        load_run: Loads a run directory's policy (see `source_policy`).
        video: Also write the replay's video here (``.gif`` or ``.mp4``).
        map_png: Also write the replay's top-down map here (``.png``).
        top_down: Put a top-down view beside the camera view in the video.
        overwrite: Whether the video and map may replace existing files.

    Returns:
        The `compare_episodes` result, with ``"scene_changed"`` added.

    Raises:
        EpisodeError: If the kitchen is unknown, or its scene changed and ``force`` is false.
    """
    check_outputs([], video=video, map_png=map_png, overwrite=overwrite)
    env = episode_env(episode, where)
    try:
        changed = check_scene(episode, env, force=force, where=where)
        actor = source_policy(episode, env, force=force, where=where, load_run=load_run) if policy else None
        frames: list[np.ndarray] | None = [] if video is not None else None
        replayed = rerun(episode, env, policy=actor, frames=frames, top_down=top_down)
        write_pictures(env, replayed, frames, video=video, map_png=map_png, overwrite=overwrite)
        return {**compare_episodes(episode, replayed, actions=policy), "scene_changed": changed}
    finally:
        env.close()


def replay_file(path: str | os.PathLike[str], **options: Any) -> dict[str, Any]:
    """Load an episode file and replay it (see `replay`).

    Args:
        path: The episode file.
        **options: `replay`'s keyword arguments other than ``where``.

    Returns:
        The comparison, with ``"file"`` and ``"kitchen"`` added.

    Raises:
        EpisodeError: If the file is bad (see `load_episode`), or as `replay`.
    """
    episode = load_episode(path)
    return {"file": str(path), "kitchen": episode["kitchen"], **replay(episode, where=str(path), **options)}
