"""The sequential protocol's figures, drawn from ``continual.json`` into ``plots/``.

``continual_matrix.png``: the performance matrices R as heat-maps (rows: the untrained network, an
adaptation run's starting network, then each phase; columns: kitchens), success beside the
optimal-action ratio. ``continual_curves.png``: one curve per kitchen of each score across the
sequence, its own phases marked.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

from agent.rundir import CONTINUAL, PLOTS
from kitchen_sim.core.files import write_bytes_atomically

CONTINUAL_FIGURES = ("continual_matrix.png", "continual_curves.png")
SCORE_TITLES = {"success": "success (0 fails)", "optimal_ratio": "optimal-action ratio"}


def phase_labels(doc: dict[str, Any]) -> list[str]:
    """Return the matrices' row labels: ``untrained``, ``before`` (adaptation), then ``<phase number> <kitchen>``."""
    first = ["untrained", "before"] if "before" in doc["success"] else ["untrained"]
    return first + [f"{i} {name}" for i, name in enumerate(doc["phases"], 1)]


def score_rows(doc: dict[str, Any], score: str) -> list[list[float]]:
    """Return the rows `phase_labels` names, of one score."""
    block = doc[score]
    return [block["baseline"], *([block["before"]] if "before" in block else []), *block["R"]]


def write_continual_plots(run_dir: str | os.PathLike[str]) -> list[Path]:
    """Draw the matrices and the per-kitchen curves of a sequential run into ``plots/``.

    Args:
        run_dir: A sequential run directory with ``continual.json``.

    Returns:
        The image files written.
    """
    # Imported here to defer matplotlib, which only the plots need.
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    doc = json.loads((run_dir / CONTINUAL).read_text())
    names, labels = doc["kitchens"], phase_labels(doc)
    out = run_dir / PLOTS
    written = []
    fig, axes = plt.subplots(1, 2, figsize=(2 * (1.2 * len(names) + 3), 0.45 * len(labels) + 2), squeeze=False)
    for ax, (score, title) in zip(axes[0], SCORE_TITLES.items(), strict=True):
        rows = score_rows(doc, score)
        ax.imshow(rows, vmin=0.0, vmax=1.0, cmap="viridis", aspect="auto")
        for i, row in enumerate(rows):
            for j, value in enumerate(row):
                ax.text(j, i, f"{value:.2f}", ha="center", va="center", fontsize=7,
                        color="black" if value > 0.5 else "white")
        ax.set_xticks(range(len(names)), names, fontsize=7, rotation=30)
        ax.set_yticks(range(len(labels)), labels, fontsize=7)
        ax.set_title(title, fontsize=9)
    fig.suptitle(f"R[after phase][kitchen], strategy {doc['strategy']}")
    fig.tight_layout()
    written.append(_save(fig, out / CONTINUAL_FIGURES[0]))
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), squeeze=False)
    for ax, (score, title) in zip(axes[0], SCORE_TITLES.items(), strict=True):
        rows = score_rows(doc, score)
        for j, name in enumerate(names):
            line, = ax.plot(range(len(rows)), [row[j] for row in rows], marker=".", lw=1.2, label=name)
            own = [i for i, phase in enumerate(doc["phases"], len(rows) - len(doc["phases"])) if phase == name]
            ax.plot(own, [rows[i][j] for i in own], "o", mfc="none", ms=9, color=line.get_color())
        ax.set_xticks(range(len(labels)), labels, fontsize=6, rotation=30)
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{title} (circled: the kitchen's own phase)", fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    written.append(_save(fig, out / CONTINUAL_FIGURES[1]))
    plt.close(fig)
    return written


def _save(fig: Any, path: Path) -> Path:
    """Write a figure as PNG atomically, so an interrupted run keeps the plot it had."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    return write_bytes_atomically(path, buffer.getvalue())
