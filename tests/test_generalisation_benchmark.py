"""The generalisation benchmark's summary: outcomes and intervals by family, on made-up rows."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import generalisation  # noqa: E402


def _row(name: str, success: bool, completed: bool, fails: int, ratio: float) -> dict:
    return {"name": name, "success": success, "completed": completed, "actions": 100 if not completed else 8,
            "fails": fails, "optimal_actions": 6, "optimal_ratio": ratio}


def test_outcomes_and_family_summaries() -> None:
    rows = [_row("a", True, True, 0, 0.75), _row("b", False, True, 2, 0.0), _row("c", False, False, 0, 0.0),
            _row("d", False, False, 3, 0.0)]
    assert [generalisation.outcome(r) for r in rows] == list(generalisation.OUTCOMES)
    families = {"/x/a.toml": "close", "/x/b.toml": "close", "/x/c.toml": "medium", "/x/d.toml": "medium"}
    summary = generalisation.summarise(rows, families, seed=0)
    assert summary["close"]["kitchens"] == 2 and summary["all"]["kitchens"] == 4
    assert summary["close"]["success"][0] == 0.5 and summary["medium"]["success"] == (0.0, 0.0, 0.0)
    assert summary["close"]["optimal_ratio"][0] == 0.375
    assert summary["medium"]["outcomes"] == {"success": 0, "completed with fails": 0, "ran out, 0 fails": 1,
                                             "ran out, with fails": 1}
    low, high = summary["all"]["success"][1:]
    assert 0.0 <= low <= 0.25 <= high <= 1.0
    # Seeded: the same rows give the same intervals.
    assert generalisation.summarise(rows, families, seed=0) == summary
