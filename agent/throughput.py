"""Learner throughput: env steps per second while training, the figure compared with other learners."""

from __future__ import annotations

import tempfile
import time

import torch

from agent.config import TrainConfig
from agent.stopping import KitchenProgress
from agent.train import Trainer
from kitchen_sim.env.kitchen_env import KitchenEnv


def learner_steps_per_s(kitchen: str = "grab-apple", steps: int = 5000, seed: int = 0, *,
                        fast_update: bool = False) -> float:
    """Train on one kitchen with the paper's hyper-parameters and return env steps per second.

    One gradient step per env step, on one thread; the first episode (cache and kernel warm-up) is
    not timed.

    Args:
        kitchen: A kitchen name or spec path.
        steps: Env steps to time.
        seed: Run seed.
        fast_update: Time the opt-in hand-written update (`TrainConfig.fast_update`) instead of the
            default autograd one.

    Returns:
        Env steps per second during training.
    """
    torch.set_num_threads(1)
    config = TrainConfig(kitchens=(kitchen,), episodes=10**6, seed=seed, fast_update=fast_update)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(config, tmp)
        env = KitchenEnv.from_config(config.env_config(kitchen))
        trainer.kitchens = [KitchenProgress(kitchen, optimal_actions=0)]
        trainer.start_phase(int(env.action_space.n))
        trainer.play_episode(0, env)
        start_t, start = trainer.t, time.perf_counter()
        while trainer.t - start_t < steps:
            trainer.play_episode(0, env)
        elapsed = time.perf_counter() - start
        env.close()
    return (trainer.t - start_t) / elapsed
