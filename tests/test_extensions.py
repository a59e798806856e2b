"""The learner reaches `kitchen-sim` only through the `kitchen_sim.cli` entry-point group."""

import importlib
from pathlib import Path
from types import SimpleNamespace

import pytest

from kitchen_sim.cli import build_parser, main

extensions = importlib.import_module("kitchen_sim.cli.extensions")


def _commands() -> set[str]:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return set(sub.choices)


@pytest.fixture
def no_learner(monkeypatch):
    """An install where no package fills the `kitchen_sim.cli` entry-point group."""
    extensions.extensions.cache_clear()
    monkeypatch.setattr(extensions, "metadata", SimpleNamespace(entry_points=lambda group: []))
    yield
    extensions.extensions.cache_clear()


def test_the_learners_commands_come_from_its_entry_point():
    assert "agent.cli" in {module.__name__ for module in extensions.extensions()}
    assert {"train", "evaluate", "record", "plan"} <= _commands()


@pytest.mark.usefixtures("no_learner")
def test_without_the_learner_its_commands_are_absent_and_a_run_policy_is_refused(tmp_path: Path, capsys):
    assert "train" not in _commands() and "record" in _commands()
    run = tmp_path / "run"
    run.mkdir()
    code = main(["record", str(run), "--kitchen", "grab-apple", "--out", str(tmp_path / "ep.json")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(lines) == 1 and "recording a trained policy needs the learner" in lines[0]
    assert not (tmp_path / "ep.json").exists()


@pytest.mark.usefixtures("no_learner")
def test_without_the_learner_bench_refuses_to_time_it_before_timing_anything(monkeypatch, capsys):
    world_commands = importlib.import_module("kitchen_sim.cli.world_commands")
    monkeypatch.setattr(world_commands, "run_env_bench", lambda **kwargs: pytest.fail("the env was timed first"))
    assert main(["bench", "--learner-steps", "10"]) == 2
    assert "bench --learner-steps needs the learner" in capsys.readouterr().err


def test_a_broken_extension_is_left_out_with_a_warning_and_the_rest_still_runs(tmp_path, monkeypatch, capsys):
    class Broken:
        name, value = "broken", "no_such_module.cli"

        def load(self):
            raise ImportError("no module named 'no_such_module'")

    extensions.extensions.cache_clear()
    monkeypatch.setattr(extensions, "metadata", SimpleNamespace(entry_points=lambda group: [Broken()]))
    try:
        assert main(["scene", "new", "x", "--out", str(tmp_path / "x.toml")]) == 0
    finally:
        extensions.extensions.cache_clear()
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert warnings == ["kitchen-sim: warning: extension 'broken' (no_such_module.cli) failed to load: "
                        "ImportError: no module named 'no_such_module'"]
