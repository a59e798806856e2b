"""The continual benchmark's sweeps, its table from made-up runs, and its bootstrap (the training is the engine's)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from agent.adaptation import scratch_config
from agent.config import STRATEGIES
from agent.continual_metrics import transfer_metrics
from agent.sweep.spec import trial_config, trials
from kitchen_sim.scenes import KITCHEN_NAMES

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import continual  # noqa: E402

TWO = ("grab-apple", "coffee-on")
OPTIMUM = 3
"""Both kitchens' optimal plan length."""


def _by_label(chosen):
    return {g.label: g for g in chosen}


def test_the_groups_are_the_issues_grid_of_command_line_runs():
    chosen = continual.groups(KITCHEN_NAMES, range(5), 0, STRATEGIES, None)
    assert [g.label for g in chosen] == [f"{s}{r}" for s in STRATEGIES for r in ("", " reversed")] + [
        "multitask", "from scratch"]
    by = _by_label(chosen)
    for strategy in STRATEGIES:
        forward = [t.config for t in trials(by[strategy].spec)]
        assert forward == [trial_config("sequential", KITCHEN_NAMES, s, {"strategy": strategy}) for s in range(5)]
        (back,) = [t.config for t in trials(by[f"{strategy} reversed"].spec)]
        assert back == trial_config("sequential", KITCHEN_NAMES[::-1], 0, {"strategy": strategy})
        assert back.kitchens[0] == "fridge-apple"
    assert [t.config for t in trials(by["multitask"].spec)] == [
        trial_config("multitask", KITCHEN_NAMES, s, {}) for s in range(5)]
    # Each kitchen and seed's from-scratch run is the one an adaptation run trains for its FT.
    scratch = {(t.config.kitchens, t.config.seed): t.config for t in trials(by["from scratch"].spec)}
    assert scratch == {((k,), s): scratch_config(trial_config("sequential", KITCHEN_NAMES, s, {}), k)
                       for k in KITCHEN_NAMES for s in range(5)}
    assert {c.obs_mode for c in scratch.values()} == {"goal"} and {c.restarts for c in scratch.values()} == {0}
    # The reversed order's seed gets its from-scratch runs too.
    assert {t.config.seed for t in trials(_by_label(continual.groups(TWO, (0, 1), 7, ("replay",), 40))[
        "from scratch"].spec)} == {0, 1, 7}


def test_episodes_reach_every_run_and_each_spec_has_a_directory_of_its_own(tmp_path):
    plain = continual.groups(TWO, (0, 1), 1, ("replay",), None)
    short = continual.groups(TWO, (0, 1), 1, ("replay",), 40)
    assert {t.config.episodes for g in short for t in trials(g.spec)} == {40}
    assert {t.config.seed for t in trials(_by_label(short)["replay reversed"].spec)} == {1}
    dirs = [continual.sweep_dir(tmp_path, g) for g in plain + short]
    assert len(set(dirs)) == len(dirs)
    assert continual.sweep_dir(tmp_path, continual.groups(TWO, (0, 1), 1, ("replay",), 40)[0]) == dirs[len(plain)]
    assert dirs[0].parent == dirs[len(plain)].parent == tmp_path / "replay"  # --report joins them


def _final_rows(success_row, ratio_row):
    return [{"name": name, "success": bool(s), "actions": round(OPTIMUM / r) if r else 30, "fails": 0,
             "optimal_actions": OPTIMUM} for name, s, r in zip(TWO, success_row, ratio_row, strict=True)]


def _write_trial(out: Path, trial, *, clocks, steps, continual_doc=None, final=None, to_optimal=None):
    """A finished run's files, made up: config.json, eval.json, metrics.csv (and continual.json).

    ``to_optimal``: each kitchen's episodes to optimal in eval.json's training record (None: 9, its episodes).
    """
    run = out / "trials" / trial.id
    run.mkdir(parents=True)
    names = [Path(k).stem for k in trial.config.kitchens]
    (run / "config.json").write_text(json.dumps(trial.config.to_json()))
    rows = {r["name"]: r for r in final}
    (run / "eval.json").write_text(json.dumps({
        "kitchens": [rows[n] for n in names],
        "training": [{"name": n, "episodes": 9, "episodes_to_optimal": e, "wall_clock_s": c}
                     for n, c, e in zip(names, clocks, to_optimal or [None] * len(names), strict=True)]}))
    (run / "metrics.csv").write_text("kitchen,episode,actions\n" + "".join(
        f"{n},1,{s}\n" for n, s in zip(names, steps, strict=True)))
    if continual_doc is not None:
        (run / "continual.json").write_text(json.dumps(continual_doc))


