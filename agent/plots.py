"""The paper's Figures 2-5, one panel per kitchen, drawn from ``metrics.csv`` and ``eval.json``."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from agent.rundir import EVAL, METRICS, PLOTS
from kitchen_sim.core.files import write_bytes_atomically

FIGURES = ("fig2_rewards.png", "fig3_goals.png", "fig4_actions.png", "fig5_test.png")


def _moving_average(values: np.ndarray, window: int = 100) -> np.ndarray:
    """Mean over the last ``window`` values at each index (fewer at the start)."""
    sums = np.cumsum(np.insert(values, 0, 0.0))
    index = np.arange(1, len(values) + 1)
    start = np.maximum(index - window, 0)
    return (sums[index] - sums[start]) / (index - start)


def _read_metrics(run_dir: Path) -> dict[str, dict[str, np.ndarray]]:
    columns: dict[str, dict[str, list[float]]] = {}
    with open(run_dir / METRICS, newline="") as handle:
        for row in csv.DictReader(handle):
            k = columns.setdefault(row["kitchen"], {"episode": [], "return": [], "goals": [], "actions": []})
            for key in k:
                k[key].append(float(row[key]))
    return {name: {key: np.array(v) for key, v in cols.items()} for name, cols in columns.items()}


def write_plots(run_dir: str | os.PathLike[str]) -> list[Path]:
    """Draw the four figures into ``plots/``.

    Args:
        run_dir: A run directory with ``metrics.csv`` (and ``eval.json`` for Figure 5).

    Returns:
        The image files written.
    """
    # Imported here to defer matplotlib, which only the plots need.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    out = run_dir / PLOTS
    out.mkdir(parents=True, exist_ok=True)
    metrics = _read_metrics(run_dir)
    names = list(metrics)
    written = []
    panels = (("return", "reward per episode", True), ("goals", "cumulative goals completed", False),
              ("actions", "actions per episode", True))
    for filename, (key, title, average) in zip(FIGURES, panels, strict=False):
        fig, axes = plt.subplots(1, max(len(names), 1), figsize=(4 * max(len(names), 1), 3.2), squeeze=False)
        for ax, name in zip(axes[0], names, strict=False):
            data = metrics[name]
            ax.plot(data["episode"], data[key], lw=0.6, alpha=0.6, label=key)
            if average:
                ax.plot(data["episode"], _moving_average(data[key]), lw=1.5, label="average of last 100")
            ax.set_title(name)
            ax.set_xlabel("episode")
            ax.legend(fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
        _save(fig, out / filename)
        plt.close(fig)
        written.append(out / filename)
    if (run_dir / EVAL).is_file():
        rows = json.loads((run_dir / EVAL).read_text())["kitchens"]
        fig, ax = plt.subplots(figsize=(1.6 * len(rows) + 2, 3.2))
        x = np.arange(len(rows))
        for offset, key, label in ((-0.27, "actions", "test actions"), (0.0, "fails", "fails"),
                                   (0.27, "optimal_actions", "optimal (planner)")):
            ax.bar(x + offset, [r[key] for r in rows], width=0.27, label=label)
        ax.set_xticks(x, [r["name"] for r in rows], fontsize=8)
        ax.set_title("greedy test episode against the optimal plan")
        ax.legend(fontsize=7)
        fig.tight_layout()
        _save(fig, out / FIGURES[3])
        plt.close(fig)
        written.append(out / FIGURES[3])
    return written


def _save(fig: Any, path: Path) -> None:
    """Write a figure as PNG atomically, so an interrupted run keeps the plot it had."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    write_bytes_atomically(path, buffer.getvalue())
