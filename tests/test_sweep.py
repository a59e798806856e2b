"""Sweeps: the spec, its trials, the statistics, and real sweeps on a local Ray through the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from agent.config import TrainConfig
from agent.sweep import spec as sweep_spec
from agent.sweep.spec import SweepSpecError, build_spec, load_spec, parse_seeds, setting, trial_id, trials
from agent.sweep.summary import iqm_interval, success_interval
from agent.sweep.trial import PENALTY_S, run_metrics, run_trial
from kitchen_sim.cli import build_parser, main

_SEARCH = '[grid]\nseeds = "0"\n[search]\ntrials = 4\nmetric = "episodes_to_optimal"\n'


def _toml(tmp_path, text):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


def test_seeds_parse_as_ranges_lists_and_refuse_repeats():
    assert parse_seeds("0-3") == (0, 1, 2, 3)
    assert parse_seeds("0,2,5-6") == (0, 2, 5, 6)
    assert parse_seeds([4, 1]) == (4, 1)
    for bad in ("a-b", "0,0", [-1], [True], "", 1.5):
        with pytest.raises(SweepSpecError, match="--seeds"):
            parse_seeds(bad)


def test_a_trial_is_the_config_kitchen_sim_train_builds():
    from agent.cli import config_from_args

    spec = build_spec(seeds="0-1", protocols=["per-kitchen", "multitask"], kitchens=["grab-apple,lights-off"])
    got = {t.config.digest() for t in trials(spec)}
    want = set()
    for protocol in ("per-kitchen", "multitask"):
        for seed in ("0", "1"):
            kitchens = ["grab-apple", "lights-off"] if protocol == "per-kitchen" else ["grab-apple,lights-off"]
            for k in kitchens:
                args = build_parser().parse_args(["train", "--protocol", protocol, "--kitchens", k, "--seed", seed])
                want.add(config_from_args(args).digest())
    # Per-kitchen: one trial per kitchen and seed; multitask: the kitchens together, per seed.
    assert got == want and len(got) == 6
    # The digest `kitchen-sim train --kitchens grab-apple --seed 0` has had since before issue #18.
    assert trial_id(trials(build_spec(seeds=[0], kitchens=["grab-apple"]))[0].config).endswith("-49be1864b749")


def test_a_distill_trial_has_the_command_lines_distill_defaults_and_its_setting_names_the_strategy_alone():
    from dataclasses import replace

    from agent.cli import config_from_args

    kitchens = "grab-apple,coffee-on"
    (trial,) = trials(build_spec(seeds=[0], protocols=["sequential"], kitchens=[kitchens],
                                 fields={"strategy": ["distill"]}))
    args = build_parser().parse_args(["train", "--protocol", "sequential", "--kitchens", kitchens, "--seed", "0",
                                      "--strategy", "distill"])
    assert trial.config.digest() == config_from_args(args).digest() and trial.config.restarts == 2
    # The strategy's own default restarts are no setting; turning them off is one.
    assert setting(trial.config) == 'strategy="distill"'
    assert setting(replace(trial.config, restarts=0)) == 'restarts=0 strategy="distill"'


def test_grid_fields_multiply_and_name_the_setting(tmp_path):
    path = _toml(tmp_path, '[grid]\nseeds = "0-2"\nkitchens = ["grab-apple"]\nlr = [1e-3, 5e-4]\n'
                           'hidden = [[64, 64], [128, 128]]\n')
    spec = load_spec(path)
    expanded = trials(spec)
    assert len(expanded) == 3 * 2 * 2 and len({t.id for t in expanded}) == 12
    labels = {setting(t.config) for t in expanded}
    # lr 1e-3 and 64-64 are the command line's defaults: that setting is "default".
    assert labels == {"default", "lr=0.0005", "hidden=[128, 128]", "hidden=[128, 128] lr=0.0005"}
    assert sweep_spec.SweepSpec.from_json(spec.to_json()) == spec


@pytest.mark.parametrize(("text", "match"), [
    ("[grid\nseeds = 1", "not valid TOML"),
    ('[grid]\nseeds = "0-1"\nlearning_rate = [0.1]', "grid.learning_rate: not a TrainConfig field"),
    ('[grid]\nseeds = "0-1"\nlr = []', "grid.lr: expected a non-empty list"),
    ('[grid]\nseeds = "0-1"\nlr = 0.1', "grid.lr: expected a non-empty list"),
    ('[grid]\nseeds = "0-1"\nlr = [-1.0]', "grid.lr: must be positive"),
    ('[grid]\nseeds = []', "grid.seeds: no seeds"),
    ('[grid]\nseeds = "0-1"\nkitchens = []', "grid.kitchens: expected a non-empty list"),
    ('[grid]\nseeds = "0-1"\nkitchens = ["no-such-kitchen"]', "grid.kitchens: .*no-such-kitchen"),
    ('[grid]\nseeds = "0-1"\nprotocols = ["robust"]', "grid.protocols: 'robust'"),
    ('[grid]\nseeds = "0-1"\nseed = [3]', "grid.seed: set by the grid"),
    ('[grids]\nseeds = "0-1"', "unknown table"),
    ('[grid]\nseeds = "0"\n[search]\ntrials = 4\nmetric = "speed"', "search.metric: 'speed'"),
    ('[grid]\nseeds = "0-1"\n[search]\ntrials = 4\nmetric = "episodes_to_optimal"', "one protocol and one seed"),
    ('[grid]\nseeds = "0"\n[search]\ntrials = 4\nmetric = "episodes_to_optimal"\nspace.lr = { uniform = [1, 0] }',
     "search.space.lr: uniform needs"),
    (_SEARCH + 'space.learning_rate = { uniform = [0.1, 0.2] }', "search.space.learning_rate: not a TrainConfig"),
    (_SEARCH + 'space.seed = { randint = [0, 9] }', "search.space.seed: not a TrainConfig field a search"),
    (_SEARCH + 'space.n_step = { uniform = [1, 5] }', "search.space.n_step: an integer field"),
    (_SEARCH + 'space.n_step = { choice = [1, 0] }', "search.space.n_step: 0: n_step: must be positive"),
    (_SEARCH + 'space.tau = { uniform = [0.001, 2.0] }', "search.space.tau: 2.0: tau: must lie in"),
    ('[grid]\nseeds = "0"\nplateau = [100, 300]\n[search]\ntrials = 4\nmetric = "episodes_to_optimal"',
     "grid.plateau: a search takes one value"),
])
def test_a_malformed_sweep_names_the_file_and_key(tmp_path, text, match):
    path = _toml(tmp_path, text)
    with pytest.raises(SweepSpecError, match=match) as err:
        load_spec(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_bad_sweeps_exit_2_in_one_line_before_anything_is_written(tmp_path, capsys):
    bad = _toml(tmp_path, '[grid]\nseeds = "0-1"\nnot_a_field = [1]\n')
    out = tmp_path / "sweep"
    for argv in (["sweep", str(bad), "--out", str(out)],
                 ["sweep", "--seeds", "0-1", "--kitchens", "nowhere", "--out", str(out)],
                 ["sweep", "--seeds", "x", "--out", str(out)],
                 ["sweep", "--seeds", "0", "--out", str(out), "--cpus-per-trial", "0"],
                 ["sweep", str(bad), "--seeds", "0", "--out", str(out)],
                 ["sweep", "--seeds", "0", "--out", str(out), "--search", "optuna"],
                 ["sweep", "--seeds", "0"],
                 ["sweep", "--report", str(tmp_path)]):
        capsys.readouterr()
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error" in err, (argv, err)
    assert not out.exists()


def test_a_missing_extra_is_one_line_naming_what_to_install(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a))
    assert main(["sweep", "--seeds", "0", "--kitchens", "grab-apple", "--out", "/tmp/unused-sweep"]) == 2
    err = capsys.readouterr().err
    assert "needs Ray" in err and "pip install 'kitchen-sim[sweep]'" in err and err.count("\n") == 1


def test_the_simulator_and_plain_training_never_import_ray():
    code = ("import sys, kitchen_sim.cli, agent.cli, agent.train, agent.sweep.spec, agent.sweep.trial; "
            "from kitchen_sim.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('ray', 'optuna', 'rliable') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_run_metrics_charge_a_kitchen_not_optimal_its_whole_budget():
    config = TrainConfig(kitchens=("grab-apple", "lights-off"), episodes=100, restarts=2, until_optimal=True)
    records = [{"optimal": True, "episodes": 40, "episodes_to_optimal": 30, "env_steps_to_optimal": 500,
                "wall_clock_s": 5.0},
               {"optimal": False, "episodes": 300, "episodes_to_optimal": None, "env_steps_to_optimal": None,
                "wall_clock_s": 60.0}]
    m = run_metrics(config, records)
    assert m["episodes"] == 340 and m["kitchens_optimal"] == 1
    assert m["episodes_to_optimal"] == 30 + 300
    assert m["env_steps_to_optimal"] == 500 + 300 * config.max_steps
    assert m["wall_clock_s"] == 65.0 and m["wall_clock_to_optimal"] == 65.0 + PENALTY_S


def test_the_iqm_and_its_intervals_are_rliables_and_seeded():
    scores = np.arange(1, 9, dtype=float)[:, None]  # 8 runs of one task
    np.random.seed(123)
    outside = np.random.get_state()[1].copy()
    runs = [iqm_interval(scores) for _ in range(5)]
    assert all(r == runs[0] for r in runs)
    assert (np.random.get_state()[1] == outside).all()  # numpy's global generator is left as it was
    a = runs[0]
    assert a["iqm"] == pytest.approx(4.5)  # the mean of the middle half: 3, 4, 5, 6
    assert a["low"] < 4.5 < a["high"] and 1 <= a["low"] and a["high"] <= 8
    assert success_interval(0, 10)[0] == 0.0 and success_interval(10, 10)[1] == 1.0
    low, high = success_interval(5, 10)
    assert low < 0.5 < high and high - low < 0.6


def _fake_trial(out, config, *, optimal, episodes, wall):
    """A finished run directory with the files a summary reads, each kitchen with the same outcome."""
    from agent.rundir import kitchen_names

    d = out / "trials" / trial_id(config)
    d.mkdir(parents=True)
    names = kitchen_names(config)
    (d / "config.json").write_text(json.dumps(config.to_json()))
    rows = [{"name": n, "success": True, "actions": 3 if optimal else 4, "fails": 0, "optimal_actions": 3}
            for n in names]
    training = [{"name": n, "episodes": episodes, "episodes_to_optimal": episodes if optimal else None,
                 "wall_clock_s": wall} for n in names]
    (d / "eval.json").write_text(json.dumps({"kitchens": rows, "training": training}))
    lines = ["kitchen,episode,actions"] + [f"{n},{e},10" for n in names for e in range(1, episodes + 1)]
    (d / "metrics.csv").write_text("\n".join(lines) + "\n")


def test_the_summary_charges_unsolved_runs_their_budget_and_keeps_multitask_sets_apart(tmp_path):
    from agent.sweep.spec import trial_config
    from agent.sweep.summary import summarise

    for seed in range(4):
        for kitchen, wall in (("grab-apple", 2.0), ("coffee-on", 3.0)):
            config = trial_config("per-kitchen", (kitchen,), seed, {"episodes": 50})
            _fake_trial(tmp_path, config, optimal=seed != 3 or kitchen != "coffee-on", episodes=10 + seed, wall=wall)
    for kitchens in (("grab-apple", "coffee-on"), ("grab-apple", "lights-off")):
        _fake_trial(tmp_path, trial_config("multitask", kitchens, 0, {}), optimal=True, episodes=20, wall=9.0)
    doc = summarise(tmp_path)
    per = {(k["kitchen"], k["protocol"], k["kitchen_set"]): k for k in doc["kitchens"]}
    coffee = per["coffee-on", "per-kitchen", ""]
    assert (coffee["runs"], coffee["optimal"]) == (4, 3)
    budget = 50 * (1 + 2)  # episodes x (1 + the CLI's 2 restarts)
    # IQM of [10, 11, 12, 150]: the middle two, 11 and 12 (the unsolved run is charged 150, not its 13).
    assert coffee["episodes_to_optimal"]["iqm"] == pytest.approx(11.5)
    assert {r["trial"]: r["episodes_to_optimal"] for r in doc["runs"]}[
        trial_id(trial_config("per-kitchen", ("coffee-on",), 3, {"episodes": 50}))] == budget
    # Two multitask policies share grab-apple, but are two groups of one run each.
    assert per["grab-apple", "multitask", "grab-apple,coffee-on"]["runs"] == 1
    assert per["grab-apple", "multitask", "grab-apple,lights-off"]["runs"] == 1
    settings = {(s["protocol"], s["kitchen_set"]): s for s in doc["settings"]}
    pk = settings["per-kitchen", ""]
    assert (pk["all_optimal"], pk["runs_optimal"], pk["runs"]) == (3, 7, 8)
    assert pk["wall_clock_per_seed_s"]["by_seed"]["0"] == 5.0  # per-kitchen: the seed's trials add up
    assert settings["multitask", "grab-apple,coffee-on"]["wall_clock_per_seed_s"]["by_seed"]["0"] == 9.0


def test_run_trial_resumes_an_interrupted_trial_and_reads_back_a_finished_one(tmp_path, interrupted_train):
    config = TrainConfig(kitchens=("grab-apple",), episodes=12, checkpoint_interval=2, seed=3)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    reports = []
    first = run_trial(whole, config, report=reports.append)
    assert reports and all(r["episodes"] <= 12 for r in reports)
    interrupted_train(config, cut)
    assert not (cut / "eval.json").exists()
    assert _without_clocks(run_trial(cut, config)) == _without_clocks(first)
    assert (cut / "metrics.csv").read_bytes() == (whole / "metrics.csv").read_bytes()
    before = (whole / "metrics.csv").stat().st_mtime_ns
    assert run_trial(whole, config, report=reports.append) == first  # finished: read back, not trained
    assert (whole / "metrics.csv").stat().st_mtime_ns == before
    from kitchen_sim.core.errors import CheckpointError

    with pytest.raises(CheckpointError, match="another config"):
        run_trial(whole, TrainConfig(kitchens=("grab-apple",), episodes=13))


def _sweep(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "kitchen_sim", "sweep", *args], capture_output=True, text=True,
                          timeout=timeout)


def _without_clocks(doc):
    if isinstance(doc, dict):
        return {k: _without_clocks(v) for k, v in doc.items() if "wall_clock" not in k}
    if isinstance(doc, list):
        return [_without_clocks(v) for v in doc]
    return doc


@pytest.mark.slow
def test_a_two_trial_sweep_on_local_ray_agrees_with_its_trial_directories(tmp_path):
    out = tmp_path / "sweep"
    args = ["--seeds", "0-1", "--kitchens", "grab-apple", "--episodes", "30", "--out", str(out), "--json"]
    done = _sweep(*args)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)
    trial_dirs = sorted((out / "trials").iterdir())
    assert summary["trials"] == 2 and len(trial_dirs) == 2 and not summary["unfinished"]
    optimal = 0
    for d in trial_dirs:
        row = json.loads((d / "eval.json").read_text())["kitchens"][0]
        optimal += row["success"] and row["actions"] == row["optimal_actions"] and row["fails"] == 0
    (group,) = summary["kitchens"]
    assert (group["kitchen"], group["runs"], group["optimal"], group["seeds"]) == ("grab-apple", 2, optimal, [0, 1])
    assert group["setting"] == "episodes=30"
    assert (out / "plots" / "performance_profile.png").is_file() and (out / "summary.md").is_file()
    # Byte for byte what `kitchen-sim train` writes for the same config and seed.
    run = tmp_path / "run"
    assert main(["train", "--kitchens", "grab-apple", "--seed", "1", "--episodes", "30", "--out", str(run),
                 "--no-progress"]) == 0
    (seed1,) = [d for d in trial_dirs if "-seed1-" in d.name]
    assert (seed1 / "metrics.csv").read_bytes() == (run / "metrics.csv").read_bytes()
    # The same command again continues the sweep: nothing is trained again, the summary is the same.
    stamps = [(d / "metrics.csv").stat().st_mtime_ns for d in trial_dirs]
    again = _sweep(*args)
    assert again.returncode == 0, again.stderr[-3000:]
    assert [(d / "metrics.csv").stat().st_mtime_ns for d in trial_dirs] == stamps
    assert json.loads(again.stdout) == summary
    # --report redraws it from the trial directories alone.
    (out / "summary.json").unlink()
    assert main(["sweep", "--report", str(out), "--json"]) == 0
    assert json.loads((out / "summary.json").read_text()) == {k: v for k, v in summary.items() if k != "out"}
    # Another sweep into the same directory is refused before it starts.
    other = _sweep("--seeds", "0-2", "--kitchens", "grab-apple", "--out", str(out))
    assert other.returncode == 2 and "holds another sweep" in other.stderr


_KILL_SPEC = ('[grid]\nseeds = [5]\nkitchens = ["grab-apple"]\nepisodes = [90]\nuntil_optimal = [false]\n'
              'checkpoint_interval = [5]\n')


@pytest.fixture(scope="module")
def calm_sweep(tmp_path_factory):
    """An undisturbed one-trial sweep of fixed length (90 episodes, a checkpoint every 5): (its dir, summary)."""
    root = tmp_path_factory.mktemp("calm")
    spec = _toml(root, _KILL_SPEC)
    done = _sweep(str(spec), "--out", str(root / "sweep"), "--json")
    assert done.returncode == 0, done.stderr[-3000:]
    return root / "sweep", json.loads(done.stdout)


def _interrupt_mid_trial(tmp_path, stop):
    """Start the calm sweep's twin and call ``stop(proc, worker_pid)`` once its trial has checkpointed mid-run."""
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "kitchen_sim", "sweep", str(_toml(tmp_path, _KILL_SPEC)),
                             "--out", str(out), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim, deadline = None, time.monotonic() + 300
    while victim is None and time.monotonic() < deadline and proc.poll() is None:
        for trial in (out / "trials").glob("*") if (out / "trials").is_dir() else []:
            rows = (trial / "metrics.csv").read_text().count("\n") - 1 if (trial / "metrics.csv").is_file() else 0
            if (trial / "checkpoints" / "state.pt").is_file() and 20 <= rows < 80:
                victim = json.loads((out / "workers" / f"{trial.name}.json").read_text())["pid"]
                stop(proc, victim)
                break
        time.sleep(0.05)
    stdout, stderr = proc.communicate(timeout=600)
    assert victim is not None, "the trial finished before it could be interrupted"
    return out, proc.returncode, stdout, stderr, victim


