"""The robustness benchmark's settings and verdicts (the training itself is what the benchmark runs)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from agent.config import TUNED, TrainConfig

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import robustness  # noqa: E402


def test_the_default_setting_is_the_command_lines_own_config():
    config = robustness.config_for("default", "grab-apple", 2)
    assert config == TrainConfig(**{**TUNED, "kitchens": ("grab-apple",), "seed": 2, "until_optimal": True})


def test_changed_fields_may_hold_commas_and_previous_keeps_the_old_defaults():
    config = robustness.config_for("default+hidden=[128,128],n_step=6", "grab-apple", 0)
    assert config.hidden == (128, 128) and config.n_step == 6 and config.lr == TUNED["lr"]
    # The digest `kitchen-sim train --kitchens grab-apple --seed 0` had at commit ab7d6c8, before
    # issue #18: "previous" must stay that config whatever the defaults become.
    assert robustness.config_for("previous", "grab-apple", 0).digest() == "49be1864b7495cb5"
    with pytest.raises(ValueError, match="--settings"):
        robustness.config_for("tuned", "grab-apple", 0)
    with pytest.raises(ValueError, match="n_step: 'abc' is not a JSON value"):
        robustness.config_for("default+n_step=abc", "grab-apple", 0)


def _row(kitchen, seed, actions, optimum, success=True, wall=10.0):
    return {"setting": "default", "kitchen": kitchen, "seed": seed, "success": success,
            "optimal": success and actions == optimum, "actions": actions, "fails": 0, "optimal_actions": optimum,
            "episodes": 10, "restarts": 0, "stopped_by": "optimal", "env_steps": 100, "train_s": wall,
            "wall_clock_s": wall}


def test_the_report_counts_optimal_runs_unsolved_runs_and_the_worst_excess_by_family():
    meta = {"a": {"name": "a", "family": "close"}, "b": {"name": "b", "family": "three-step"}}
    rows = [_row("a", 0, 3, 3), _row("a", 1, 3, 3), _row("b", 0, 20, 18), _row("b", 1, 100, 18, success=False,
                                                                                 wall=700.0)]
    s = robustness.summary(rows)
    assert (s["optimal"], s["unsolved"], s["worst_excess"], s["max_s"]) == (0.5, 1, float("inf"), 700.0)
    text = robustness.report(rows, meta)
    assert "| close | 2 | 100% | 0 | +0 |" in text
    assert "| three-step | 2 | 0% | 1 | - |" in text
    assert "optimal in 50.0% of runs" in text and "b s0 (20/18)" in text and "b s1 (never)" in text


def test_recorded_rows_leave_out_a_cut_off_last_line_and_previous_rows_get_their_digest(tmp_path):
    results = tmp_path / "results.jsonl"
    row = _row("grab-apple", 0, 3, 3)
    old = {**row, "setting": "previous"}  # written before rows carried a digest
    results.write_text(json.dumps({**row, "digest": "abc"}) + "\n" + json.dumps(old) + "\n" + '{"setting": "de')
    rows = robustness.read_rows(results)
    assert [r["digest"] for r in rows] == ["abc", robustness.config_for("previous", "grab-apple", 0).digest()]
    assert results.read_text().endswith("\n") and len(results.read_text().splitlines()) == 2  # fragment gone
    results.write_text('{"cut\n' + json.dumps(old) + "\n")
    with pytest.raises(ValueError, match="line 1"):
        robustness.read_rows(results)
