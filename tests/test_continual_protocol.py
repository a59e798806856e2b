from __future__ import annotations

import itertools
import json
import subprocess
import sys
from dataclasses import replace

import pytest
import torch

from agent.checkpoint import load_checkpoint
from agent.config import STRATEGIES, TrainConfig, cli_values
from agent.memories import load_memory
from agent.qnetwork import QNetwork
from agent.train import resume, train

# Two close kitchens (both optimum 3), tiny phases, a checkpoint every two episodes, no early stop.
SEQ = TrainConfig(kitchens=("grab-apple", "coffee-on"), protocol="sequential", obs_mode="goal", episodes=3,
                  max_steps=20, checkpoint_interval=2, buffer_size=500, memory_size=30, batch_size=16,
                  learning_starts=16)


def _rows(run) -> list[list[str]]:
    return [row.split(",")[:2] for row in (run / "metrics.csv").read_text().splitlines()[1:]]


def test_a_sequential_run_trains_one_network_through_its_phases_and_scores_every_kitchen_after_each(tmp_path):
    config = replace(SEQ, repeat=2, strategy="replay", probe_interval=10)
    doc = train(config, tmp_path / "run")
    run = tmp_path / "run"
    # Each phase's episodes, in order; a repeated kitchen goes on counting its episodes.
    assert _rows(run) == [[k, str(e)] for k, es in (("grab-apple", (1, 2, 3)), ("coffee-on", (1, 2, 3)),
                                                   ("grab-apple", (4, 5, 6)), ("coffee-on", (4, 5, 6))) for e in es]
    continual = json.loads((run / "continual.json").read_text())
    assert continual["phases"] == ["grab-apple", "coffee-on", "grab-apple", "coffee-on"] and continual["complete"]
    for score in ("success", "optimal_ratio"):
        assert len(continual[score]["R"]) == 4 and all(len(row) == 2 for row in continual[score]["R"])
        assert set(continual[score]) == {"R", "baseline", "P", "F", "BWT", "FWT"}
    # The probe measures every tenth update of the phases that follow an earlier kitchen's.
    raised = continual["loss_raised"]
    assert raised["phases"][0] == {"probed": 0, "raised": 0} and len(raised["phases"]) == 4
    assert raised["probed"] == sum(p["probed"] for p in raised["phases"]) > 0
    assert 0 <= raised["raised"] <= raised["probed"] and raised["fraction"] == raised["raised"] / raised["probed"]
    # The last row is the final network, which eval.json evaluates from the run's one policy file.
    last = continual["evaluations"]["phases"][-1]
    assert [(r["actions"], r["fails"]) for r in last] == [(k["actions"], k["fails"]) for k in doc["kitchens"]]
    assert sorted(p.name for p in (run / "checkpoints").glob("policy*.pt")) == ["policy.pt"]
    weights, policy = load_checkpoint(run / "checkpoints" / "policy.pt", kind="policy")
    for name in ("grab-apple", "coffee-on"):
        memory = load_memory(run / "memories" / f"{name}.npz", "goal", n_actions=policy["n_actions"], n_step=1)
        assert len(memory) == 30
    # The last phase's teacher: the final network's Q-values at each observation of its test rollout.
    teacher = memory.teacher
    assert len(teacher.obs) == last[1]["actions"]
    network = QNetwork(teacher.obs.shape[1], policy["n_actions"], config.hidden)
    network.load_state_dict(weights["online"])
    with torch.no_grad():
        assert torch.allclose(network(torch.from_numpy(teacher.obs)), torch.from_numpy(teacher.q))
    from PIL import Image

    from agent.continual_plots import CONTINUAL_FIGURES, phase_labels

    assert phase_labels(continual) == ["untrained", "1 grab-apple", "2 coffee-on", "3 grab-apple", "4 coffee-on"]
    for name in CONTINUAL_FIGURES:
        with Image.open(run / "plots" / name) as image:
            assert image.format == "PNG" and image.width > 300
    # Two passes return to each kitchen's clock: the run's clock counts each once.
    assert doc["wall_clock_s"] == pytest.approx(sum(t["wall_clock_s"] for t in doc["training"]), abs=2e-3)


