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
