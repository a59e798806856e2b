"""Top-down maps of a kitchen: furniture, reachable cells, the start pose, the goal, and paths.

Footprints are read from PyBullet's bounding boxes of the loaded bodies, so the map shows the
scene the physics sees.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon, Rectangle  # noqa: E402

from kitchen_sim.bullet import pybullet  # noqa: E402
from kitchen_sim.visibility import HEADING_VECTORS  # noqa: E402
from kitchen_sim.world import KitchenWorld, Pose  # noqa: E402

GRID = 0.25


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
        path: Poses visited, in order.
        failures: Poses at which an action failed, marked with a cross.
        optimal: The planner's optimal path, for comparison.
        goal_types: Object types to highlight as goals.
        title: Figure title; the kitchen name if None.

    Returns:
        The PNG bytes.
    """
    c = world.client
    fig, ax = plt.subplots(figsize=(6, 6), dpi=100)
    outline = world.manifest["outline"]
    ax.add_patch(Polygon(outline, closed=True, facecolor="#f4f1ea", edgecolor="#333333", linewidth=3))
    reach = world.reachable_cells()
    for i, j in reach:
        ax.add_patch(Rectangle((i * GRID - GRID / 2, j * GRID - GRID / 2), GRID, GRID, facecolor="#cfe8cf",
                               edgecolor="#b5d6b5", linewidth=0.3))
    goal_ids = {oid for t in goal_types for oid in world.object_ids(t)}
    for body in world.manifest["bodies"]:
        uid = world._uid_of(body["id"])
        if world.held == body["id"]:
            continue
        lo, hi = pybullet.getAABB(uid, -1, physicsClientId=c)
        obj = world.objects.get(body["id"])
        rgba = pybullet.getVisualShapeData(uid, physicsClientId=c)[0][7]
        small = body["kind"] == "object"
        edge = "#d62728" if body["id"] in goal_ids else "#555555"
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], facecolor=rgba[:3],
                               edgecolor=edge, linewidth=2.5 if body["id"] in goal_ids else 0.6,
                               zorder=4 if small else 2, alpha=0.95))
        if obj is not None and obj.openable:
            dlo, dhi = pybullet.getAABB(uid, obj.door_joint, physicsClientId=c)
            ax.add_patch(Rectangle((dlo[0], dlo[1]), dhi[0] - dlo[0], dhi[1] - dlo[1], facecolor="#999999",
                                   edgecolor="#333333", linewidth=0.6, zorder=3))
        if not small:
            ax.text((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, body["id"], fontsize=5, ha="center", va="center",
                    zorder=5)
    for poses, colour, width in ((optimal, "#1f77b4", 3.0), (path, "#ff7f0e", 1.6)):
        if poses:
            xs = [p.i * GRID for p in poses]
            ys = [p.j * GRID for p in poses]
            ax.plot(xs, ys, color=colour, linewidth=width, alpha=0.8, zorder=6)
    for pose in failures:
        ax.plot(pose.i * GRID, pose.j * GRID, marker="x", color="#d62728", markersize=9, mew=2.5, zorder=8)
    start = world.start_pose
    fx, fy = HEADING_VECTORS[start.heading]
    ax.add_patch(plt.Circle((start.i * GRID, start.j * GRID), 0.2, color="#2060c0", zorder=7))
    ax.arrow(start.i * GRID, start.j * GRID, fx * 0.3, fy * 0.3, width=0.04, color="white", zorder=8)
    xs = [p[0] for p in outline]
    ys = [p[1] for p in outline]
    ax.set_xlim(min(xs) - 0.3, max(xs) + 0.3)
    ax.set_ylim(min(ys) - 0.3, max(ys) + 0.3)
    ax.set_aspect("equal")
    ax.set_title(title or f"{world.name}: {len(reach)} reachable cells", fontsize=10)
    ax.tick_params(labelsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    data = buf.getvalue()
    if out is not None:
        from kitchen_sim.files import write_bytes_atomically

        write_bytes_atomically(Path(out), data)
    return data
