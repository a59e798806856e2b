"""Top-down maps of a kitchen: furniture, reachable cells, the start pose, the goal, and paths.

Footprints are read from PyBullet's bounding boxes of the loaded bodies, so the map shows the
scene the physics sees. The paths use Okabe-Ito blue and orange, a pair that stays apart under the
common forms of colour blindness.

Furniture labels are placed greedily, in manifest order: each label takes the best free spot among
positions on and around its body, measured with the renderer's own text extents, so labels never
overlap one another or leave the plot (tests check both on every bundled kitchen).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon, Rectangle

from kitchen_sim.core.files import write_bytes_atomically
from kitchen_sim.core.mdp import GRID, Pose
from kitchen_sim.core.visibility import HEADING_VECTORS
from kitchen_sim.sim.bullet import pybullet
from kitchen_sim.sim.world import KitchenWorld

PLANNER_COLOUR = "#0072B2"
"""Okabe-Ito blue: the planner's optimal path."""
POLICY_COLOUR = "#E69F00"
"""Okabe-Ito orange: the path the recorded policy took."""
GOAL_COLOUR = "#AA3377"
"""Purple from Paul Tol's colour-blind-safe "bright" scheme: the goal outline. In CIELAB it is at least
40 from every body colour in the catalogue, the red apple included; Okabe-Ito's reddish purple was
not used because a deuteranope sees it as the fridge door's grey. The outline sits outside the
footprint on a white halo, so its edge shows against whatever is under it."""
GOAL_HALO = [patheffects.withStroke(linewidth=4.5, foreground="white")]
"""The white stroke under the goal outline."""
FAILURE_COLOUR = "#000000"
"""Failed actions are black crosses, so red is left to the bodies' own colours."""
START_COLOUR = "#2060c0"
"""The start disc has the robot's colour in the videos' top-down view."""
REACHABLE_COLOUR = "#cfe8cf"
"""Fill of a reachable cell."""
GOAL_PAD = 0.08
"""Metres between a goal's footprint and its outline."""
LABEL_SIZE = 6
"""Label font size in points."""
LABEL_PAD = 0.2
"""Padding of a label's background box, as a fraction of the font size."""
LABEL_GAP = 2.0
"""Pixels kept free between two labels, and between a label and the plot's edge."""
LABEL_REACH = 8
"""How far labels may move from their body, in label heights."""
LEADER_GAP = 4.0
"""A label this many pixels or more from its body gets a leader line to it."""


def draw_map(
    world: KitchenWorld,
    out: str | os.PathLike[str] | None = None,
    *,
    path: Sequence[Pose] = (),
    failures: Sequence[Pose] = (),
    optimal: Sequence[Pose] = (),
    goal_types: Sequence[str] = (),
    title: str | None = None,
) -> bytes:
    """Draw the kitchen from above and return (and optionally write) the PNG.

    Args:
        world: The loaded kitchen.
        out: Where to write the PNG; None only returns the bytes.
        path: Poses the policy visited, in order.
        failures: Poses at which an action failed, marked with a cross.
        optimal: The planner's optimal path, for comparison.
        goal_types: Object types to highlight as goals.
        title: Figure title; the kitchen name if None.

    Returns:
        The PNG bytes.
    """
    fig = map_figure(world, path=path, failures=failures, optimal=optimal, goal_types=goal_types, title=title)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    data = buf.getvalue()
    if out is not None:
        write_bytes_atomically(Path(out), data)
    return data


