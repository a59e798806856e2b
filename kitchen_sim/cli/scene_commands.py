"""Scene commands: ``scene new``, ``scene validate``, ``scene build``, ``scene show`` and ``scene generate``."""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

from kitchen_sim.authoring.builder import template
from kitchen_sim.authoring.compiler import compile_files, write_atomically
from kitchen_sim.authoring.spec import load_spec
from kitchen_sim.authoring.static_checks import counted
from kitchen_sim.checks.validate import validate_file
from kitchen_sim.cli import UsageError, emit, seed, show_help
from kitchen_sim.core.files import check_writable, write_text_atomically
from kitchen_sim.generate.families import FAMILIES
from kitchen_sim.generate.generator import Options, generate, kitchen_name
from kitchen_sim.generate.layout import SHAPES
from kitchen_sim.planner.search import DEFAULT_MAX_STATES, PlanningError, plan
from kitchen_sim.sim.world import KitchenWorld


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``scene`` command and its sub-commands.

    Args:
        sub: The subparsers to add to.
    """
    scene = sub.add_parser("scene", help="author kitchens: new, validate, build, show, generate scene specs")
    verbs = scene.add_subparsers(dest="scene_command", metavar="VERB", parser_class=type(scene))
    scene.set_defaults(func=lambda args: show_help(scene))

    p = verbs.add_parser("new", help="write a commented template spec that validates and plans as it is")
    p.add_argument("name", help="the kitchen name (letters, digits, '-', '_', '.')")
    p.add_argument("--out", help="the spec file to write (default: NAME.toml)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing file")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=new_command)

    p = verbs.add_parser("validate", help="report every problem of a spec, each with its field path")
    p.add_argument("spec", help="a .toml or .json scene spec")
    p.add_argument("--no-plan", action="store_true", help="skip the planner check")
    p.add_argument("--max-states", type=int, help="the planner's state budget (default: the planner's)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=validate_command)

    p = verbs.add_parser("build", help="compile a spec into URDFs, meshes and scene.json (atomically)")
    p.add_argument("spec", help="a .toml or .json scene spec")
    p.add_argument("--out", required=True, help="the scene directory to write")
    p.add_argument("--overwrite", action="store_true", help="replace an existing scene directory")
    p.add_argument("--no-check", action="store_true", help="build without the geometric checks of validate")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=build_command)

    p = verbs.add_parser("show", help="draw the kitchen from above, with the planner's optimal path")
    p.add_argument("spec", help="a .toml or .json scene spec")
    p.add_argument("--out", required=True, help="the PNG to write")
    p.add_argument("--overwrite", action="store_true", help="replace the PNG if it exists")
    p.add_argument("--no-plan", action="store_true", help="draw without running the planner")
    p.add_argument("--max-states", type=int, help="the planner's state budget (default: the planner's)")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=show_command)

    p = verbs.add_parser("generate", help="write N procedurally generated kitchens, each validated and planned",
                         description="Kitchen k of a seed depends only on the seed, k and the options; different "
                                     "seeds never share a kitchen, so split train and test kitchens by seed.")
    p.add_argument("--seed", type=seed, required=True, help="the seed (a non-negative integer)")
    p.add_argument("--count", type=int, required=True, help="how many kitchens (kitchens 0 to N-1 of the seed)")
    p.add_argument("--out", required=True, help="the directory to write <name>.toml files into")
    p.add_argument("--shapes", type=_choices(SHAPES, "room shape"), default=SHAPES,
                   help=f"comma-separated room shapes to draw from (default: {','.join(SHAPES)})")
    p.add_argument("--tasks", type=_choices(tuple(FAMILIES), "task family"), default=tuple(FAMILIES),
                   help=f"comma-separated task families, taken in turn (default: {','.join(FAMILIES)})")
    p.add_argument("--optimal", type=_optimal_range, metavar="MIN-MAX",
                   help="keep the planner's optimum, in actions, within MIN-MAX (default: each family's band)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1); the kitchens do not change")
    p.add_argument("--overwrite", action="store_true", help="replace spec files that already exist")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=generate_command)


def new_command(args: argparse.Namespace) -> int:
    """Write the template spec."""
    text = template(args.name)
    out = Path(args.out) if args.out else Path(f"{args.name}.toml")
    if out.suffix != ".toml":
        raise UsageError(f"--out {out}: the template is TOML, so the file must end in .toml")
    check_writable(out, overwrite=args.overwrite)
    write_text_atomically(out, text)
    emit(args, {"spec": str(out), "name": args.name},
         f"wrote {out}\nnext: kitchen-sim scene validate {out}   (then: scene show, plan, train --kitchens {out})")
    return 0


def validate_command(args: argparse.Namespace) -> int:
    """Validate a spec; exit 0 when it is valid (warnings allowed), 2 when not."""
    report = validate_file(args.spec, plan=not args.no_plan, max_states=_budget(args.max_states))
    emit(args, report.to_json(), report.to_text())
    return 0 if report.valid else 2


def files_digest(files: Mapping[str, bytes]) -> str:
    """Return one sha256 over a compiled file set, names and contents, to compare builds.

    Args:
        files: Relative path to content.

    Returns:
        The hex digest.
    """
    digest = hashlib.sha256()
    for rel in sorted(files):
        digest.update(rel.encode() + b"\0" + hashlib.sha256(files[rel]).digest())
    return digest.hexdigest()


def build_command(args: argparse.Namespace) -> int:
    """Compile a spec into a scene directory."""
    out = Path(args.out)
    if out.exists():
        if not args.overwrite:
            raise UsageError(f"--out {out} exists (pass --overwrite to replace it)")
        # Replacing swaps the whole directory, so refuse anything that is not a scene we built.
        if not out.is_dir() or (any(out.iterdir()) and not (out / "scene.json").is_file()):
            raise UsageError(f"--out {out} is not a scene directory (no scene.json); refusing to replace it")
    # The scene is written beside --out and renamed into place, so it is the parent that must take files.
    check_writable(out.absolute().parent if out.exists() else out, overwrite=True, directory=True)
    if not args.no_check:
        report = validate_file(args.spec, plan=False)
        if not report.valid:
            first, more = report.errors[0], len(report.errors) - 1
            others = f"; {counted(more, 'more error')}: `kitchen-sim scene validate {args.spec}` lists them" \
                if more else ""
            raise UsageError(f"{args.spec}: {first.field or '(file)'}: {first.message} (nothing built{others})")
        for problem in report.warnings:
            print(f"{args.spec}: warning: {problem.field or '(file)'}: {problem.message}", file=sys.stderr)
    spec = load_spec(args.spec)
    files = compile_files(spec, Path(args.spec).read_bytes())
    write_atomically(files, out, overwrite=True)
    doc = {"spec": args.spec, "out": str(out), "files": sorted(files), "sha256": files_digest(files)}
    emit(args, doc, f"built {out}: {len(files)} files, sha256 {doc['sha256'][:16]}")
    return 0


def show_command(args: argparse.Namespace) -> int:
    """Draw a kitchen from above."""
    max_states = _budget(args.max_states)
    if not str(args.out).endswith(".png"):
        raise UsageError(f"--out {args.out}: the map is a PNG, so the file must end in .png")
    check_writable(args.out, overwrite=args.overwrite)
    spec = load_spec(args.spec)
    with tempfile.TemporaryDirectory(prefix="kitchen-sim-show-") as tmp:
        scene = write_atomically(compile_files(spec, Path(args.spec).read_bytes()), Path(tmp) / "scene")
        optimal = None
        note = ""
        if not args.no_plan:
            try:
                optimal = plan(str(scene), max_states=max_states)
            except PlanningError as exc:
                note = f" (no plan: {exc})"
                print(f"{args.spec}: warning: task: {exc}", file=sys.stderr)
        world = KitchenWorld(scene)
        try:
            cells = len(world.reachable_cells())
            title = f"{spec.name}: {cells} reachable cells" + (
                f", optimal plan {optimal.length} actions" if optimal else "")
            # Imported here to defer matplotlib, about a second of start-up that only maps need.
            from kitchen_sim.media.maps import draw_map

            draw_map(world, args.out, optimal=optimal.poses if optimal else (),
                     goal_types=[g.object for g in spec.task], title=title)
        finally:
            world.close()
    doc = {"spec": args.spec, "out": str(args.out), "reachable_cells": cells,
           "optimal_actions": optimal.length if optimal else None}
    emit(args, doc, f"wrote {args.out}: {cells} reachable cells"
         + (f", optimal plan {optimal.length} actions" if optimal else note))
    return 0


def _choices(allowed: tuple[str, ...], noun: str) -> Callable[[str], tuple[str, ...]]:
    """An argparse type for a comma-separated list of names from ``allowed``."""

    def parse(text: str) -> tuple[str, ...]:
        names = tuple(name.strip() for name in text.split(",") if name.strip())
        unknown = [name for name in names if name not in allowed]
        if unknown or not names:
            raise argparse.ArgumentTypeError(f"unknown {noun} {unknown[0]!r} (expected some of: "
                                             f"{', '.join(allowed)})" if unknown else f"expected some of: "
                                             f"{', '.join(allowed)}")
        return tuple(dict.fromkeys(names))

    return parse


def _optimal_range(text: str) -> tuple[int, int]:
    """Parse ``--optimal MIN-MAX``: two positive action counts, the first no larger."""
    lo, sep, hi = text.partition("-")
    try:
        bounds = (int(lo), int(hi))
    except ValueError:
        bounds = None
    if not sep or bounds is None or not 1 <= bounds[0] <= bounds[1]:
        raise argparse.ArgumentTypeError(f"expected MIN-MAX, two action counts with 1 <= MIN <= MAX, got {text!r}")
    return bounds


def generate_command(args: argparse.Namespace) -> int:
    """Generate kitchens; every argument is checked before the first is generated, so bad input writes nothing."""
    if args.count <= 0:
        raise UsageError(f"--count must be positive, got {args.count}")
    if args.jobs <= 0:
        raise UsageError(f"--jobs must be positive, got {args.jobs}")
    options = Options(shapes=args.shapes, families=args.tasks, optimal=args.optimal)
    try:
        options.check()
    except ValueError as exc:
        # Shapes and families were checked as they were parsed, so what is left is the range.
        raise UsageError(f"--optimal: {exc}") from None
    out = Path(args.out)
    check_writable(out, overwrite=True, directory=True)
    paths = [out / f"{kitchen_name(args.seed, k)}.toml" for k in range(args.count)]
    taken = [p for p in paths if p.exists()]
    if taken and not args.overwrite:
        more = f" and {len(taken) - 1} more" if len(taken) > 1 else ""
        raise UsageError(f"--out {out}: {taken[0].name}{more} exist (pass --overwrite to replace them)")
    kitchens = []
    for kitchen, path in zip(generate(args.seed, args.count, options, args.jobs), paths, strict=True):
        write_text_atomically(path, kitchen.text)
        kitchens.append({**kitchen.to_json(), "spec": str(path)})
        print(f"{path}: {kitchen.family}, {kitchen.optimal_actions} actions, {kitchen.reachable_cells} reachable "
              "cells", file=sys.stderr)
    doc = {"seed": args.seed, "count": args.count, "out": str(out), "kitchens": kitchens}
    emit(args, doc, f"wrote {counted(len(kitchens), 'kitchen')} to {out}\nnext: kitchen-sim scene show "
                    f"{paths[0]} --out {paths[0].stem}.png")
    return 0


def _budget(max_states: int | None) -> int:

    if max_states is None:
        return DEFAULT_MAX_STATES
    if max_states <= 0:
        raise UsageError(f"--max-states must be positive, got {max_states}")
    return max_states
