"""Recording commands: ``record`` (an episode file, a video, a map) and ``replay`` (the divergence check)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from kitchen_sim.cli import UsageError, emit, seed
from kitchen_sim.cli.extensions import provider
from kitchen_sim.core.files import check_writable
from kitchen_sim.core.mdp import OBS_MODES, START_MODES, TARGET_RULES


def register(sub: argparse._SubParsersAction) -> None:
    """Add the recording commands.

    Args:
        sub: The subparsers to add to.
    """
    p = sub.add_parser("record", help="record one episode of a trained policy, the planner or a random policy")
    p.add_argument("run_dir", nargs="?", help="a training run directory whose policy acts")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--planner", action="store_true", help="play the optimal planner's actions")
    source.add_argument("--random", action="store_true", help="play uniformly random actions")
    p.add_argument("--kitchen", required=True, help="a bundled kitchen name or a spec path")
    p.add_argument("--out", required=True, help="the episode file (.json) to write")
    p.add_argument("--video", help="also write the robot-camera video (.gif, or .mp4 with the 'video' extra)")
    p.add_argument("--map", help="also write a top-down map (.png) with the path taken and the optimal path")
    p.add_argument("--no-top-down", action="store_true", help="video frames without the top-down view beside")
    p.add_argument("--seed", type=seed, default=0, help="env seed, and the random policy's seed (default 0)")
    p.add_argument("--start", choices=START_MODES, default="fixed", help="start pose (default fixed)")
    p.add_argument("--max-steps", type=int, help="truncate after this many actions (default: the run's, or 100)")
    p.add_argument("--obs-mode", choices=OBS_MODES, help="observation mode (a run's own by default)")
    p.add_argument("--interaction-target", choices=TARGET_RULES, help="target rule (default nearest)")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=record_command)

    p = sub.add_parser("replay", help="re-run an episode file's actions and compare every step field by field")
    p.add_argument("file", help="the episode file")
    p.add_argument("--force", action="store_true",
                   help="replay even if the kitchen's scene (or, with --policy, the checkpoint) changed")
    p.add_argument("--policy", action="store_true",
                   help="let the recorded source (checkpoint, planner or seeded random policy) choose the actions "
                        "again and compare them too, instead of replaying the recorded actions")
    p.add_argument("--video", help="also write the replay's video (.gif or .mp4)")
    p.add_argument("--map", help="also write the replay's top-down map (.png)")
    p.add_argument("--no-top-down", action="store_true", help="video frames without the top-down view beside")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=replay_command)


def _check_outputs(paths: list[str | None], overwrite: bool) -> None:
    """Refuse before any work is done, so a long recording never ends in a refused write."""
    for value in paths:
        if value is not None:
            check_writable(value, overwrite=overwrite)


def _check_media(video: str | None, map_png: str | None) -> None:
    if video is not None:
        from kitchen_sim.media.render import check_video_path

        check_video_path(video)
    if map_png is not None and not map_png.lower().endswith(".png"):
        raise UsageError(f"{map_png}: --map must end in .png")


def _write_media(env: Any, episode: dict[str, Any], frames: list[Any] | None, args: argparse.Namespace) -> None:
    from kitchen_sim.episodes.recording import draw_episode_map
    from kitchen_sim.media.render import write_video

    if args.video:
        write_video(args.video, frames or [], overwrite=args.overwrite)
        print(f"wrote {args.video} ({len(frames or [])} frames)", file=sys.stderr)
    if args.map:
        draw_episode_map(env, episode, args.map, overwrite=args.overwrite)
        print(f"wrote {args.map}", file=sys.stderr)


def load_run_policy(run_dir: str, kitchen: str) -> Any:
    """Load a run directory's policy through the installed learner (see `kitchen_sim.cli.extensions`).

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run.

    Returns:
        The learner's ``RunPolicy``.
    """
    return provider("load_run_policy", f"{run_dir}: recording a trained policy")(run_dir, kitchen)


def record_command(args: argparse.Namespace) -> int:
    """Record one episode."""
    from kitchen_sim.episodes.recording import (
        MAX_EPISODE_STEPS,
        kitchen_env,
        planner_policy,
        policy_source,
        random_policy,
        run_episode,
        write_episode,
    )

    chosen = sum((args.run_dir is not None, args.planner, args.random))
    if chosen != 1:
        raise UsageError("record: give exactly one of RUN_DIR, --planner or --random")
    args.max_steps_given = args.max_steps is not None
    if args.max_steps is None:
        args.max_steps = MAX_EPISODE_STEPS
    if args.max_steps <= 0:
        raise UsageError(f"--max-steps must be positive, got {args.max_steps}")
    if not args.out.lower().endswith(".json"):
        raise UsageError(f"{args.out}: --out must end in .json")
    if args.planner and args.start != "fixed":
        raise UsageError("--start random: the planner's plan starts from the kitchen's fixed start; drop it")
    _check_media(args.video, args.map)
    _check_outputs([args.out, args.video, args.map], args.overwrite)
    config: dict[str, Any] = {}
    scene = args.kitchen
    max_steps = args.max_steps
    if args.run_dir is not None:
        if not Path(args.run_dir).is_dir():
            raise UsageError(f"{args.run_dir}: no such run directory")
        if args.obs_mode:
            raise UsageError("--obs-mode: a run's policy acts in the observation mode it was trained with")
        loaded = load_run_policy(args.run_dir, args.kitchen)
        config.update(loaded.env_config)
        scene = loaded.scene
        max_steps = args.max_steps if args.max_steps_given else loaded.max_steps
    if args.obs_mode:
        config["obs_mode"] = args.obs_mode
    if args.interaction_target:
        config["interaction_target"] = args.interaction_target
    env = kitchen_env(scene, config)
    try:
        if args.planner:
            from kitchen_sim.planner.search import plan

            print(f"planning {args.kitchen} ...", file=sys.stderr)
            result = plan(env)
            policy, source = planner_policy(result.actions), {"kind": "planner", "optimal_actions": result.length}
        elif args.random:
            policy, source = random_policy(args.seed), {"kind": "random", "seed": args.seed}
        else:
            policy, source = loaded.act, policy_source(loaded.checkpoint, args.run_dir)
        frames: list[Any] | None = [] if args.video else None
        episode = run_episode(env, policy, source=source, seed=args.seed, start=args.start,
                              max_steps=max_steps, frames=frames, top_down=not args.no_top_down)
        write_episode(episode, args.out, overwrite=args.overwrite)
        print(f"wrote {args.out}", file=sys.stderr)
        _write_media(env, episode, frames, args)
    finally:
        env.close()
    summary = episode["summary"]
    doc = {"out": args.out, "kitchen": episode["kitchen"], "source": episode["source"], "summary": summary,
           "video": args.video, "frames": len(frames) if frames is not None else 0, "map": args.map}
    text = (f"{episode['kitchen']} ({source['kind']}): {'success' if summary['success'] else 'no success'} in "
            f"{summary['actions']} actions, {summary['fails']} fails, return {summary['return']:+.3f} -> {args.out}")
    emit(args, doc, text)
    return 0


def replay_command(args: argparse.Namespace) -> int:
    """Replay an episode file; exit 1 when it diverges."""
    from kitchen_sim.episodes.recording import (
        check_scene,
        compare_episodes,
        episode_env,
        load_episode,
        rerun,
        source_policy,
    )

    _check_media(args.video, args.map)
    _check_outputs([args.video, args.map], args.overwrite)
    episode = load_episode(args.file)
    env = episode_env(episode, args.file)
    try:
        changed = check_scene(episode, env, force=args.force, where=args.file)
        frames: list[Any] | None = [] if args.video else None
        actor = (source_policy(episode, env, force=args.force, where=args.file, load_run=load_run_policy)
                 if args.policy else None)
        replayed = rerun(episode, env, policy=actor, frames=frames, top_down=not args.no_top_down)
        result = {**compare_episodes(episode, replayed, actions=args.policy), "scene_changed": changed}
        _write_media(env, replayed, frames, args)
    finally:
        env.close()
    doc = {"file": args.file, "kitchen": episode["kitchen"], **result}
    div = result["first_divergence"]
    if div is None:
        text = f"{args.file}: identical ({result['steps']} steps)"
    else:
        text = (f"{args.file}: diverges at step {div['step']}, field {div['field']}: recorded {div['recorded']!r}, "
                f"replayed {div['replayed']!r} ({result['differing_steps']} of {result['steps'] + 1} states differ)")
    if changed:
        text += " [scene changed since recording; --force]"
    emit(args, doc, text)
    return 0 if result["identical"] else 1
