from __future__ import annotations

import json
import subprocess
import sys

import pytest

from agent.plots import FIGURES


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "kitchen_sim", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_train_then_evaluate_through_the_cli(tmp_path):
    run = tmp_path / "run"
    done = _run("train", "--kitchens", "grab-apple", "--episodes", "3", "--restarts", "0", "--out", str(run), "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["kitchens"][0]["episodes"] == 3
    for name in ("config.json", "metrics.csv", "eval.json", "checkpoints/state.pt", "checkpoints/policy-grab-apple.pt"):
        assert (run / name).is_file(), name
    for name in FIGURES:
        assert (run / "plots" / name).is_file(), name
    header = (run / "metrics.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == ["kitchen", "episode", "return", "avg_return_100", "goals", "actions", "fails", "epsilon"]
    assert json.loads((run / "config.json").read_text())["until_optimal"] is True
    evaluated = _run("evaluate", str(run), "--json")
    rows = json.loads(evaluated.stdout)["kitchens"]
    assert evaluated.returncode == (0 if rows[0]["success"] else 1), evaluated.stderr
    assert [set(r) for r in rows] == [{"name", "success", "actions", "fails", "optimal_actions", "episode"}]
    assert rows[0]["name"] == "grab-apple" and rows[0]["optimal_actions"] == doc["kitchens"][0]["optimal_actions"]
    # The test episode is recorded with its GIF and map, and replays identically.
    for suffix in (".json", ".gif", ".png"):
        assert (run / "episodes" / f"grab-apple{suffix}").is_file(), suffix
    replayed = _run("replay", rows[0]["episode"], "--json")
    assert replayed.returncode == 0 and json.loads(replayed.stdout)["identical"] is True
    again = _run("train", "--kitchens", "grab-apple", "--episodes", "3", "--out", str(run))
    assert again.returncode == 2 and "--resume" in again.stderr


@pytest.mark.slow
def test_corrupt_checkpoint_exits_2_with_one_line(tmp_path):
    run = tmp_path / "run"
    done = _run("train", "--kitchens", "grab-apple", "--episodes", "1", "--out", str(run), "--no-progress")
    assert done.returncode == 0, done.stderr
    (run / "checkpoints" / "policy-grab-apple.pt").write_bytes(b"not a checkpoint")
    done = _run("evaluate", str(run), "--json")
    assert done.returncode == 2 and done.stdout == ""
    errors = [line for line in done.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and "Traceback" not in done.stderr
    assert "policy-grab-apple.pt: corrupt checkpoint" in errors[0] and len(errors[0]) < 300


def test_bad_arguments_exit_2(capsys):
    from kitchen_sim.cli import main

    assert main(["train", "--kitchens", "no-such-kitchen"]) == 2
    assert main(["train", "--resume", "x", "--seed", "3"]) == 2
    assert "drop --seed" in capsys.readouterr().err
    assert main(["evaluate", "/nonexistent/run"]) == 2
    assert "/nonexistent/run: no such run directory" in capsys.readouterr().err
    assert main(["evaluate", "/"]) == 2
    assert "/: not a training run (no config.json)" in capsys.readouterr().err


@pytest.mark.slow
def test_evaluate_exits_1_when_a_kitchen_is_not_completed(tmp_path):
    run = tmp_path / "run"
    done = _run("train", "--kitchens", "lights-off", "--episodes", "1", "--out", str(run))
    assert done.returncode == 0, done.stderr
    # With no greedy success, each attempt restarts (the progress bar says which), and the last lines
    # say how the run ended and what to try.
    assert "lights-off attempt 1/3" in done.stderr and "lights-off attempt 3/3" in done.stderr
    assert "FAILED" in done.stdout and "stopped_by=episodes restarts=2" in done.stdout
    assert "never completed the task in 3 episodes" in done.stdout and "--seed" in done.stdout
    evaluated = _run("evaluate", str(run), "--no-episodes", "--json")
    rows = json.loads(evaluated.stdout)["kitchens"]
    assert not rows[0]["success"], "one episode of training does not reach the light switch"
    assert evaluated.returncode == 1 and "error" not in evaluated.stderr


def test_bare_commands_print_their_help_and_version_is_there(capsys):
    from kitchen_sim import __version__
    from kitchen_sim.cli import main

    assert main([]) == 2
    out = capsys.readouterr().out
    assert out.startswith("usage: kitchen-sim") and "train" in out and "exit codes" in out
    assert main(["scene"]) == 2
    out = capsys.readouterr()
    assert out.out.startswith("usage: kitchen-sim scene") and "scene_command" not in out.out + out.err
    with pytest.raises(SystemExit) as exited:
        main(["--version"])
    assert exited.value.code == 0 and capsys.readouterr().out.strip() == f"kitchen-sim {__version__}"


@pytest.mark.parametrize("argv", [["train", "--kitchens", "grab-apple", "--episodes", "1", "--out", "{tmp}/run"],
                                  ["record", "--random", "--kitchen", "grab-apple", "--out", "{tmp}/ep.json"],
                                  ["bench", "--steps", "10"]])
@pytest.mark.parametrize("value", ["-1", "x"])
def test_a_bad_seed_is_refused_before_anything_is_written(tmp_path, capsys, argv, value):
    from kitchen_sim.cli import main

    with pytest.raises(SystemExit) as exited:
        main([part.format(tmp=tmp_path) for part in argv] + ["--seed", value])
    assert exited.value.code == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and "--seed: expected a non-negative integer" in errors[0], errors
    assert list(tmp_path.iterdir()) == []


def test_learner_commands_do_not_import_torch_at_startup():
    code = "import sys, kitchen_sim.cli as c; c.build_parser(); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout
    assert out.strip() == "False"


def test_cli_defaults_are_the_tuned_settings_and_paper_flag_restores_algorithm_2():
    import argparse

    from agent.cli import config_from_args, register
    from agent.config import MULTITASK, TUNED, TrainConfig

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    tuned = config_from_args(parser.parse_args(["train"]))
    assert all(getattr(tuned, k) == v for k, v in TUNED.items()) and tuned.until_optimal
    paper = config_from_args(parser.parse_args(["train", "--paper", "--obs-mode", "paper"]))
    base = TrainConfig()
    assert all(getattr(paper, k) == getattr(base, k) for k in TUNED)
    assert config_from_args(parser.parse_args(["train", "--obs-mode", "paper"])).obs_mode == "paper"
    multitask = config_from_args(parser.parse_args(["train", "--protocol", "multitask"]))
    distill = config_from_args(parser.parse_args(["train", "--protocol", "sequential", "--strategy", "distill",
                                                  "--distill-consolidate", "7"]))
    assert (distill.restarts, distill.distill_consolidate) == (2, 7)
    assert all(getattr(multitask, k) == v for k, v in {**TUNED, **MULTITASK}.items())
    assert multitask.obs_mode == "goal" and tuned.hidden == base.hidden != multitask.hidden