def _same_as_calm(out, stdout, calm_sweep):
    calm, want = calm_sweep
    (trial,) = (out / "trials").iterdir()
    (calm_trial,) = (calm / "trials").iterdir()
    assert (trial / "metrics.csv").read_bytes() == (calm_trial / "metrics.csv").read_bytes()
    assert _without_clocks({**json.loads(stdout), "out": None}) == _without_clocks({**want, "out": None})
    return json.loads((out / "workers" / f"{trial.name}.json").read_text())


@pytest.mark.slow
def test_a_killed_trial_worker_is_retried_and_resumes_to_the_undisturbed_result(tmp_path, calm_sweep):
    out, code, stdout, stderr, victim = _interrupt_mid_trial(tmp_path, lambda proc, pid: os.kill(pid, signal.SIGKILL))
    assert code == 0, stderr[-3000:]
    worker = _same_as_calm(out, stdout, calm_sweep)
    assert worker["pid"] != victim and worker["mode"] == "resume"  # Ray's retry resumed from the checkpoint


@pytest.mark.slow
def test_an_interrupted_sweep_continues_where_it_stopped_when_run_again(tmp_path, calm_sweep):
    out, code, _, stderr, _ = _interrupt_mid_trial(tmp_path, lambda proc, pid: proc.send_signal(signal.SIGINT))
    assert code == 130 and "run the same command again" in stderr, stderr[-3000:]
    assert not list((out / "trials").glob("*/eval.json"))
    again = _sweep(str(tmp_path / "sweep.toml"), "--out", str(out), "--json")
    assert again.returncode == 0, again.stderr[-3000:]
    assert _same_as_calm(out, again.stdout, calm_sweep)["mode"] == "resume"