def map_figure(
    world: KitchenWorld,
    *,
    path: Sequence[Pose] = (),
    failures: Sequence[Pose] = (),
    optimal: Sequence[Pose] = (),
    goal_types: Sequence[str] = (),
    title: str | None = None,
) -> Figure:
    """Build the map figure that `draw_map` saves, with its labels placed and its legend drawn.

    Args:
        world: The loaded kitchen.
        path: Poses the policy visited, in order.
        failures: Poses at which an action failed, marked with a cross.
        optimal: The planner's optimal path, for comparison.
        goal_types: Object types to highlight as goals.
        title: Figure title; the kitchen name if None.

    Returns:
        A figure on an Agg canvas. Its axes' texts are the furniture labels; nothing else in the
        axes is text.
    """
    c = world.client
    # A bare Figure rather than pyplot: nothing global to close, and no backend to switch.
    fig = Figure(figsize=(6, 6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    outline = world.manifest["outline"]
    ax.add_patch(Polygon(outline, closed=True, facecolor="#f4f1ea", edgecolor="#333333", linewidth=3))
    reach = world.reachable_cells()
    # One collection, not a patch per cell: adding hundreds of patches one by one took most of the time.
    ax.add_collection(PatchCollection([Rectangle((i * GRID - GRID / 2, j * GRID - GRID / 2), GRID, GRID)
                                       for i, j in reach], facecolor=REACHABLE_COLOUR, edgecolor="#b5d6b5",
                                      linewidth=0.3), autolim=False)
    goal_ids = {oid for t in goal_types for oid in world.object_ids(t)}
    labels: list[tuple[str, np.ndarray]] = []
    keep_clear: list[np.ndarray] = []
    outlined: set[str] = set()
    for body in world.manifest["bodies"]:
        uid = world.uid_of(body["id"])
        if world.held == body["id"]:
            continue
        lo, hi = pybullet.getAABB(uid, -1, physicsClientId=c)
        box = np.array([lo[0], lo[1], hi[0], hi[1]])
        obj = world.objects.get(body["id"])
        rgba = pybullet.getVisualShapeData(uid, physicsClientId=c)[0][7]
        small = body["kind"] == "object"
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], facecolor=rgba[:3],
                               edgecolor="#555555", linewidth=0.6, zorder=4 if small else 2, alpha=0.95))
        if body["id"] in goal_ids:
            ring = box + np.array([-GOAL_PAD, -GOAL_PAD, GOAL_PAD, GOAL_PAD])
            ax.add_patch(Rectangle((ring[0], ring[1]), ring[2] - ring[0], ring[3] - ring[1], facecolor="none",
                                   edgecolor=GOAL_COLOUR, linewidth=2.5, zorder=6, gid="goal",
                                   path_effects=GOAL_HALO))
            keep_clear.append(ring)
            outlined.add(body["id"])
        if obj is not None and obj.openable:
            dlo, dhi = pybullet.getAABB(uid, obj.door_joint, physicsClientId=c)
            ax.add_patch(Rectangle((dlo[0], dlo[1]), dhi[0] - dlo[0], dhi[1] - dlo[1], facecolor="#999999",
                                   edgecolor="#333333", linewidth=0.6, zorder=3))
        if small:
            keep_clear.append(box)
        else:
            labels.append((body["id"], box))
    for poses, colour, width in ((optimal, PLANNER_COLOUR, 3.0), (path, POLICY_COLOUR, 1.6)):
        if poses:
            xs = [p.i * GRID for p in poses]
            ys = [p.j * GRID for p in poses]
            ax.plot(xs, ys, color=colour, linewidth=width, alpha=0.8, zorder=7)
    for pose in failures:
        ax.plot(pose.i * GRID, pose.j * GRID, marker="x", color=FAILURE_COLOUR, markersize=8, mew=2, zorder=9)
    start = world.start_pose
    sx, sy = start.i * GRID, start.j * GRID
    fx, fy = HEADING_VECTORS[start.heading]
    ax.add_patch(Circle((sx, sy), 0.2, color=START_COLOUR, zorder=8))
    ax.arrow(sx, sy, fx * 0.3, fy * 0.3, width=0.04, color="white", zorder=9)
    keep_clear.append(np.array([sx - 0.3, sy - 0.3, sx + 0.3, sy + 0.3]))
    xs = [p[0] for p in outline]
    ys = [p[1] for p in outline]
    ax.set_xlim(min(xs) - 0.3, max(xs) + 0.3)
    ax.set_ylim(min(ys) - 0.3, max(ys) + 0.3)
    ax.set_aspect("equal")
    ax.set_title(title or f"{world.name}: {len(reach)} reachable cells", fontsize=10)
    ax.tick_params(labelsize=7)
    # A held goal object is not drawn, so the legend names only the goal types with an outline.
    shown = [t for t in dict.fromkeys(goal_types) if outlined.intersection(world.object_ids(t))]
    _legend(ax, path=bool(path), failures=bool(failures), optimal=bool(optimal), goal_types=shown)
    _place_labels(fig, ax, labels, keep_clear)
    return fig


def _legend(ax: Axes, *, path: bool, failures: bool, optimal: bool, goal_types: Sequence[str]) -> None:
    # Only what is drawn gets an entry: a legend naming a path that is not there would mislead.
    handles: list[Patch | Line2D] = [
        Patch(facecolor=REACHABLE_COLOUR, edgecolor="#b5d6b5", label="reachable cell"),
        Line2D([], [], linestyle="none", marker="o", markersize=8, color=START_COLOUR, label="start pose"),
    ]
    if goal_types:
        handles.append(Patch(facecolor="none", edgecolor=GOAL_COLOUR, linewidth=2.5, path_effects=GOAL_HALO,
                             label="goal: " + ", ".join(goal_types)))
    if optimal:
        handles.append(Line2D([], [], color=PLANNER_COLOUR, linewidth=3.0, alpha=0.8, label="planner's optimal path"))
    if path:
        handles.append(Line2D([], [], color=POLICY_COLOUR, linewidth=1.6, alpha=0.8, label="policy's path"))
    if failures:
        handles.append(Line2D([], [], linestyle="none", marker="x", markersize=8, mew=2, color=FAILURE_COLOUR,
                              label="failed action"))
    # Below the plot, so it never hides part of the kitchen; savefig's tight box takes it in.
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, fontsize=7,
              frameon=False, handlelength=1.8, columnspacing=1.2)


