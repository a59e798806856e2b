"""Recording commands: ``record`` (an episode file, a video, a map) and ``replay`` (the divergence check)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kitchen_sim.cli import UsageError, emit, seed
from kitchen_sim.cli.extensions import provider
from kitchen_sim.core.mdp import MAX_EPISODE_STEPS, OBS_MODES, START_MODES, TARGET_RULES
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.episodes.pictures import check_outputs
from kitchen_sim.episodes.record import record_episode
from kitchen_sim.episodes.replay import replay_file
from kitchen_sim.episodes.run import RunPolicy, kitchen_env, planned, policy_source, random_policy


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


def load_run_policy(run_dir: str, kitchen: str) -> RunPolicy:
    """Load a run directory's policy through the installed learner (see `kitchen_sim.cli.extensions`).

    Args:
        run_dir: The run directory.
        kitchen: A kitchen of the run.

    Returns:
        The learner's `RunPolicy`.
    """
    return provider("load_run_policy", f"{run_dir}: recording a trained policy")(run_dir, kitchen)


def record_command(args: argparse.Namespace) -> int:
    """Record one episode."""
    chosen = sum((args.run_dir is not None, args.planner, args.random))
    if chosen != 1:
        raise UsageError("record: give exactly one of RUN_DIR, --planner or --random")
    if args.max_steps is not None and args.max_steps <= 0:
        raise UsageError(f"--max-steps must be positive, got {args.max_steps}")
    if not args.out.lower().endswith(".json"):
        raise UsageError(f"{args.out}: --out must end in .json")
    if args.planner and args.start != "fixed":
        raise UsageError("--start random: the planner's plan starts from the kitchen's fixed start; drop it")
    check_outputs([args.out], video=args.video, map_png=args.map, overwrite=args.overwrite)
    config = EnvConfig(scene=args.kitchen)
    max_steps = args.max_steps or MAX_EPISODE_STEPS
    if args.run_dir is not None:
        if not Path(args.run_dir).is_dir():
            raise UsageError(f"{args.run_dir}: no such run directory")
        if args.obs_mode:
            raise UsageError("--obs-mode: a run's policy acts in the observation mode it was trained with")
        loaded = load_run_policy(args.run_dir, args.kitchen)
        config, max_steps = loaded.env_config, args.max_steps or loaded.max_steps
    if args.obs_mode:
        config = config.replace(obs_mode=args.obs_mode)
    if args.interaction_target:
        config = config.replace(interaction_target=args.interaction_target)
    env = kitchen_env(config.scene, config)
    try:
        if args.planner:
            print(f"planning {args.kitchen} ...", file=sys.stderr)
            policy, source = planned(env)
        elif args.random:
            policy, source = random_policy(args.seed), {"kind": "random", "seed": args.seed}
        else:
            policy, source = loaded.act, policy_source(loaded.checkpoint, args.run_dir)
        recorded = record_episode(env, policy, args.out, source=source, seed=args.seed, start=args.start,
                                  max_steps=max_steps, video=args.video, map_png=args.map,
                                  top_down=not args.no_top_down, overwrite=args.overwrite)
    finally:
        env.close()
    print(f"wrote {args.out}", file=sys.stderr)
    if args.video:
        print(f"wrote {args.video} ({recorded['frames']} frames)", file=sys.stderr)
    if args.map:
        print(f"wrote {args.map}", file=sys.stderr)
    summary = recorded["summary"]
    doc = {"out": args.out, "kitchen": recorded["kitchen"], "source": source, "summary": summary,
           "video": args.video, "frames": recorded["frames"], "map": args.map}
    text = (f"{recorded['kitchen']} ({source['kind']}): {'success' if summary['success'] else 'no success'} in "
            f"{summary['actions']} actions, {summary['fails']} fails, return {summary['return']:+.3f} -> {args.out}")
    emit(args, doc, text)
    return 0


def replay_command(args: argparse.Namespace) -> int:
    """Replay an episode file; exit 1 when it diverges."""
    result = replay_file(args.file, force=args.force, policy=args.policy, load_run=load_run_policy,
                         video=args.video, map_png=args.map, top_down=not args.no_top_down,
                         overwrite=args.overwrite)
    for path in (args.video, args.map):
        if path:
            print(f"wrote {path}", file=sys.stderr)
    div = result["first_divergence"]
    if div is None:
        text = f"{args.file}: identical ({result['steps']} steps)"
    else:
        text = (f"{args.file}: diverges at step {div['step']}, field {div['field']}: recorded {div['recorded']!r}, "
                f"replayed {div['replayed']!r} ({result['differing_steps']} of {result['steps'] + 1} states differ)")
    if result["scene_changed"]:
        text += " [scene changed since recording; --force]"
    emit(args, result, text)
    return 0 if result["identical"] else 1
