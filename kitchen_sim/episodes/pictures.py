"""An episode's pictures: the captions of its video frames, its top-down map, and writing both."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from kitchen_sim.core.files import check_writable, write_bytes_atomically
from kitchen_sim.core.mdp import Pose
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.media.render import check_video_path, write_video
from kitchen_sim.planner.search import PlanningError, plan


def caption_lines(kitchen: str, t: int, step: dict[str, Any] | None, episode_return: float,
                  task: Sequence[Any]) -> list[str]:
    """Return a frame's caption: the step, action, target and reward, then the outcome.

    Args:
        kitchen: Kitchen name.
        t: Actions taken so far.
        step: The step record just taken, or None for the start frame.
        episode_return: Return so far.
        task: The env's sub-goals.

    Returns:
        Two lines.
    """
    if step is None:
        goals = ", ".join(f"{g.action.name}({g.object_type})" for g in task)
        return [f"{kitchen}  t=0  start", f"task: {goals}"]
    target = f" -> {step['target']}" if step["target"] else ""
    first = f"{kitchen}  t={t}  {step['action']}{target}  r={step['reward']:+.2f}  return={episode_return:+.2f}"
    if step["failed"]:
        second = f"FAILED: {step['fail_reason']}"
    elif step["terminated"]:
        second = "task complete"
    else:
        second = f"sub-goal {step['subgoal'] + 1}/{len(task)}"
    if step["held"]:
        second += f"  holding {step['held']}"
    return [first, second]


def optimal_poses(config: EnvConfig) -> tuple[Pose, ...]:
    """Return the planner's optimal path in the env a config describes, or nothing when it cannot plan there.

    Args:
        config: The env's config, such as ``env.config`` or an episode's `header_config`.

    Returns:
        The poses, start first; empty for the ``goal`` target rule or an unsolvable kitchen.
    """
    if config.interaction_target != "nearest":
        return ()
    env = KitchenEnv.from_config(config)
    try:
        return plan(env).poses
    except PlanningError:
        return ()
    finally:
        env.close()


def draw_episode_map(env: KitchenEnv, episode: dict[str, Any], out: str | os.PathLike[str], *,
                     optimal: Sequence[Pose] | None = None, overwrite: bool = False) -> Path:
    """Draw the kitchen from above with the episode's path, its failed actions, and the optimal path.

    Args:
        env: The env the episode ran in (drawn in its current state).
        episode: The episode document.
        out: The PNG file.
        optimal: The optimal path; planned in a fresh env of ``env``'s config if None.
        overwrite: Whether an existing file may be replaced.

    Returns:
        The path written.
    """
    out = Path(out)
    if not overwrite and out.exists():
        raise FileExistsError(f"{out} exists (pass --overwrite to replace it)")
    states = [episode["start_state"], *episode["steps"]]
    path = [Pose(*s["pose"]) for s in states]
    failures = [Pose(*s["pose"]) for s in episode["steps"] if s["failed"]]
    if optimal is None:
        optimal = optimal_poses(env.config)
    summary = episode["summary"]
    source = episode["source"]["kind"]
    title = (f"{episode['kitchen']} ({source}): {'success' if summary['success'] else 'no success'}, "
             f"{summary['actions']} actions, {summary['fails']} fails"
             + (f"; optimal {len(optimal) - 1}" if optimal else ""))
    # Imported here to defer matplotlib, about a second of start-up that only maps need.
    from kitchen_sim.media.maps import draw_map

    data = draw_map(env.world, None, path=path, failures=failures, optimal=optimal,
                    goal_types=sorted({g.object_type for g in env.task}), title=title)
    return write_bytes_atomically(out, data)


def check_outputs(paths: Sequence[str | os.PathLike[str] | None], *, video: str | os.PathLike[str] | None = None,
                  map_png: str | os.PathLike[str] | None = None, overwrite: bool = False) -> None:
    """Refuse outputs that could not be written, before any work is done.

    A long recording or replay then never ends in a refused write.

    Args:
        paths: Other files to be written (None entries are skipped).
        video: The video file, if any: ``.gif``, or ``.mp4`` with the ``video`` extra.
        map_png: The map file, if any: ``.png``.
        overwrite: Whether existing files may be replaced.

    Raises:
        ValueError: If the video or map has the wrong suffix, or MP4 cannot be written here.
        OSError: If a file exists (without ``overwrite``) or its directory cannot be written.
    """
    if video is not None:
        check_video_path(video)
    if map_png is not None and not str(map_png).lower().endswith(".png"):
        raise ValueError(f"{map_png}: --map must end in .png")
    for path in (*paths, video, map_png):
        if path is not None:
            check_writable(path, overwrite=overwrite)


def write_pictures(env: KitchenEnv, episode: dict[str, Any], frames: Sequence[np.ndarray] | None, *,
                   video: str | os.PathLike[str] | None = None, map_png: str | os.PathLike[str] | None = None,
                   optimal: Sequence[Pose] | None = None, overwrite: bool = False) -> None:
    """Write an episode's video and map, whichever are asked for.

    Args:
        env: The env the episode ran in, still in its last state.
        episode: The episode document.
        frames: The frames rendered while it ran (see `kitchen_sim.episodes.run.run_episode`).
        video: The video file, or None for none.
        map_png: The map file, or None for none.
        optimal: The optimal path for the map (see `draw_episode_map`).
        overwrite: Whether existing files may be replaced.
    """
    if video is not None:
        write_video(video, frames or [], overwrite=overwrite)
    if map_png is not None:
        draw_episode_map(env, episode, map_png, optimal=optimal, overwrite=overwrite)
