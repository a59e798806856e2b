"""Online adaptation: ``kitchen-sim train --protocol sequential --from RUN --kitchens NEW``."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from agent.adaptation import adaptation_config, forward_transfer, scratch_runs
from agent.checkpoint import load_checkpoint
from agent.config import TrainConfig, cli_values
from agent.memories import load_memory
from agent.rundir import row_is_optimal
from agent.train import train
from kitchen_sim.cli import main

OLD = ("grab-apple", "coffee-on")
# RUN: the two close kitchens (optimum 3 each) learned by replay with the command line's sequential
# defaults, shortened as in docs/continual.md: grab-apple is optimal at episode 48 and lost again by the
# end of coffee-on's phase, optimal at 72 (R = [[1, 0], [0, 1]]).
LEARNED = TrainConfig(**{**cli_values("sequential"), "kitchens": OLD, "strategy": "replay", "eps_decay": 300.0,
                         "episodes": 150, "max_steps": 30, "plateau": 0, "buffer_size": 2000, "memory_size": 300})
# An adaptation of it for resuming: 8 episodes a phase, every one played, a state after the fifth.
RESUMED = {"episodes": 8, "until_optimal": False, "checkpoint_interval": 5}
# A tiny ewc run, with a λ of its own (which a switch of strategy must drop).
TINY_EWC = TrainConfig(kitchens=OLD, protocol="sequential", obs_mode="goal", strategy="ewc", ewc_lambda=5.0,
                       fisher_batches=2, episodes=3, max_steps=20, buffer_size=500, memory_size=30, batch_size=16,
                       learning_starts=16, probe_interval=10)
FILES = ("metrics.csv", "continual.json", "config.json", "memories/grab-apple.npz", "memories/coffee-on.npz",
         "checkpoints/start.pt", "checkpoints/policy.pt")


def _adapt(run: Path, new: str, out: Path, *flags: str) -> list[str]:
    """The command line of an adaptation run of 8 episodes a phase, every one played."""
    return ["train", "--protocol", "sequential", "--from", str(run), "--kitchens", new, "--episodes", "8",
            "--no-until-optimal", "--no-progress", "--out", str(out), *flags]


def _files(root: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> tuple[Path, str]:
    """A finished two-kitchen run (`LEARNED`), and a generated kitchen (a spec path) to adapt it to."""
    root = tmp_path_factory.mktemp("adaptation")
    train(LEARNED, root / "run")
    assert main(["scene", "generate", "--seed", "11", "--count", "1", "--tasks", "close", "--out",
                 str(root / "gen")]) == 0
    return root / "run", str(next((root / "gen").glob("*.toml")))


@pytest.fixture(scope="module")
def adapted(source, tmp_path_factory) -> tuple[TrainConfig, Path]:
    """The `RESUMED` adaptation of ``source``, uninterrupted: its config and directory."""
    run, new = source
    config = adaptation_config(run, (new,), RESUMED)
    out = tmp_path_factory.mktemp("adapted") / "out"
    train(config, out)
    return config, out


def test_an_adaptation_run_starts_from_runs_network_and_memories_and_leaves_run_as_it_was(source, tmp_path, capsys):
    run, new = source
    before_files = _files(run)
    out = tmp_path / "out"
    assert main([*_adapt(run, new, out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert _files(run) == before_files
    name = Path(new).stem

    config = json.loads((out / "config.json").read_text())
    assert config["kitchens"] == [*OLD, new] and config["inherited"] == 2
    assert config["adapt_from"] == str(run.resolve())
    assert (config["episodes"], config["until_optimal"], config["strategy"]) == (8, False, "replay")
    assert {k: config[k] for k in ("lr", "eps_decay", "max_steps", "memory_size")} == \
        {k: getattr(LEARNED, k) for k in ("lr", "eps_decay", "max_steps", "memory_size")}

    doc, earlier = result["continual"], json.loads((run / "continual.json").read_text())
    assert doc == json.loads((out / "continual.json").read_text())
    assert doc["from"] == str(run.resolve()) and doc["inherited"] == list(OLD) and doc["phases"] == [name]
    assert doc["kitchens"] == [*OLD, name] and doc["complete"]
    # The network loaded is RUN's last, which had lost grab-apple and solved coffee-on; the baseline is
    # the untrained network of the same seed, RUN's own baseline.
    assert earlier["success"]["R"][-1] == [0.0, 1.0] and earlier["success"]["baseline"] == [0.0, 0.0]
    for score in ("success", "optimal_ratio"):
        assert doc[score]["before"][:2] == earlier[score]["R"][-1]
        assert doc[score]["baseline"][:2] == earlier[score]["baseline"]
        last = doc[score]["R"][-1]
        lost = {k: doc[score]["before"][j] - last[j] for j, k in enumerate(OLD)}
        assert doc["lost"][score] == {"kitchens": lost, "mean": sum(lost.values()) / 2}
        # One new phase: P over the new kitchen, and nothing to forget or transfer within the new phases.
        assert (doc[score]["P"], doc[score]["F"], doc[score]["FWT"]) == (last[2], None, None)
    rows = [[(r["name"], r["actions"], r["fails"]) for r in row] for row in
            (doc["evaluations"]["before"][:2], earlier["evaluations"]["phases"][-1])]
    assert rows[0] == rows[1]

    # The start checkpoint is RUN's final network and optimiser (replay keeps no anchors).
    start, meta = load_checkpoint(out / "checkpoints" / "start.pt", kind="adaptation-start")
    state, _ = load_checkpoint(run / "checkpoints" / "state.pt", kind="train-state")
    assert meta["from"] == str(run.resolve()) and start["anchors"] == {}
    for part in ("online", "target"):
        assert all(torch.equal(start["learner"][part][k], v) for k, v in state["learner"][part].items())
    assert start["learner"]["optimizer"]["param_groups"] == state["learner"]["optimizer"]["param_groups"]

    # Memories: the old ones copied as they were (and valid), the new kitchen's written by its phase.
    for kitchen in OLD:
        path = out / "memories" / f"{kitchen}.npz"
        assert path.read_bytes() == (run / "memories" / f"{kitchen}.npz").read_bytes()
        assert len(load_memory(path, "goal", n_actions=meta["n_actions"], n_step=3)) == 300
    assert load_memory(out / "memories" / f"{name}.npz", "goal", n_actions=meta["n_actions"], n_step=3)

    # Forward transfer: the phase's episodes to optimal against an ordinary per-kitchen run's.
    scratch = out / "from-scratch" / name
    scratch_config = json.loads((scratch / "config.json").read_text())
    assert (scratch_config["protocol"], scratch_config["kitchens"], scratch_config["seed"]) == ("per-kitchen", [new], 0)
    assert (scratch_config["obs_mode"], scratch_config["episodes"], scratch_config["restarts"]) == ("goal", 8, 0)
    assert scratch_config["strategy"] == "finetune" and scratch_config["adapt_from"] == ""
    training = {t["name"]: t for t in json.loads((out / "eval.json").read_text())["training"]}
    assert doc["episodes_to_optimal"] == [training[name]["episodes_to_optimal"]]
    assert training[name]["episodes"] == 8 and training["grab-apple"]["episodes"] == 0
    row = doc["forward_transfer"]["kitchens"][0]
    scratch_doc = json.loads((scratch / "eval.json").read_text())
    scratch_optimal = row_is_optimal(scratch_doc["kitchens"][0])
    assert row["from_scratch"] == (scratch_doc["training"][0]["episodes_to_optimal"] if scratch_optimal else None)
    assert row["adapted"] == doc["episodes_to_optimal"][0]
    charged = [8 if e is None else e for e in (row["adapted"], row["from_scratch"])]
    assert row["FT"] == pytest.approx(1 - charged[0] / charged[1]) == doc["forward_transfer"]["mean"]
    assert (row["kitchen"], row["run"], doc["forward_transfer"]["budget"]) == (name, f"from-scratch/{name}", 8)
    assert main(["evaluate", str(scratch), "--no-episodes"]) in (0, 1)

    capsys.readouterr()
    main(["evaluate", str(out), "--no-episodes"])
    text = capsys.readouterr().out
    assert "\nbefore " in text and "success (new kitchens): P=" in text
    assert f"  {name[:14]:<14} adapted " in text and "mean FT=" in text
    assert "lost on the old kitchens (success, before minus end): grab-apple=0.00  coffee-on=" in text


@pytest.mark.parametrize("at", [3, 7, 15])
def test_an_interrupted_adaptation_run_resumes_without_run_to_the_same_files(source, adapted, tmp_path,
                                                                             interrupted_train, capsys, at):
    # 3: before the phase's first state (the resume starts again from start.pt); 7: after its round-5
    # state, with the copied memories to read back; 15: in the from-scratch run, after its round-5 state.
    run, new = source
    config, whole = adapted
    cut = tmp_path / "cut"
    interrupted_train(config, cut, at=at)
    assert (cut / "checkpoints" / "state.pt").is_file() == (at > 3)
    assert (cut / "from-scratch").is_dir() == (at > 8)
    away = run.with_name("run-away")
    run.rename(away)
    try:
        assert main(["train", "--resume", str(cut), "--no-progress"]) == 0
    finally:
        away.rename(run)
    assert "forward transfer: episodes to optimal" in capsys.readouterr().out
    name = Path(new).stem
    for path in (*FILES, f"memories/{name}.npz", f"from-scratch/{name}/metrics.csv",
                 f"from-scratch/{name}/checkpoints/policy-{name}.pt"):
        assert (cut / path).read_bytes() == (whole / path).read_bytes(), path


@pytest.mark.parametrize("damage", ["checkpoints/start.pt", "memories/grab-apple.npz"])
def test_a_resume_before_the_first_state_refuses_a_bad_start_and_leaves_metrics_as_they_were(
        source, adapted, tmp_path, interrupted_train, capsys, damage):
    config, _ = adapted
    cut = tmp_path / "cut"
    interrupted_train(config, cut, at=3)  # before the first state: the resume starts again from start.pt
    assert not (cut / "checkpoints" / "state.pt").is_file()
    (cut / damage).write_bytes((cut / damage).read_bytes()[:200])
    capsys.readouterr()
    before = _files(cut)
    assert main(["train", "--resume", str(cut), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and Path(damage).name in err[0], err
    assert _files(cut) == before


def test_the_same_adaptation_again_gives_the_same_files(source, adapted, tmp_path):
    config, whole = adapted
    train(config, tmp_path / "again")
    name = Path(source[1]).stem
    for path in (*FILES, f"memories/{name}.npz", f"from-scratch/{name}/metrics.csv"):
        assert (tmp_path / "again" / path).read_bytes() == (whole / path).read_bytes(), path


def test_ewc_from_a_run_without_anchors_anchors_each_old_kitchen_at_the_network_it_starts_from(source, tmp_path):
    run, new = source
    out = tmp_path / "ewc"
    assert main(_adapt(run, new, out, "--strategy", "ewc", "--seed", "3")) == 0
    config = json.loads((out / "config.json").read_text())
    assert (config["strategy"], config["seed"]) == ("ewc", 3)
    # The seed changes the phases and the baseline, not the network the run starts from.
    assert json.loads((out / "continual.json").read_text())["success"]["before"][:2] == [0.0, 1.0]
    start, _ = load_checkpoint(out / "checkpoints" / "start.pt", kind="adaptation-start")
    assert sorted(start["anchors"]) == ["0", "1"]
    weights = list(start["learner"]["online"].values())
    for anchor in start["anchors"].values():
        assert all(torch.equal(a, w) for a, w in zip(anchor["params"], weights, strict=True))
        assert all((f >= 0).all() for f in anchor["fisher"]) and any((f > 0).any() for f in anchor["fisher"])
    final, _ = load_checkpoint(out / "checkpoints" / "state.pt", kind="train-state")
    assert sorted(final["anchors"]) == ["0", "1", "2"]


def test_an_ewc_run_hands_on_its_anchors_and_an_adaptation_run_can_itself_be_continued(tmp_path):
    run = tmp_path / "run"
    train(TINY_EWC, run)
    first = tmp_path / "first"
    assert main(_adapt(run, "lights-off", first, "--episodes", "3")) == 0
    start, _ = load_checkpoint(first / "checkpoints" / "start.pt", kind="adaptation-start")
    state, _ = load_checkpoint(run / "checkpoints" / "state.pt", kind="train-state")
    assert sorted(start["anchors"]) == sorted(state["anchors"]) == ["0", "1"]
    for k in ("0", "1"):
        for part in ("params", "fisher"):
            assert all(torch.equal(a, b) for a, b in zip(start["anchors"][k][part], state["anchors"][k][part],
                                                         strict=True))

    # Continued again with replay: three inherited kitchens, whose memories are the first run's, no anchors,
    # and ewc's own settings back at their defaults.
    second = tmp_path / "second"
    assert main(_adapt(first, "open-fridge", second, "--episodes", "3", "--strategy", "replay")) == 0
    config = json.loads((second / "config.json").read_text())
    assert config["kitchens"] == [*OLD, "lights-off", "open-fridge"] and config["inherited"] == 3
    assert (config["strategy"], config["ewc_lambda"], config["fisher_batches"]) == ("replay", 100.0, 10)
    doc = json.loads((second / "continual.json").read_text())
    assert doc["inherited"] == [*OLD, "lights-off"] and doc["phases"] == ["open-fridge"]
    assert doc["success"]["before"][:3] == json.loads((first / "continual.json").read_text())["success"]["R"][-1]
    start, _ = load_checkpoint(second / "checkpoints" / "start.pt", kind="adaptation-start")
    assert start["anchors"] == {}
    for kitchen in (*OLD, "lights-off"):
        assert (second / "memories" / f"{kitchen}.npz").read_bytes() == \
            (first / "memories" / f"{kitchen}.npz").read_bytes()


def _copy(run: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    return copy


def _set_in_continual(run: Path, **changes) -> None:
    path = run / "continual.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **changes}))


DAMAGED = [
    (lambda run: _set_in_continual(run, complete=False), "continual.json: the run has not finished its phases"),
    (lambda run: (run / "continual.json").unlink(), "continual.json: missing"),
    (lambda run: (run / "memories" / "coffee-on.npz").unlink(), "coffee-on.npz: no such memory file"),
    (lambda run: (run / "memories" / "grab-apple.npz").write_bytes(b"PK\x03\x04 truncated"),
     "grab-apple.npz: corrupt or truncated memory file"),
    (lambda run: (run / "checkpoints" / "state.pt").unlink(), "state.pt: no such checkpoint"),
    (lambda run: (run / "checkpoints" / "state.pt").write_bytes((run / "checkpoints" / "state.pt").read_bytes()[:999]),
     "state.pt: corrupt checkpoint"),
    (lambda run: (run / "checkpoints" / "state.pt").write_bytes((run / "checkpoints" / "policy.pt").read_bytes()),
     "state.pt: holds a 'policy' checkpoint, expected 'train-state'"),
    (lambda run: (run / "config.json").unlink(), "not a training run (no config.json)"),
]


@pytest.mark.parametrize("damage, message", DAMAGED)
def test_a_run_that_cannot_be_continued_is_refused_with_one_line_and_nothing_written(
        source, tmp_path, capsys, damage, message):
    run, new = source
    copy = _copy(run, tmp_path)
    damage(copy)
    kept = _files(copy)
    assert main(_adapt(copy, new, tmp_path / "out")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists() and _files(copy) == kept


@pytest.mark.parametrize("flags, message", [
    (["--kitchens", "coffee-on"], "--kitchens: coffee-on already learned in"),
    (["--obs-mode", "egocentric"], "--obs-mode: "),
    (["--protocol", "per-kitchen"], "--from: continues a sequential run; drop --protocol per-kitchen"),
    (["--paper"], "--paper: an adaptation run takes its settings from RUN's config.json"),
    (["--restarts", "1"], "--restarts: only the distill strategy restarts"),
    (["--episodes", "0"], "--episodes: must be positive"),
    (["--out", "RUN/sub"], "lies in"),
    (["--out", "RUN"], "lies in"),
])
def test_flags_an_adaptation_run_cannot_take_are_refused_with_one_line_and_nothing_written(
        source, tmp_path, capsys, flags, message):
    run, new = source
    kept = _files(run)
    # The last of a repeated flag is the one argparse keeps.
    assert main(_adapt(run, new, tmp_path / "out", *(f.replace("RUN", str(run)) for f in flags))) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists() and _files(run) == kept


def test_run_is_refused_when_it_is_no_run_or_not_sequential_and_resume_refuses_from(source, adapted, tmp_path,
                                                                                      capsys):
    run, new = source
    _, whole = adapted
    scratch = whole / "from-scratch" / Path(new).stem
    for other, message in ((tmp_path / "nothing", "nothing: no such run directory"),
                           (scratch, "a per-kitchen run; --from continues a sequential run")):
        assert main(_adapt(other, "lights-off", tmp_path / "out")) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists()
    assert main(["train", "--resume", str(whole), "--from", str(run)]) == 2
    assert "drop --from" in capsys.readouterr().err


def test_adaptation_config_takes_runs_settings_and_the_flags_given(tmp_path, monkeypatch):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({**TINY_EWC.to_json(), "extra": {"trial": "t1"}}))
    (run / "continual.json").write_text(json.dumps({"complete": True}))
    monkeypatch.chdir(tmp_path)
    config = adaptation_config("run", ("lights-off", "open-fridge"), {"seed": 7, "episodes": 9, "strategy": "agem"})
    assert config.kitchens == (*OLD, "lights-off", "open-fridge") and config.inherited == 2
    assert config.adapt_from == str(run.resolve()) and config.extra == {}
    assert (config.seed, config.episodes, config.strategy) == (7, 9, "agem")
    assert (config.ewc_lambda, config.fisher_batches) == (100.0, 10)  # ewc's own fields, dropped with it
    assert (config.max_steps, config.buffer_size, config.memory_size) == (20, 500, 30)
    same = adaptation_config("run", ("lights-off",), {"obs_mode": "goal"})
    assert (same.strategy, same.ewc_lambda) == ("ewc", 5.0)
    # distill's command-line restarts and holding come with it, and go with it.
    distill = adaptation_config("run", ("lights-off",), {"strategy": "distill"})
    assert (distill.restarts, distill.distill_consolidate) == (2, 5000)
    (run / "config.json").write_text(json.dumps(distill.to_json() | {"kitchens": list(OLD), "inherited": 0,
                                                                      "adapt_from": ""}))
    back = adaptation_config("run", ("lights-off",), {"strategy": "replay"})
    assert (back.restarts, back.distill_consolidate, back.distill_weight) == (0, 0, 10.0)
    scratch = [(c.protocol, c.kitchens, c.seed, c.episodes, c.strategy, c.inherited, d.relative_to(tmp_path))
               for c, d in scratch_runs(config, tmp_path / "out")]
    assert scratch == [("per-kitchen", ("lights-off",), 7, 9, "finetune", 0, Path("out/from-scratch/lights-off")),
                       ("per-kitchen", ("open-fridge",), 7, 9, "finetune", 0, Path("out/from-scratch/open-fridge"))]


@pytest.mark.parametrize("changes, match", [
    ({"adapt_from": "/runs/a"}, r"inherited: must lie in \[1, 1\]"),
    ({"inherited": 1}, "inherited: only an adaptation run"),
    ({"adapt_from": "runs/a", "inherited": 1}, "adapt_from: must be an absolute path"),
    ({"adapt_from": "/runs/a", "inherited": 2}, r"inherited: must lie in \[1, 1\]"),
])
def test_the_config_refuses_an_adaptation_it_cannot_run(changes, match):
    with pytest.raises(ValueError, match=match):
        TrainConfig(**{**TINY_EWC.to_json(), **changes})
    with pytest.raises(ValueError, match="adapt_from: only the sequential protocol"):
        TrainConfig(kitchens=("lights-off",), adapt_from="/runs/a")


def _scratch_eval(out: Path, name: str, optimal: bool, to_optimal: int | None, episodes: int) -> None:
    path = out / "from-scratch" / name / "eval.json"
    path.parent.mkdir(parents=True)
    row = {"name": name, "success": optimal, "actions": 5 if optimal else 100, "fails": 0, "optimal_actions": 5}
    path.write_text(json.dumps({"kitchens": [row], "training": [{"name": name, "episodes": episodes,
                                                                  "episodes_to_optimal": to_optimal}]}))


def test_forward_transfer_charges_the_budget_to_a_run_never_optimal(tmp_path):
    config = TrainConfig(**{**TINY_EWC.to_json(), "kitchens": [*OLD, "lights-off", "open-fridge", "fridge-apple"],
                            "adapt_from": "/runs/a", "inherited": 2, "episodes": 50})
    (tmp_path / "continual.json").write_text(json.dumps({"episodes_to_optimal": [12, None, 30]}))
    _scratch_eval(tmp_path, "lights-off", True, 40, 40)
    _scratch_eval(tmp_path, "open-fridge", True, None, 25)  # optimal, kept from an earlier streak: its episodes
    _scratch_eval(tmp_path, "fridge-apple", False, None, 50)
    doc = forward_transfer(config, tmp_path)
    assert doc["budget"] == 50
    assert [(r["kitchen"], r["adapted"], r["from_scratch"], r["run"]) for r in doc["kitchens"]] == [
        ("lights-off", 12, 40, "from-scratch/lights-off"), ("open-fridge", None, 25, "from-scratch/open-fridge"),
        ("fridge-apple", 30, None, "from-scratch/fridge-apple")]
    assert [r["FT"] for r in doc["kitchens"]] == pytest.approx([1 - 12 / 40, 1 - 50 / 25, 1 - 30 / 50])
    assert doc["mean"] == pytest.approx((0.7 - 1.0 + 0.4) / 3)
    # With restarts a phase may take episodes x (1 + restarts): one never optimal is charged all of them.
    restarting = replace(config, strategy="distill", ewc_lambda=100.0, fisher_batches=10, until_optimal=True,
                         restarts=2)
    again = forward_transfer(restarting, tmp_path)
    assert again["budget"] == 150
    assert [r["FT"] for r in again["kitchens"]] == pytest.approx([1 - 12 / 40, 1 - 150 / 25, 1 - 30 / 150])