def _continual_doc(success, ratio, fraction, phases=TWO):
    doc = {"complete": True, "loss_raised": {"fraction": fraction}, "phases": list(phases),
           "evaluations": {"phases": [_final_rows(s, r) for s, r in zip(success, ratio, strict=True)]}}
    for name, matrix in (("success", success), ("optimal_ratio", ratio)):
        doc[name] = {"R": matrix, **transfer_metrics(matrix, [0, 1], [0.0, 0.0])}
    return doc


@pytest.fixture
def made_up(tmp_path):
    """Runs with known scores: finetune forgets on seed 0, replay never; replay's seed 1 ends one action over."""
    chosen = continual.groups(TWO, (0, 1), 0, ("finetune", "replay"), 40)
    by = _by_label(chosen)
    runs = {"finetune": [([[1, 0], [0, 1]], [[1, 0], [0, 1]], 0.5), ([[1, 0], [1, 1]], [[1, 0], [1, 1]], 0.3)],
            "replay": [([[1, 0], [1, 1]], [[1, 0], [1, 1]], None), ([[1, 0], [1, 1]], [[1, 0], [1, 0.75]], None)],
            "finetune reversed": [([[1, 0], [0, 1]], [[1, 0], [0, 1]], 0.2)]}
    for label, docs in runs.items():
        out = continual.sweep_dir(tmp_path, by[label])
        for trial, (success, ratio, fraction) in zip(trials(by[label].spec), docs, strict=True):
            doc = _continual_doc(success, ratio, fraction, [Path(k).stem for k in trial.config.kitchens])
            # coffee-on's phase needed 4 episodes (finetune seed 0 counts 6).
            _write_trial(out, trial, clocks=[5.0, 7.0], steps=[100 * (1 + trial.config.seed), 50],
                         continual_doc=doc, final=doc["evaluations"]["phases"][-1],
                         to_optimal=[None, 6 if (label, trial.config.seed) == ("finetune", 0) else 4])
    out = continual.sweep_dir(tmp_path, by["multitask"])
    for trial in trials(by["multitask"].spec):
        _write_trial(out, trial, clocks=[5.0, 7.0], steps=[300, 300], final=_final_rows([1, 1], [1, 1]))
    # From scratch, coffee-on needs 8 episodes on seed 0 and is never optimal on seed 1 (charged 40).
    out = continual.sweep_dir(tmp_path, by["from scratch"])
    for trial in trials(by["from scratch"].spec):
        (name,) = trial.config.kitchens
        never = (name, trial.config.seed) == ("coffee-on", 1)
        rows = [r for r in _final_rows([not never] * 2, [1, 1]) if r["name"] == name]
        _write_trial(out, trial, clocks=[3.0], steps=[80], final=rows, to_optimal=[8])
    return (chosen, *continual.collect(chosen, tmp_path))


