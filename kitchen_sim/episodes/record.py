"""Recording an episode to files: the episode JSON, and optionally its video and map.

This is the one place the steps are done, in order: outputs checked, the episode run (rendering
frames for a video), the file written, then the pictures. ``kitchen-sim record`` and
``kitchen-sim evaluate`` (``agent.evaluate``) both call `record_episode`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from kitchen_sim.core.mdp import MAX_EPISODE_STEPS, Pose
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.episodes.format import write_episode
from kitchen_sim.episodes.pictures import check_outputs, write_pictures
from kitchen_sim.episodes.run import Policy, kitchen_env, run_episode


def record_episode(
    kitchen: str | os.PathLike[str] | Any,
    policy: Policy,
    out: str | os.PathLike[str],
    *,
    source: dict[str, Any],
    env_config: EnvConfig | None = None,
    seed: int | None = 0,
    start: str = "fixed",
    max_steps: int = MAX_EPISODE_STEPS,
    video: str | os.PathLike[str] | None = None,
    map_png: str | os.PathLike[str] | None = None,
    top_down: bool = True,
    optimal: Sequence[Pose] | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Record one episode: write its file and, if asked, its video and map.

    Every output is checked before the episode runs, and each is written atomically.

    Args:
        kitchen: A kitchen name or spec path, or a `KitchenEnv` (possibly wrapped) to record in, as
            it is configured (and left open).
        policy: Maps an observation to an action.
        out: The episode file (``.json``).
        source: The header's source entry, e.g. `kitchen_sim.episodes.run.policy_source` or
            ``{"kind": "planner"}``.
        env_config: The new env's config when ``kitchen`` is a name (see `kitchen_env`); ignored for an env.
        seed: Seed passed to ``env.reset``.
        start: ``fixed`` or ``random`` start pose.
        max_steps: Truncate after this many actions.
        video: The video file (``.gif``, or ``.mp4`` with the ``video`` extra), or None for none.
        map_png: The map file (``.png``), or None for none.
        top_down: Put a top-down view beside the camera view in the video.
        optimal: The planner's poses (``plan(...).poses``) for the map; planned here if None.
        overwrite: Whether existing files may be replaced.

    Returns:
        ``{"kitchen", "episode", "video", "map", "frames", "source", "summary"}``: the paths written
        (None for a file not asked for), the number of video frames, and the header's source and summary.
    """
    check_outputs([out], video=video, map_png=map_png, overwrite=overwrite)
    env = kitchen_env(kitchen, env_config)
    try:
        frames: list[np.ndarray] | None = [] if video is not None else None
        episode = run_episode(env, policy, source=source, seed=seed, start=start, max_steps=max_steps,
                              frames=frames, top_down=top_down)
        write_episode(episode, out, overwrite=overwrite)
        write_pictures(env, episode, frames, video=video, map_png=map_png, optimal=optimal, overwrite=overwrite)
    finally:
        if env is not getattr(kitchen, "unwrapped", None):
            env.close()
    return {"kitchen": episode["kitchen"], "episode": str(out),
            "video": str(video) if video is not None else None, "map": str(map_png) if map_png is not None else None,
            "frames": len(frames) if frames is not None else 0, "source": episode["source"],
            "summary": episode["summary"]}