def _place_labels(fig: Figure, ax: Axes, labels: Sequence[tuple[str, np.ndarray]],
                  keep_clear: Sequence[np.ndarray]) -> None:
    """Place each body's label on or near it, inside the axes and clear of the labels placed before.

    Everything is in display pixels. A label's score is its distance from its body plus penalties
    for covering the start, a goal, an object or another body; among the spots that stay inside
    the axes and off earlier labels the lowest score wins, ties going to the earlier candidate.
    """
    ax.apply_aspect()
    renderer = fig.canvas.get_renderer()
    to_px = ax.transData.transform
    frame = ax.get_window_extent(renderer)
    inner = np.array([frame.x0, frame.y0, frame.x1, frame.y1]) + np.array([LABEL_GAP, LABEL_GAP, -LABEL_GAP,
                                                                             -LABEL_GAP])
    bodies = [np.concatenate([to_px(box[:2]), to_px(box[2:])]) for _, box in labels]
    clear = np.array([np.concatenate([to_px(box[:2]), to_px(box[2:])]) for box in keep_clear]).reshape(-1, 4)
    pad = LABEL_PAD * LABEL_SIZE * fig.dpi / 72
    placed = np.empty((0, 4))
    for k, (name, _) in enumerate(labels):
        text = ax.text(0, 0, name, fontsize=LABEL_SIZE, ha="center", va="center", zorder=10,
                       bbox={"boxstyle": f"square,pad={LABEL_PAD}", "facecolor": "white", "alpha": 0.75,
                             "linewidth": 0})
        extent = text.get_window_extent(renderer)
        half = np.array([extent.width / 2 + pad, extent.height / 2 + pad])
        body = bodies[k]
        centres = _candidates(body, half)
        boxes = np.concatenate([centres - half, centres + half], axis=1)
        inside = np.all((boxes[:, :2] >= inner[:2]) & (boxes[:, 2:] <= inner[2:]), axis=1)
        free = ~np.any(_overlap(boxes, placed + np.array([-LABEL_GAP, -LABEL_GAP, LABEL_GAP, LABEL_GAP])) > 0,
                       axis=1)
        area = 4 * half[0] * half[1]
        others = np.array([b for m, b in enumerate(bodies) if m != k]).reshape(-1, 4)
        score = (_gap(boxes, body) + 60 * _overlap(boxes, clear).sum(axis=1) / area
                 + 20 * np.minimum(_overlap(boxes, others).sum(axis=1) / area, 1.0))
        # An unplaceable label (none is, in the bundled kitchens) still goes somewhere: the best spot overall.
        allowed = inside & free if np.any(inside & free) else np.ones(len(boxes), dtype=bool)
        best = int(np.argmin(np.where(allowed, score, np.inf)))
        centre = centres[best]
        text.set_position(ax.transData.inverted().transform(centre))
        placed = np.vstack([placed, boxes[best]])
        if _gap(boxes[best:best + 1], body)[0] >= LEADER_GAP:
            _leader(ax, body, centre)


def _candidates(body: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Label centres on a grid of half a label height around the body, nearest to its centre first."""
    step = half[1]
    centre = (body[:2] + body[2:]) / 2
    reach_x = (body[2] - body[0]) / 2 + half[0] + LABEL_REACH * 2 * half[1]
    reach_y = (body[3] - body[1]) / 2 + half[1] + LABEL_REACH * 2 * half[1]
    dx = np.arange(-np.ceil(reach_x / step), np.ceil(reach_x / step) + 1) * step
    dy = np.arange(-np.ceil(reach_y / step), np.ceil(reach_y / step) + 1) * step
    grid = np.stack(np.meshgrid(dx, dy), axis=-1).reshape(-1, 2)
    # A stable sort on the distance keeps the grid's own order among ties, so the result is deterministic.
    order = np.argsort(np.hypot(grid[:, 0], grid[:, 1]), kind="stable")
    return centre + grid[order]


def _overlap(boxes: np.ndarray, others: np.ndarray) -> np.ndarray:
    """Overlap areas of each of `boxes` (N, 4) with each of `others` (M, 4), as (N, M)."""
    w = np.minimum(boxes[:, None, 2], others[None, :, 2]) - np.maximum(boxes[:, None, 0], others[None, :, 0])
    h = np.minimum(boxes[:, None, 3], others[None, :, 3]) - np.maximum(boxes[:, None, 1], others[None, :, 1])
    return np.clip(w, 0, None) * np.clip(h, 0, None)


def _gap(boxes: np.ndarray, body: np.ndarray) -> np.ndarray:
    """Distances from each of `boxes` (N, 4) to the box `body`, 0 where they touch or overlap."""
    dx = np.maximum(0, np.maximum(body[0] - boxes[:, 2], boxes[:, 0] - body[2]))
    dy = np.maximum(0, np.maximum(body[1] - boxes[:, 3], boxes[:, 1] - body[3]))
    return np.hypot(dx, dy)


def _leader(ax: Axes, body: np.ndarray, centre: np.ndarray) -> None:
    # From the body's nearest edge point to the label's centre; the label's own box hides the line's end.
    near = np.clip(centre, body[:2], body[2:])
    (x0, y0), (x1, y1) = ax.transData.inverted().transform(np.array([near, centre]))
    ax.plot([x0, x1], [y0, y1], color="#555555", linewidth=0.6, zorder=9.5)

