"""Bad input that every file-reading command must refuse with exit code 2 and one line naming the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitchen_sim.cli import main

DEEP = "[" * 100_000 + "]" * 100_000
"""Nested far past Python's recursion limit: json and tomllib raise RecursionError on it."""


@pytest.mark.parametrize(("command", "name"), [(["replay"], "episode.json"), (["plan"], "spec.json"),
                                               (["plan"], "spec.toml"), (["evaluate"], "run/config.json")])
def test_deeply_nested_files_are_refused_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     command: list[str], name: str) -> None:
    path = tmp_path / name
    path.parent.mkdir(exist_ok=True)
    path.write_text(DEEP if name.endswith(".json") else f"a = {DEEP}")
    argument = path.parent if name.startswith("run/") else path
    assert main([*command, str(argument)]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and f"{path}: " in errors[0] and "nested too deeply" in errors[0], errors


@pytest.mark.parametrize(("extra", "message"), [(["--video", "{tmp}/afile/r.gif"], "is a file, not a directory"),
                                                (["--map", "{tmp}/adir.png"], "is a directory, not a file")])
def test_record_checks_every_output_before_it_records(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                      extra: list[str], message: str) -> None:
    (tmp_path / "afile").write_text("a file")
    (tmp_path / "adir.png").mkdir()
    argv = ["record", "--planner", "--kitchen", "grab-apple", "--out", str(tmp_path / "ep.json"),
            *(part.format(tmp=tmp_path) for part in extra)]
    assert main(argv) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and message in errors[0], errors
    assert not (tmp_path / "ep.json").exists()


L_SHAPED = str(Path(__file__).resolve().parents[1] / "examples" / "l_shaped_kitchen.toml")
UNWRITABLE = "/proc/kitchen-sim-test"
"""Looks writable to `os.access` even as root, yet nothing can be created there."""


@pytest.mark.parametrize("argv", [
    ["record", "--planner", "--kitchen", "grab-apple", "--out", f"{UNWRITABLE}.json"],
    ["scene", "new", "mine", "--out", f"{UNWRITABLE}.toml"],
    ["scene", "build", L_SHAPED, "--out", f"{UNWRITABLE}/scene"],
    ["train", "--kitchens", "grab-apple", "--out", f"{UNWRITABLE}/run"],
], ids=["record", "scene-new", "scene-build", "train"])
def test_an_output_that_cannot_be_written_is_refused_first_naming_the_users_path(
        capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # nothing planned or recorded first ("planning ..." goes to stderr)
    assert argv[-1] in lines[0] and "Errno" not in lines[0] and "/." not in lines[0], lines


def test_an_unwritable_scene_cache_is_named_as_the_cache(monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", UNWRITABLE)
    assert main(["plan", L_SHAPED]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and UNWRITABLE in lines[0] and "compiled-scene cache" in lines[0], lines
    assert "XDG_CACHE_HOME" in lines[0]


@pytest.mark.parametrize(("argv", "message"), [
    (["--episodes", "-5"], "--episodes: must be positive, got -5"),
    (["--episodes", "99999999999999999999"], "--episodes: must be at most 1,000,000"),
    (["--kitchens", "moon-base"], "unknown kitchen 'moon-base'"),
])
def test_bad_training_arguments_are_refused_before_torch_or_planning(tmp_path: Path, argv: list[str],
                                                                     message: str) -> None:
    import json
    import subprocess
    import sys

    # The planner's search is replaced by one that notes each call, to show that none was made.
    code = ("import json, sys\nimport kitchen_sim.planner.search as search\nsearched = []\n"
            "search.shortest_path = lambda *a, **k: searched.append(1) or sys.exit(3)\n"
            "from kitchen_sim.cli import main\n"
            f"code = main({['train', '--out', str(tmp_path / 'run'), *argv]!r})\n"
            "print(json.dumps([code, len(searched), sorted(m for m in ('torch', 'agent.train') if m in sys.modules)]))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert json.loads(done.stdout) == [2, 0, []], done.stderr  # nothing heavy was loaded or planned to find out
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert not (tmp_path / "run").exists()


def test_a_zero_discount_is_refused_before_a_run_is_written(tmp_path: Path) -> None:
    from agent.config import TrainConfig
    from agent.train import train

    with pytest.raises(ValueError, match=r"gamma: must lie in \(0, 1\], got 0"):
        train(TrainConfig(kitchens=("grab-apple",), gamma=0.0), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_the_planner_is_not_played_from_a_start_it_did_not_plan_from(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ep.json"
    assert main(["record", "--planner", "--kitchen", "fridge-apple", "--start", "random", "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "--start random" in lines[0], lines
    assert not out.exists()


def test_a_spec_that_cannot_be_planned_points_to_scene_validate(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    # A counter across the whole room walls the robot off from the apple: the spec loads (only its
    # outline, task and start are checked then), and the planner is the first to find out.
    assert main(["scene", "new", "walled", "--out", str(tmp_path / "walled.toml")]) == 0
    spec = tmp_path / "walled.toml"
    spec.write_text(spec.read_text().replace('[[furniture]]\nid = "table"', '[[furniture]]\nid = "wall"\n'
                    'kind = "counter"\ncenter = [2.5, 2.6]\nsize = [5.0, 0.6, 0.9]\n\n[[furniture]]\nid = "table"'))
    capsys.readouterr()
    assert main(["plan", str(spec)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"kitchen-sim: error: {spec}: the task cannot be completed")
    assert f"kitchen-sim scene validate {spec}" in lines[0]
