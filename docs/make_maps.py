"""Regenerate the README's pictures: python docs/make_maps.py.

It draws each bundled kitchen's map with its optimal plan, one generated kitchen's, and re-records
the trained policy's fridge-apple episode (GIF and map) by replaying the actions that policy took.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from agent.config import TUNED, TrainConfig
from kitchen_sim.core.actions import Actions
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.episodes.record import record_episode
from kitchen_sim.episodes.run import planner_policy
from kitchen_sim.generate.generator import generate_kitchen
from kitchen_sim.media.maps import draw_map
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import KITCHEN_NAMES
from kitchen_sim.sim.world import KitchenWorld

OUT = Path(__file__).resolve().parent / "images"

POLICY_ACTIONS = ("MoveRight",) * 7 + ("OpenObject", "MoveRight", "MoveAhead", "MoveAhead", "PickupObject")
"""What the default run's (seed 0) greedy policy did on fridge-apple when `kitchen-sim evaluate`
recorded it, as its GIF's captions show. Replaying them renders that GIF's frames pixel for pixel,
so the pictures can be redrawn without training again."""


def draw_kitchens() -> None:
    """Draw every bundled kitchen with its optimal path."""
    for name in KITCHEN_NAMES:
        world = KitchenWorld(name)
        result = plan(name)
        goals = [g["object"] for g in world.manifest["task"]]
        title = f"{name}: {len(world.reachable_cells())} reachable cells, optimal plan {result.length} actions"
        draw_map(world, OUT / f"{name}.png", optimal=result.poses, goal_types=goals, title=title)
        world.close()
        print(OUT / f"{name}.png")


GENERATED = (3, 3)
"""The seed and index of the generated kitchen the README shows: an L-shaped room, the fridge out of sight."""


def draw_generated() -> None:
    """Draw one generated kitchen with its optimal path, as ``kitchen-sim scene show`` does."""
    kitchen = generate_kitchen(*GENERATED)
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / f"{kitchen.name}.toml"
        spec.write_text(kitchen.text)
        world = KitchenWorld(spec)
        title = (f"{kitchen.name} ({kitchen.family}, {kitchen.shape}): {kitchen.reachable_cells} reachable cells, "
                 f"optimal plan {kitchen.optimal_actions} actions")
        draw_map(world, OUT / "generated-kitchen.png", optimal=plan(str(spec)).poses,
                 goal_types=[goal for _, goal in kitchen.task], title=title)
        world.close()
    print(OUT / "generated-kitchen.png")


def record_policy_episode() -> None:
    """Re-record the trained policy's fridge-apple episode in the env the run evaluated it in.

    Raises:
        RuntimeError: If the replay no longer ends as the policy's episode did (12 actions, success,
            no fails), so the pictures would not show what the policy did.
    """
    config = TrainConfig(**TUNED)
    env = KitchenEnv.from_config(config.env_config("fridge-apple"))
    with tempfile.TemporaryDirectory() as tmp:
        try:
            recorded = record_episode(env, planner_policy([Actions[a] for a in POLICY_ACTIONS]),
                                      Path(tmp) / "fridge-apple.json", video=Path(tmp) / "fridge-apple.gif",
                                      map_png=Path(tmp) / "fridge-apple.png", source={"kind": "policy"},
                                      optimal=plan("fridge-apple").poses)
        finally:
            env.close()
        summary = recorded["summary"]
        if not summary["success"] or summary["actions"] != len(POLICY_ACTIONS) or summary["fails"]:
            raise RuntimeError(f"fridge-apple: the policy's actions no longer replay as recorded: {summary}")
        for source, target in ((recorded["video"], "fridge-apple-policy.gif"),
                               (recorded["map"], "fridge-apple-policy-map.png")):
            shutil.copyfile(source, OUT / target)
            print(OUT / target)


def main() -> None:
    """Redraw every picture the README shows."""
    draw_kitchens()
    draw_generated()
    record_policy_episode()


if __name__ == "__main__":
    main()