def test_the_table_averages_each_runs_continual_json_over_seeds(made_up):
    chosen, summaries, wanted, unfinished = made_up
    finetune, replay = summaries["finetune"], summaries["replay"]
    assert finetune["seeds"] == [0, 1] and summaries["finetune reversed"]["seeds"] == [0]
    assert {m: finetune["success"][m]["mean"] for m in continual.METRICS} == {"P": 0.75, "F": 0.25, "BWT": -0.5,
                                                                              "FWT": 0.0}
    # Two seeds of F 0.5 and 0: resampled means are 0, 0.25 or 0.5, so the 90 % interval spans [0, 0.5].
    assert (finetune["success"]["F"]["low"], finetune["success"]["F"]["high"]) == (0.0, 0.5)
    assert replay["success"]["F"] == {"mean": 0.0, "low": 0.0, "high": 0.0, "n": 2}
    assert replay["optimal_ratio"]["P"]["mean"] == pytest.approx(0.9375)
    assert finetune["optimal"]["mean"] == replay["optimal"]["mean"] == 0.75
    assert finetune["loss_raised"]["mean"] == pytest.approx(0.4) and replay["loss_raised"] is None
    # FT of coffee-on's phase: seed 0 1 - 6/8 (finetune) or 1 - 4/8 (replay); seed 1 1 - 4/40, but
    # replay's phase ended one action over: charged the budget as its from-scratch run is, 1 - 40/40.
    assert finetune["FT"]["mean"] == pytest.approx((0.25 + 0.9) / 2)
    assert replay["FT"]["mean"] == pytest.approx((0.5 + 0.0) / 2)
    # Reversed, grab-apple's phase ended unsolved: 1 - 40/8.
    assert summaries["finetune reversed"]["FT"]["mean"] == pytest.approx(1 - 40 / 8)
    assert summaries["multitask"]["FT"] is None and summaries["from scratch"]["runs"] == 4
    # Sequential phases add their clocks; multitask's kitchens share one.
    assert finetune["wall_clock_s"] == {"mean": 12.0, "total": 24.0}
    assert summaries["multitask"]["wall_clock_s"] == {"mean": 7.0, "total": 14.0}
    assert finetune["env_steps"]["mean"] == 200
    multitask = summaries["multitask"]
    assert multitask["success"]["P"]["mean"] == multitask["optimal"]["mean"] == 1.0
    assert multitask["success"]["F"] is None
    assert unfinished == [t.id for t in trials(_by_label(chosen)["replay reversed"].spec)]

    text = continual.report(chosen, summaries, wanted, unfinished, ("finetune", "replay"))
    assert "| finetune reversed | 0 (1/1) | 0.50 | 0.50 | -1.00 | 0.00 | -4.00 | 0.50 | 0.20 | 150 | 12 s (12 s) |" \
        in text
    assert "| replay reversed | - (0/1) | - | - | - | - | - | - | - | - | - |" in text
    assert "| multitask | 0,1 (2/2) | 1.00 [1.00, 1.00] | - | - | - | - | 1.00 [1.00, 1.00] | - | 600 | 7 s (14 s) |" \
        in text
    assert "| replay | 0,1 (2/2) | 0.94 [0.88, 1.00] | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] | 0.00 [0.00, 0.00] |\n" \
        in text
    # A tie on optimal at end goes to less forgetting: replay.
    assert "Best strategy: **replay**, optimal at end on 75% of kitchen x seed pairs against multitask's 100%: " \
           "-25 points" in text
    assert f"Not finished, not counted: {unfinished[0]}." in text


def test_the_bootstrap_is_seeded_and_leaves_numpys_global_generator_alone():
    values = [0.1, 0.5, 0.9, 0.3, 0.7]
    np.random.seed(1)
    state = np.random.get_state()
    first = continual.bootstrap_interval(values)
    assert all(np.array_equal(a, b) for a, b in zip(np.random.get_state(), state, strict=True))
    np.random.seed(2)
    assert continual.bootstrap_interval(values) == first
    assert first["mean"] == pytest.approx(0.5)
    assert min(values) < first["low"] < first["mean"] < first["high"] < max(values)
    assert continual.bootstrap_interval([0.5, 0.5, 0.5]) == {"mean": 0.5, "low": 0.5, "high": 0.5, "n": 3}


@pytest.mark.parametrize("flags, message", [
    (["--seeds", "2-x"], "--seeds: expected seeds as 'A-B'"),
    (["--strategies", "finetune,sgd"], "--strategies: expected distinct ones of"),
    (["--kitchens", "grab-apple"], "--kitchens: a sequence needs at least two kitchens"),
    (["--kitchens", "grab-apple,nowhere"], "--kitchens: unknown kitchen 'nowhere'"),
    (["--episodes", "0"], "--episodes: must be positive"),
    (["--jobs", "0"], "--jobs: must be positive"),
])
def test_bad_flags_exit_2_with_one_line_before_anything_is_written(tmp_path, monkeypatch, capsys, flags, message):
    monkeypatch.setattr(sys, "argv", ["continual.py", *flags, "--out", str(tmp_path / "out")])
    with pytest.raises(SystemExit) as exit_:
        continual.main()
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()
