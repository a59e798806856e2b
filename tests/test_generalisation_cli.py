"""A small generalisation run through the real command line: train on a directory of generated
kitchens, evaluate zero-shot on a directory of others."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest


def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "kitchen_sim", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope="module")
def kitchens(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("generated")
    for seed, count, name in ((11, 2, "train"), (12, 2, "test")):
        done = _run("scene", "generate", "--seed", str(seed), "--count", str(count), "--tasks", "close",
                    "--out", str(root / name), "--json")
        assert done.returncode == 0, done.stderr
    return root / "train", root / "test"


@pytest.mark.slow
def test_train_on_a_directory_then_evaluate_zero_shot(kitchens: tuple[Path, Path], tmp_path: Path) -> None:
    train_dir, test_dir = kitchens
    run = tmp_path / "run"
    done = _run("train", "--kitchens", f"{train_dir}/", "--protocol", "multitask", "--obs-mode", "egocentric",
                "--episodes", "3", "--no-until-optimal", "--no-progress", "--out", str(run), "--json")
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    names = sorted(p.stem for p in train_dir.glob("*.toml"))
    assert [k["name"] for k in doc["kitchens"]] == names
    assert all(k["episodes"] == 3 for k in doc["kitchens"])
    config = json.loads((run / "config.json").read_text())
    assert config["obs_mode"] == "egocentric" and config["protocol"] == "multitask"
    assert config["kitchens"] == [str((train_dir / f"{n}.toml").resolve()) for n in names]

    evaluated = _run("evaluate", str(run), "--kitchens", f"{test_dir}/", "--json")
    result = json.loads(evaluated.stdout)
    rows = result["kitchens"]
    assert evaluated.returncode == (0 if all(r["success"] for r in rows) else 1), evaluated.stderr
    assert [r["name"] for r in rows] == sorted(p.stem for p in test_dir.glob("*.toml"))
    for r in rows:
        assert set(r) == {"name", "success", "completed", "actions", "fails", "optimal_actions", "optimal_ratio"}
        assert 3 <= r["optimal_actions"] <= 7  # the close family's band
        assert r["optimal_ratio"] == (r["optimal_actions"] / r["actions"] if r["success"] else 0.0)
    summary = result["summary"]
    assert summary["kitchens"] == 2
    assert summary["success"] == sum(r["success"] for r in rows) / 2
    text = _run("evaluate", str(run), "--kitchens", f"{test_dir}/")
    assert text.returncode == evaluated.returncode and "optimal-action ratio" in text.stdout

    # A per-kitchen run has no policy for other kitchens.
    per = tmp_path / "per"
    assert _run("train", "--kitchens", str(sorted(train_dir.glob("*.toml"))[0]), "--episodes", "1",
                "--no-progress", "--out", str(per)).returncode == 0
    refused = _run("evaluate", str(per), "--kitchens", f"{test_dir}/")
    assert refused.returncode == 2 and "multitask" in refused.stderr and len(refused.stderr.splitlines()) == 1


def test_bad_kitchen_directories_exit_2_with_one_line(kitchens: tuple[Path, Path], tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "a.toml").write_text((sorted(kitchens[0].glob("*.toml"))[0]).read_text())
    (bad / "b.toml").write_text("version = 1\nname = 'broken'\n[room]\noutline = 3\n")
    for directory, words in ((empty, "holds no .toml or .json spec"), (bad, "b.toml")):
        for args in (("train", "--kitchens", f"{directory}/", "--protocol", "multitask", "--out",
                      str(tmp_path / "never")), ("evaluate", str(tmp_path / "none"), "--kitchens", f"{directory}/")):
            done = _run(*args, timeout=120)
            assert done.returncode == 2, (args, done.stderr)
            assert len(done.stderr.strip().splitlines()) == 1 and words in done.stderr, done.stderr
            assert not (tmp_path / "never").exists()
