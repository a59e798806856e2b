"""The last check of a spec: whether the planner can complete its task in the compiled scene."""

from __future__ import annotations

from pathlib import Path

from kitchen_sim.authoring.spec import Problem
from kitchen_sim.planner.search import PlanningError, plan


def run_planner(scene: Path, max_states: int) -> tuple[int | None, list[Problem]]:
    """Plan the scene's task.

    Args:
        scene: The compiled scene directory.
        max_states: The planner's state budget.

    Returns:
        The optimal plan's length (None when there is none), and the problem when there is none.
    """
    try:
        result = plan(str(scene), max_states=max_states)
    except PlanningError as exc:
        return None, [Problem("task", f"the planner cannot complete the task: {exc}")]
    return result.length, []