@pytest.mark.slow
def test_an_optuna_search_draws_settings_from_its_space_and_names_the_best(tmp_path):
    spec = _toml(tmp_path, '[grid]\nseeds = [0]\nkitchens = ["grab-apple"]\nepisodes = [20]\n'
                           '[search]\ntrials = 2\nmetric = "episodes_to_optimal"\nseed = 1\n'
                           'space.lr = { loguniform = [1e-4, 3e-3] }\nspace.n_step = { choice = [1, 3] }\n')
    done = _sweep(str(spec), "--out", str(tmp_path / "search"), "--json")
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)
    configs = [json.loads((d / "config.json").read_text()) for d in (tmp_path / "search" / "trials").iterdir()]
    assert len(configs) == 2 and configs[0] != configs[1]
    assert all(1e-4 <= c["lr"] <= 3e-3 and c["n_step"] in (1, 3) and c["episodes"] == 20 for c in configs)
    best = summary["best"]
    assert best["metric"] == "episodes_to_optimal" and len(summary["runs"]) == 2
    # The best run's figure is its own directory's: episodes to optimal, or the charged budget of 60.
    training = json.loads((tmp_path / "search" / "trials" / best["trial"] / "eval.json").read_text())["training"][0]
    row = json.loads((tmp_path / "search" / "trials" / best["trial"] / "eval.json").read_text())["kitchens"][0]
    solved = row["success"] and row["actions"] == row["optimal_actions"] and row["fails"] == 0
    assert best["episodes_to_optimal"] == (training["episodes_to_optimal"] if solved else 20 * 3)
    other = [r for r in summary["runs"] if r["trial"] != best["trial"]][0]
    assert (best["episodes_to_optimal"], -best["kitchens_optimal"]) <= (other["episodes_to_optimal"],
                                                                        -other["kitchens_optimal"])