@pytest.mark.parametrize("strategy, episodes", [("agem", 5), ("gem", 5), ("replay", 3), ("finetune", 3), ("ewc", 3),
                                                  ("distill", 5)])
def test_an_interrupted_sequential_run_resumes_to_the_same_metrics_and_continual_record(
        tmp_path, interrupted_train, strategy, episodes):
    # The fourth episode is in phase 0 after its round-2 state (5 episodes a phase), or the first of phase 1
    # after phase 0's memory and state were written (3 a phase).
    config = replace(SEQ, strategy=strategy, episodes=episodes)
    train(config, tmp_path / "whole")
    interrupted_train(config, tmp_path / "cut")
    resume(tmp_path / "cut")
    for name in ("metrics.csv", "continual.json", "memories/grab-apple.npz", "memories/coffee-on.npz"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name


@pytest.mark.parametrize("strategy", ["agem", "gem", "ewc", "replay", "distill"])
def test_a_sequential_run_cut_mid_way_through_its_second_phase_resumes_to_the_same_files(
        tmp_path, interrupted_train, strategy):
    # 5 episodes a phase, a state every 2: the ninth episode is phase 1's fourth, after its round-2
    # state, with an earlier kitchen's memory (and anchor) to restore and the probe counting every
    # third update.
    config = replace(SEQ, strategy=strategy, episodes=5, probe_interval=3)
    assert not config.until_optimal
    train(config, tmp_path / "whole")
    interrupted_train(config, tmp_path / "cut", at=9)
    _, meta = load_checkpoint(tmp_path / "cut" / "checkpoints" / "state.pt", kind="train-state")
    assert (meta["phase"], meta["round"]) == (1, 2) and meta["continual"]["raised"][1][0] > 0
    resume(tmp_path / "cut")
    for name in ("metrics.csv", "continual.json", "memories/grab-apple.npz", "memories/coffee-on.npz",
                 "checkpoints/policy.pt"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name


def test_strategies_train_differently_once_an_earlier_kitchen_has_a_memory(tmp_path):
    first, weights = {}, {}
    for strategy in STRATEGIES:
        train(replace(SEQ, strategy=strategy), tmp_path / strategy)
        first[strategy] = (tmp_path / strategy / "metrics.csv").read_text().splitlines()[1:4]
        state, _ = load_checkpoint(tmp_path / strategy / "checkpoints" / "policy.pt", kind="policy")
        weights[strategy] = torch.cat([v.reshape(-1) for v in state["online"].values()])
    # The first phase has no earlier kitchen: every strategy plays it alike; the second learns apart.
    assert all(first[s] == first["finetune"] for s in STRATEGIES)
    assert all(not torch.equal(weights[a], weights[b]) for a, b in itertools.combinations(STRATEGIES, 2))


@pytest.mark.parametrize("changes, match", [
    ({"obs_mode": "paper"}, "obs_mode: the sequential protocol needs"),
    ({"restarts": 1}, "restarts: only the distill strategy restarts"),
    ({"eval_target": True}, "eval_target: the sequential protocol judges the online network"),
    ({"strategy": "agem", "fast_update": True}, "fast_update: the agem strategy works on autograd's gradients"),
    ({"strategy": "ewc", "fast_update": True}, "fast_update: the ewc strategy works on autograd's gradients"),
    ({"strategy": "pnn"}, "strategy: 'pnn' is not one of finetune, replay, agem, gem, ewc"),
    ({"strategy": "gem", "fast_update": True}, "fast_update: the gem strategy works on autograd's gradients"),
    ({"strategy": "distill", "fast_update": True}, "fast_update: the distill strategy works on autograd's"),
    ({"strategy": "replay", "distill_weight": 1.0}, "distill_weight: only the distill strategy has one"),
    ({"strategy": "distill", "distill_weight": 0.0}, "distill_weight: must be positive"),
    ({"strategy": "ewc", "distill_margin": 0.0}, "distill_margin: only the distill strategy has one"),
    ({"strategy": "distill", "distill_margin": -0.1}, "distill_margin: must not be negative"),
    ({"protocol": "multitask", "memory_size": 1000, "distill_weight": 1.0}, "distill_weight: only the sequential"),
    ({"strategy": "ewc", "ewc_lambda": -1.0}, "ewc_lambda: must not be negative"),
    ({"repeat": 0}, "repeat: must be positive"),
    ({"memory_size": 0}, "memory_size: must be positive"),
    ({"protocol": "per-kitchen", "obs_mode": "paper", "strategy": "replay"}, "strategy: only the sequential"),
    ({"protocol": "multitask", "repeat": 2}, "repeat: only the sequential"),
    ({"protocol": "per-kitchen", "obs_mode": "paper", "memory_size": 10}, "memory_size: only the sequential"),
    # SEQ's memory_size is 30: back at its default, the next field is the one refused.
    ({"protocol": "multitask", "memory_size": 1000, "probe_interval": 5}, "probe_interval: only the sequential"),
    ({"protocol": "per-kitchen", "obs_mode": "paper", "memory_size": 1000, "ewc_lambda": 5.0},
     "ewc_lambda: only the sequential"),
    ({"protocol": "multitask", "memory_size": 1000, "fisher_batches": 2}, "fisher_batches: only the sequential"),
    ({"strategy": "replay", "ewc_lambda": 5.0}, "ewc_lambda: only the ewc strategy has one .* strategy 'replay'"),
    ({"strategy": "agem", "fisher_batches": 2}, "fisher_batches: only the ewc strategy has one"),
    ({"kitchens": ("grab-apple",)}, "kitchens: the sequential protocol needs at least two kitchens"),
    ({"kitchens": ("grab-apple",), "repeat": 3}, "kitchens: the sequential protocol needs at least two kitchens"),
])
def test_settings_the_sequential_protocol_cannot_honour_are_refused(changes, match):
    with pytest.raises(ValueError, match=match):
        replace(SEQ, **changes)


def test_the_sequential_fields_at_their_defaults_are_accepted_by_every_protocol():
    for protocol, obs_mode in (("per-kitchen", "paper"), ("multitask", "goal")):
        TrainConfig(protocol=protocol, obs_mode=obs_mode, memory_size=1000, probe_interval=100, ewc_lambda=100.0,
                    fisher_batches=10)
    replace(SEQ, strategy="ewc", ewc_lambda=5.0, fisher_batches=2)


# The command line's distill defaults on two close kitchens, each attempt restarted when not yet
# solved after 3 of its 60 episodes.
RESTARTING = TrainConfig(**{**cli_values("sequential", strategy="distill"), "kitchens": ("grab-apple", "coffee-on"),
                            "strategy": "distill", "episodes": 60, "restarts": 1, "restart_unsolved": 0.05,
                            "checkpoint_interval": 5})


def test_a_restarted_distill_phase_gets_the_earlier_kitchen_back_from_its_teacher(tmp_path):
    held, lost, restored = tmp_path / "held", tmp_path / "lost", tmp_path / "restored"
    doc = train(replace(RESTARTING, distill_consolidate=0), held)
    # A teacher too weak to matter: the restart's fresh network knows nothing of grab-apple...
    weak = replace(RESTARTING, distill_weight=1e-6)
    train(replace(weak, distill_consolidate=0), lost)
    # ...until the phase ends by holding every teacher's greedy actions.
    train(weak, restored)
    assert [(k["name"], k["restarts"]) for k in doc["training"]] == [("grab-apple", 1), ("coffee-on", 1)]
    continual = json.loads((held / "continual.json").read_text())
    assert continual["success"]["R"] == [[1.0, 0.0], [1.0, 1.0]] and "held" not in continual
    assert json.loads((lost / "continual.json").read_text())["success"]["R"][1] == [0.0, 1.0]
    back = json.loads((restored / "continual.json").read_text())
    assert back["success"]["R"][1] == [1.0, 1.0]
    assert all(h["held"] for h in back["held"]) and len(back["held"]) == 2
    assert 0 < back["held"][1]["steps"] <= RESTARTING.distill_consolidate
    # The phase's episodes to optimal count its first attempt's episodes too.
    assert continual["episodes_to_optimal"] == [k["episodes_to_optimal"] for k in doc["training"]]
    assert continual["episodes_to_optimal"][1] > 3


def test_a_distill_run_interrupted_in_a_restarted_attempt_resumes_to_the_same_record(tmp_path, interrupting):
    doc = train(RESTARTING, tmp_path / "whole")
    first_phase = doc["training"][0]["episodes"]
    # coffee-on restarts after its third episode: the cut falls in its second attempt, after a checkpoint.
    assert doc["training"][1]["restarts"] == 1 and doc["training"][1]["episodes"] > 12
    with interrupting(first_phase + 12), pytest.raises(KeyboardInterrupt):
        train(RESTARTING, tmp_path / "cut")
    resume(tmp_path / "cut")
    for name in ("metrics.csv", "continual.json", "memories/grab-apple.npz", "memories/coffee-on.npz"):
        assert (tmp_path / "cut" / name).read_bytes() == (tmp_path / "whole" / name).read_bytes(), name


def test_the_command_lines_sequential_defaults_have_no_restarts_and_the_old_digests_stay():
    values = cli_values("sequential")
    assert values["restarts"] == 0 and values["eval_target"] is False and values["obs_mode"] == "goal"
    # Distillation alone restarts, as the per-kitchen defaults do.
    assert cli_values("sequential", strategy="distill")["restarts"] == cli_values()["restarts"] == 2
    assert cli_values("sequential", strategy="replay")["restarts"] == 0
    assert cli_values("sequential", strategy="distill")["distill_consolidate"] == 5000
    assert "distill_consolidate" not in cli_values("sequential", strategy="ewc")
    TrainConfig(**values)
    assert TrainConfig().digest() == "418302664bf079a2"
    old = TrainConfig().to_json()
    for name in ("strategy", "repeat", "memory_size", "probe_interval", "ewc_lambda", "fisher_batches"):
        del old[name]
    assert TrainConfig.from_json(old).digest() == TrainConfig().digest()
    assert replace(SEQ, memory_size=10).digest() != SEQ.digest()


def test_per_kitchen_training_never_imports_scipy(tmp_path):
    # GEM alone needs SciPy; it is imported when GEM first projects, not by the learner's modules.
    code = ("import sys; from agent.config import TrainConfig; from agent.train import train; "
            "train(TrainConfig(kitchens=('grab-apple',), episodes=2, max_steps=10, batch_size=8, learning_starts=8, "
            f"buffer_size=50), {str(tmp_path / 'run')!r}); print('scipy' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines()[-1] == "False", result.stdout


TWO_CLOSE = {**cli_values("sequential"), "kitchens": ("grab-apple", "coffee-on"), "eps_decay": 300.0,
             "episodes": 80, "max_steps": 30, "plateau": 0, "buffer_size": 2000, "memory_size": 300}
"""A short sequence in which fine-tuning forgets its first kitchen."""


@pytest.mark.slow
def test_finetuning_on_a_second_kitchen_forgets_the_first(tmp_path):
    train(TrainConfig(**TWO_CLOSE), tmp_path / "run")
    success = json.loads((tmp_path / "run" / "continual.json").read_text())["success"]
    # grab-apple is optimal when its phase ends, and lost by the end of coffee-on's: F is 0.5, the most
    # two kitchens allow (the last one's own phase contributes 0).
    assert success["R"][0][0] == 1.0 and success["R"][1][0] == 0.0 and success["F"] == 0.5


@pytest.mark.slow
def test_distillation_keeps_the_first_kitchen_that_finetuning_forgets(tmp_path):
    train(TrainConfig(**{**TWO_CLOSE, "strategy": "distill"}), tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "continual.json").read_text())
    # The same sequence and seed as above: grab-apple's test rollout is held, step for step.
    assert doc["success"]["R"][0][0] == doc["success"]["R"][1][0] == 1.0 and doc["success"]["F"] == 0.0
    first, last = (phase[0] for phase in doc["evaluations"]["phases"])
    assert (first["actions"], first["fails"]) == (last["actions"], last["fails"]) == (3, 0)
