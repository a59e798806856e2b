from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from agent.config import TrainConfig
from agent.exploration import CountBonus
from agent.train import Trainer, resume, train


def test_a_count_bonus_decays_as_an_observations_count_grows():
    bonus = CountBonus(0.2)
    seen, other = np.eye(4, dtype=np.float32)[0], np.eye(4, dtype=np.float32)[1]
    paid = [bonus(seen) for _ in range(4)]
    assert paid == pytest.approx([0.2 / math.sqrt(n) for n in (1, 2, 3, 4)])
    assert bonus(other) == pytest.approx(0.2)  # a new observation is paid in full
    assert len(bonus) == 2


def test_a_zero_bonus_pays_and_counts_nothing():
    bonus = CountBonus(0.0)
    assert bonus(np.ones(3, dtype=np.float32)) == 0.0
    assert len(bonus) == 0


def test_counts_round_trip_and_a_damaged_state_is_refused():
    bonus = CountBonus(1.0)
    for i in (0, 1, 1, 2, 2, 2):
        bonus(np.eye(3, dtype=np.float32)[i])
    copy = CountBonus(1.0)
    copy.load_state_dict(bonus.state_dict())
    assert copy.counts == bonus.counts
    assert copy(np.eye(3, dtype=np.float32)[2]) == pytest.approx(1 / 2)
    with pytest.raises(ValueError, match="one length"):
        copy.load_state_dict({"keys": np.arange(2), "counts": np.ones(3, dtype=np.int64)})


TINY = TrainConfig(kitchens=("grab-apple",), episodes=5, max_steps=25, checkpoint_interval=2, buffer_size=500,
                   count_bonus=0.1)


def test_the_bonus_reaches_the_stored_rewards_paid_per_arrival(tmp_path):
    from agent.stopping import KitchenProgress
    from kitchen_sim.env.kitchen_env import KitchenEnv

    # No learning, so both runs take the same actions: the stored rewards differ by the bonus alone.
    stored = {}
    for name, scale in (("bonus", 0.1), ("plain", 0.0)):
        config = replace(TINY, count_bonus=scale, learning_starts=10**6)
        trainer = Trainer(config, tmp_path / name)
        env = KitchenEnv("grab-apple")
        trainer.kitchens = [KitchenProgress("grab-apple", optimal_actions=3)]
        trainer.start_phase(int(env.action_space.n))
        trainer.play_episode(0, env)
        env.close()
        size = len(trainer.buffer)
        stored[name] = {f: getattr(trainer.buffer, f)[:size].copy() for f in ("rewards", "next_obs")}
    counts: dict[bytes, int] = {}
    for i, nxt in enumerate(stored["bonus"]["next_obs"]):
        counts[nxt.tobytes()] = counts.get(nxt.tobytes(), 0) + 1
        extra = stored["bonus"]["rewards"][i] - stored["plain"]["rewards"][i]
        assert extra == pytest.approx(0.1 / math.sqrt(counts[nxt.tobytes()]), abs=1e-6)
    assert max(counts.values()) > 1  # some observation was reached again, and paid less


def test_a_resumed_run_keeps_its_counts(tmp_path, interrupted_train):
    train(TINY, tmp_path / "whole")
    interrupted_train(TINY, tmp_path / "cut")
    restored = Trainer(TINY, tmp_path / "cut")
    restored.load_state()
    # The round-2 checkpoint counted one arrival per step of the two episodes before it.
    with open(tmp_path / "whole" / "metrics.csv", newline="") as f:
        steps = [int(row["actions"]) for row in csv.DictReader(f)]
    assert sum(restored.bonus.counts.values()) == sum(steps[:2])
    resume(tmp_path / "cut")
    assert (tmp_path / "cut" / "metrics.csv").read_text() == (tmp_path / "whole" / "metrics.csv").read_text()
