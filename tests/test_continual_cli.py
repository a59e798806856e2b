from __future__ import annotations

import json

import numpy as np
import pytest

from agent.checkpoint import load_checkpoint
from agent.config import TrainConfig
from agent.memories import DTYPES, Memory
from kitchen_sim.cli import main

TWO = ["train", "--protocol", "sequential", "--kitchens", "grab-apple,coffee-on", "--episodes", "3", "--no-progress"]


def _cut_in_the_second_phase(interrupting, argv: list[str]) -> None:
    """Run the CLI, interrupted (exit 130) in the first episode of the second phase."""
    with interrupting(4):
        assert main(argv) == 130


def test_a_two_kitchen_sequential_run_through_the_cli_resumes_mid_sequence_to_the_same_record(
        tmp_path, interrupting, capsys):
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    assert main([*TWO, "--strategy", "replay", "--out", str(whole), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    continual = doc["continual"]
    assert continual["kitchens"] == ["grab-apple", "coffee-on"] and continual["strategy"] == "replay"
    assert np.shape(continual["success"]["R"]) == np.shape(continual["optimal_ratio"]["R"]) == (2, 2)
    assert json.loads((whole / "config.json").read_text())["restarts"] == 0
    assert (whole / "memories" / "grab-apple.npz").is_file() and (whole / "memories" / "coffee-on.npz").is_file()

    _cut_in_the_second_phase(interrupting, [*TWO, "--strategy", "replay", "--out", str(cut)])
    assert not (cut / "memories" / "coffee-on.npz").exists()
    assert main(["train", "--resume", str(cut), "--no-progress"]) == 0
    assert "sequential (replay): success after each phase" in capsys.readouterr().out
    for name in ("metrics.csv", "continual.json", "memories/grab-apple.npz", "memories/coffee-on.npz"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name


def _in_the_paper_layout(path) -> None:
    """Rewrite a goal-observation memory file as one of the paper's 255-float observations."""
    with np.load(path, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in DTYPES}
    arrays["obs"], arrays["next_obs"] = arrays["obs"][:, :255], arrays["next_obs"][:, :255]
    Memory(arrays).save(path, "paper")


def _cut_after_a_checkpoint_in_the_second_phase(interrupted_train, run, strategy: str = "agem") -> None:
    """Train a run of 5 episodes a phase, checkpointed every 2, interrupted in phase 1's fourth episode.

    ``metrics.csv`` then holds one row more than the state (phase 1's third episode), so a resume that
    cut it back before failing would change it.
    """
    config = TrainConfig(kitchens=("grab-apple", "coffee-on"), protocol="sequential", obs_mode="goal",
                         strategy=strategy, episodes=5, max_steps=20, checkpoint_interval=2, buffer_size=500,
                         memory_size=30, batch_size=16, learning_starts=16)
    interrupted_train(config, run, at=9)


def _npy_renamed(path) -> None:
    np.save(path.with_suffix(".npy"), np.zeros(3))
    path.with_suffix(".npy").replace(path)


def _action_out_of_range(path) -> None:
    with np.load(path, allow_pickle=False) as archive:
        arrays = {name: archive[name] for name in DTYPES}
    arrays["actions"][0] = 99
    Memory(arrays).save(path, "goal")


@pytest.mark.parametrize("damage, message", [
    (lambda path: path.unlink(), "grab-apple.npz: no such memory file"),
    (lambda path: path.write_bytes(path.read_bytes()[:300]), "grab-apple.npz: corrupt or truncated memory file"),
    (_in_the_paper_layout,
     "grab-apple.npz: observations of mode paper (size 255), but this run's are goal (size 301)"),
    (_npy_renamed, "grab-apple.npz: not a memory file (one ndarray, not an .npz archive)"),
    (_action_out_of_range, "grab-apple.npz: actions range over 0..99, but this run has"),
])
def test_a_bad_memory_file_stops_a_resume_with_one_line_and_overwrites_nothing(tmp_path, interrupted_train, capsys,
                                                                               damage, message):
    run = tmp_path / "run"
    _cut_after_a_checkpoint_in_the_second_phase(interrupted_train, run)
    state, meta = load_checkpoint(run / "checkpoints" / "state.pt", kind="train-state")
    assert len((run / "metrics.csv").read_text().splitlines()) - 1 == meta["rows"] + 1 == 8
    capsys.readouterr()
    damage(run / "memories" / "grab-apple.npz")
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert main(["train", "--resume", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "state.pt" not in err[0], err
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


def test_a_distill_resume_refuses_a_memory_file_without_its_teacher(tmp_path, interrupted_train, capsys):
    run = tmp_path / "run"
    _cut_after_a_checkpoint_in_the_second_phase(interrupted_train, run, "distill")
    path = run / "memories" / "grab-apple.npz"
    with np.load(path, allow_pickle=False) as archive:
        assert "teacher_q" in archive.files
        Memory({name: archive[name] for name in DTYPES}).save(path, "goal")  # the same transitions, untaught
    capsys.readouterr()
    before = {p: p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert main(["train", "--resume", str(run), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "grab-apple.npz: no teacher arrays (teacher_obs, teacher_q)" in err[0], err
    assert {p: p.read_bytes() for p in run.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("flags, message", [
    (["--strategy", "replay"], "--strategy: only the sequential protocol has one"),
    (["--repeat", "2"], "--repeat: only the sequential protocol has one"),
    (["--protocol", "sequential", "--obs-mode", "paper"], "--obs-mode: the sequential protocol needs"),
    (["--protocol", "sequential", "--restarts", "1"], "--restarts: only the distill strategy restarts"),
    (["--protocol", "sequential", "--repeat", "0"], "--repeat: must be positive"),
    (["--protocol", "sequential", "--memory-size", "0"], "--memory-size: must be positive"),
    (["--memory-size", "10"], "--memory-size: only the sequential protocol has one"),
    (["--ewc-lambda", "5"], "--ewc-lambda: only the sequential protocol has one"),
    (["--protocol", "sequential", "--strategy", "agem", "--ewc-lambda", "5"], "--ewc-lambda: only the ewc strategy"),
    (["--protocol", "sequential", "--distill-weight", "5"], "--distill-weight: only the distill strategy"),
    (["--protocol", "sequential", "--strategy", "distill", "--distill-weight", "-1"],
     "--distill-weight: must be positive"),
    (["--distill-weight", "5"], "--distill-weight: only the sequential protocol has one"),
    (["--protocol", "sequential", "--distill-consolidate", "5"], "--distill-consolidate: only the distill strategy"),
    (["--protocol", "sequential", "--strategy", "distill", "--distill-consolidate", "-1"],
     "--distill-consolidate: must not be negative"),
    (["--distill-consolidate", "5"], "--distill-consolidate: only the sequential protocol has one"),
    (["--protocol", "sequential", "--kitchens", "grab-apple"],
     "--kitchens: the sequential protocol needs at least two kitchens"),
])
def test_bad_sequential_flags_exit_2_with_one_line(tmp_path, capsys, flags, message):
    assert main(["train", "--kitchens", "grab-apple,coffee-on", *flags, "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "run").exists()


MADE_UP = {"success": {"R": [[1.0, 0.0], [0.0, 1.0]], "baseline": [0.0, 0.0], "P": 0.5, "F": 0.5, "BWT": -1.0,
                       "FWT": 0.0},
           "optimal_ratio": {"R": [[0.75, 0.0], [0.0, 0.6]], "baseline": [0.0, 0.25], "P": 0.3, "F": 0.375,
                             "BWT": -0.75, "FWT": -0.25}}


def test_evaluate_prints_a_sequential_runs_matrices_and_metrics_from_its_continual_json(tmp_path, capsys):
    run = tmp_path / "run"
    assert main([*TWO, "--out", str(run)]) == 0
    # Made-up scores, distinct per cell, so a swapped row, column or score shows.
    doc = {**json.loads((run / "continual.json").read_text()), **MADE_UP}
    (run / "continual.json").write_text(json.dumps(doc))
    capsys.readouterr()

    code = main(["evaluate", str(run), "--no-episodes", "--json"])
    result = json.loads(capsys.readouterr().out)
    assert result["continual"] == doc
    assert code == (0 if all(k["success"] for k in result["kitchens"]) else 1)

    main(["evaluate", str(run), "--no-episodes"])
    lines = capsys.readouterr().out.splitlines()
    for score, first, second in (("success", "1.00 0.00", "0.00 1.00"), ("optimal_ratio", "0.75 0.00", "0.00 0.60")):
        at = lines.index(f"sequential (finetune): {score} after each phase (rows) on each kitchen (columns)")
        header, untrained, after_first, after_second = (" ".join(line.split()) for line in lines[at + 1: at + 5])
        assert header == "grab-apple coffee-on"
        assert untrained == "untrained " + ("0.00 0.00" if score == "success" else "0.00 0.25")
        assert (after_first, after_second) == (f"grab-apple {first}", f"coffee-on {second}")
    assert "success: P=0.500  F=0.500  BWT=-1.000  FWT=0.000" in lines
    assert "optimal_ratio: P=0.300  F=0.375  BWT=-0.750  FWT=-0.250" in lines


def test_evaluate_on_a_sequence_cut_after_its_first_phase_prints_the_row_so_far_and_no_metrics(
        tmp_path, interrupting, capsys):
    run = tmp_path / "run"
    _cut_in_the_second_phase(interrupting, [*TWO, "--out", str(run)])
    capsys.readouterr()
    main(["evaluate", str(run), "--no-episodes"])
    lines = capsys.readouterr().out.splitlines()
    at = lines.index("sequential (finetune): success after each phase (rows) on each kitchen (columns)")
    assert lines[at + 3].startswith("grab-apple ") and lines[at + 4].startswith("sequential (finetune): optimal_ratio")
    assert lines[-1] == "P, F, BWT and FWT once every phase has ended (1 of 2 so far)"
    assert not any("P=" in line for line in lines)
