"""Top-down maps: labels stay inside the plot and apart, the legend names what is drawn, the goal has its own colour."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox

from kitchen_sim.core.vocabulary import TYPE_INFO
from kitchen_sim.media.maps import (
    FAILURE_COLOUR,
    GOAL_COLOUR,
    PLANNER_COLOUR,
    POLICY_COLOUR,
    START_COLOUR,
    draw_map,
    map_figure,
)
from kitchen_sim.planner.search import plan
from kitchen_sim.scenes import KITCHEN_NAMES
from kitchen_sim.sim.world import KitchenWorld

ROOT = Path(__file__).resolve().parents[1]
KITCHENS = [*KITCHEN_NAMES, str(ROOT / "examples" / "l_shaped_kitchen.toml")]


def _goal_types(world: KitchenWorld) -> list[str]:
    return [g["object"] for g in world.manifest["task"]]


@pytest.fixture(scope="module", params=KITCHENS, ids=lambda k: Path(k).stem)
def drawn(request: pytest.FixtureRequest):
    """Each kitchen drawn with every kind of mark: both paths, a failure, the goal."""
    world = KitchenWorld(request.param)
    poses = plan(request.param).poses
    fig = map_figure(world, optimal=poses, path=poses[: len(poses) // 2 + 1], failures=poses[1:2],
                     goal_types=_goal_types(world))
    fig.canvas.draw()
    yield world, fig
    world.close()


def _label_box(text, renderer) -> Bbox:
    # The white background box pads the glyphs, so the label is the union of both.
    return Bbox.union([text.get_window_extent(renderer), text.get_bbox_patch().get_window_extent(renderer)])


def test_every_piece_of_furniture_is_labelled_once(drawn) -> None:
    world, fig = drawn
    furniture = [b["id"] for b in world.manifest["bodies"] if b["kind"] != "object"]
    assert furniture
    assert [t.get_text() for t in fig.axes[0].texts] == furniture


def test_labels_lie_inside_the_plot_and_the_figure(drawn) -> None:
    _, fig = drawn
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    plot = ax.get_window_extent(renderer)
    for text in ax.texts:
        box = _label_box(text, renderer)
        for outer in (plot, fig.bbox):
            assert outer.x0 <= box.x0 and box.x1 <= outer.x1 and outer.y0 <= box.y0 and box.y1 <= outer.y1, (
                f"{text.get_text()!r} at {box.bounds} leaves {outer.bounds}")


def test_no_two_labels_overlap(drawn) -> None:
    _, fig = drawn
    renderer = fig.canvas.get_renderer()
    texts = fig.axes[0].texts
    boxes = [_label_box(t, renderer) for t in texts]
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            width = min(boxes[a].x1, boxes[b].x1) - max(boxes[a].x0, boxes[b].x0)
            height = min(boxes[a].y1, boxes[b].y1) - max(boxes[a].y0, boxes[b].y0)
            assert width <= 0 or height <= 0, f"{texts[a].get_text()!r} overlaps {texts[b].get_text()!r}"


def _legend_entries(fig: Figure) -> dict[str, object]:
    legend = fig.axes[0].get_legend()
    assert legend is not None
    return {text.get_text(): handle for text, handle in zip(legend.get_texts(), legend.legend_handles, strict=True)}


def test_the_legend_names_the_paths_and_markers_in_their_colours(drawn) -> None:
    world, fig = drawn
    entries = _legend_entries(fig)
    goal = "goal: " + ", ".join(_goal_types(world))
    assert list(entries) == ["reachable cell", "start pose", goal, "planner's optimal path", "policy's path",
                             "failed action"]
    assert to_rgb(entries["planner's optimal path"].get_color()) == to_rgb(PLANNER_COLOUR)
    assert to_rgb(entries["policy's path"].get_color()) == to_rgb(POLICY_COLOUR)
    assert to_rgb(entries["failed action"].get_color()) == to_rgb(FAILURE_COLOUR)
    assert entries["failed action"].get_marker() == "x"
    assert to_rgb(entries["start pose"].get_color()) == to_rgb(START_COLOUR)
    assert to_rgb(entries[goal].get_edgecolor()) == to_rgb(GOAL_COLOUR)
    # The drawn paths are the legend's colours.
    drawn_colours = {to_rgb(line.get_color()) for line in fig.axes[0].lines}
    assert {to_rgb(PLANNER_COLOUR), to_rgb(POLICY_COLOUR), to_rgb(FAILURE_COLOUR)} <= drawn_colours
    # Below the plot, hiding none of it.
    renderer = fig.canvas.get_renderer()
    assert fig.axes[0].get_legend().get_window_extent(renderer).y1 <= fig.axes[0].get_window_extent(renderer).y0


def test_the_legend_leaves_out_what_is_not_drawn(world_factory) -> None:
    world = world_factory("grab-apple")
    fig = map_figure(world, optimal=plan("grab-apple").poses)
    assert list(_legend_entries(fig)) == ["reachable cell", "start pose", "planner's optimal path"]


def test_a_held_goal_is_neither_outlined_nor_named() -> None:
    from kitchen_sim.env.kitchen_env import KitchenEnv

    env = KitchenEnv("fridge-apple")
    try:
        env.reset(seed=0)
        for action in plan("fridge-apple").actions:
            env.step(action)
        assert env.world.held is not None
        fig = map_figure(env.world, goal_types=["Fridge", "Apple"])
    finally:
        env.close()
    assert "goal: Fridge" in _legend_entries(fig)
    assert len([p for p in fig.axes[0].patches if p.get_gid() == "goal"]) == 1


def _lab(rgb: tuple[float, float, float]) -> np.ndarray:
    """CIELAB (D65) of an sRGB colour, where a distance of about 2.3 is just noticeable."""
    c = np.asarray(rgb, dtype=float)
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    xyz = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]) @ linear
    x, y, z = xyz / np.array([0.95047, 1.0, 1.08883])

    def f(t: float) -> float:
        return float(np.cbrt(t)) if t > 216 / 24389 else (24389 / 27 * t + 16) / 116

    return np.array([116 * f(y) - 16, 500 * (f(x) - f(y)), 200 * (f(y) - f(z))])


def _distance(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return float(np.linalg.norm(_lab(a) - _lab(b)))


def test_the_lab_distance_tells_red_from_red_and_from_purple() -> None:
    # The old goal outline on the apple: hardly different. The new one: far.
    assert _distance(to_rgb("#d62728"), (0.85, 0.1, 0.1)) < 10
    assert _distance(to_rgb(GOAL_COLOUR), (0.85, 0.1, 0.1)) > 40


def test_the_goal_outline_has_a_colour_no_drawn_body_has(drawn) -> None:
    _, fig = drawn
    patches = fig.axes[0].patches
    goals = [p for p in patches if p.get_gid() == "goal"]
    assert goals
    for goal in goals:
        assert to_rgb(goal.get_edgecolor()) == to_rgb(GOAL_COLOUR)
    fills = [tuple(p.get_facecolor()[:3]) for p in patches if p.get_gid() != "goal" and p.get_fill()]
    assert len(fills) > 5
    assert min(_distance(to_rgb(GOAL_COLOUR), fill) for fill in fills) > 40


def test_the_goal_colour_is_far_from_every_catalogue_colour_and_every_mark() -> None:
    colours = [info.rgba[:3] for info in TYPE_INFO.values()]
    colours += [to_rgb(c) for c in (PLANNER_COLOUR, POLICY_COLOUR, FAILURE_COLOUR, START_COLOUR)]
    assert min(_distance(to_rgb(GOAL_COLOUR), c) for c in colours) > 40


def test_the_png_is_deterministic(world_factory) -> None:
    world = world_factory("lights-off")
    poses = plan("lights-off").poses
    first = draw_map(world, optimal=poses, goal_types=["LightSwitch"])
    assert first.startswith(b"\x89PNG")
    assert draw_map(world, optimal=poses, goal_types=["LightSwitch"]) == first
