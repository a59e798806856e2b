"""Validate a scene spec: every structural, geometric and semantic problem, each with its field path.

Checks run in stages, and a later stage runs only when the earlier ones leave it something sound to
work on:

1. Structure (`kitchen_sim.authoring.spec`): unknown kinds, fields, types and values.
2. References and geometry, from the spec alone: ``on``/``in``/``wall`` references, a room outline
   that crosses itself, furniture that overlaps other furniture or reaches into a wall, wall-mounted
   pieces that run past their wall, objects inside a wall, a start pose off the grid or outside the
   room, and goal object types that are missing or cannot take their action.
3. Physics, on the compiled scene loaded into PyBullet: objects sunk into or floating above the
   surface below them, objects overlapping each other, a start pose in collision, doors whose swing
   is blocked, and free floor that the robot cannot reach from its start (a warning).
4. The planner, only when there is no error so far: a task it cannot complete is an error.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from kitchen_sim.authoring.compiler import compile_files, write_atomically
from kitchen_sim.authoring.spec import RobotSpec, SceneSpec, load_spec, spec_from_dict
from kitchen_sim.authoring.static_checks import Report, snap_to_grid, spec_error_problems, static_checks
from kitchen_sim.checks.physics import physics_checks
from kitchen_sim.checks.solvability import run_planner
from kitchen_sim.core.errors import SpecError
from kitchen_sim.planner.search import DEFAULT_MAX_STATES


def validate_file(path: str | Path, *, plan: bool = True, max_states: int = DEFAULT_MAX_STATES) -> Report:
    """Validate a spec file.

    Args:
        path: A ``.toml`` or ``.json`` spec.
        plan: Whether to run the planner when every other check passes.
        max_states: The planner's state budget.

    Returns:
        The report; an unreadable or unparsable file gives a report with one error.
    """
    path = Path(path)
    try:
        spec = load_spec(path)
    except SpecError as exc:
        return Report(str(path), spec_error_problems(exc))
    return validate_spec(spec, path.read_bytes(), plan=plan, max_states=max_states)


def validate_data(data: Any, *, source: str | None = None, plan: bool = True,
                  max_states: int = DEFAULT_MAX_STATES) -> Report:
    """Validate a spec given as parsed TOML/JSON data (such as `kitchen_sim.authoring.builder.Kitchen.to_dict`).

    Args:
        data: The parsed document.
        source: A name for the spec in the report.
        plan: Whether to run the planner when every other check passes.
        max_states: The planner's state budget.

    Returns:
        The report.
    """
    try:
        spec = spec_from_dict(data, source=source)
    except SpecError as exc:
        return Report(source or "<data>", spec_error_problems(exc))
    spec_bytes = json.dumps(data, sort_keys=True).encode()
    return validate_spec(spec, spec_bytes, plan=plan, max_states=max_states)


def validate_spec(spec: SceneSpec, spec_bytes: bytes = b"", *, plan: bool = True,
                  max_states: int = DEFAULT_MAX_STATES) -> Report:
    """Validate a parsed spec: references, geometry, physics and (optionally) the planner.

    Args:
        spec: The parsed spec.
        spec_bytes: The spec file's bytes (hashed into the compiled manifest).
        plan: Whether to run the planner when every other check passes.
        max_states: The planner's state budget.

    Returns:
        The report.
    """
    name = spec.source or "<data>"
    problems, sound = static_checks(spec)
    if not sound:
        return Report(name, tuple(problems))
    optimal = None
    with tempfile.TemporaryDirectory(prefix="kitchen-sim-validate-") as tmp:
        # An off-grid start is already reported; snapping it lets the physics checks still run.
        start = spec.robot.start
        snapped = replace(spec, robot=RobotSpec((snap_to_grid(start[0]), snap_to_grid(start[1])), spec.robot.heading))
        try:
            scene = write_atomically(compile_files(snapped, spec_bytes), Path(tmp) / "scene")
        except SpecError as exc:
            problems += spec_error_problems(exc)
            return Report(name, tuple(problems))
        problems += physics_checks(spec, scene, problems)
        if plan and not any(p.severity == "error" for p in problems):
            optimal, planning = run_planner(scene, max_states)
            problems += planning
    return Report(name, tuple(problems), optimal)
