"""Learner throughput: our Double-DQN, its default and its fast update, against Stable-Baselines3's DQN.

All three train on the same KitchenSim kitchen with the paper's hyper-parameters: an MLP 64-64, batch 64,
replay 10,000, Adam lr 1e-4 (amsgrad), gamma 0.99, one gradient step per env step, a soft target update
tau = 0.002 after every step, and learning from the 64th step. "readable" is the default update
(autograd and ``torch.optim.Adam``), "fast" the opt-in ``TrainConfig.fast_update`` (a hand-written
forward and backward pass). The figure is env steps per second while training, on one thread; the
three are measured in turn, ``--repeats`` times, in one process. A ratio to SB3 is the median of the
ratios within each repeat, so that a change in the machine's load between repeats cancels out.

Needs the optional extra: ``pip install -e .[bench]`` (stable-baselines3).

    python benchmarks/learner_throughput.py [--steps 5000] [--kitchen grab-apple] [--repeats 2]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from functools import partial

import gymnasium
import torch

import kitchen_sim
from agent.throughput import learner_steps_per_s
from kitchen_sim.scenes import BUNDLED


def sb3(kitchen: str, steps: int, seed: int) -> float:
    """Train Stable-Baselines3's DQN with the same hyper-parameters and return env steps per second.

    Args:
        kitchen: A bundled kitchen name.
        steps: Env steps to time, after 200 untimed ones.
        seed: SB3's seed.

    Returns:
        Env steps per second during training.
    """
    from stable_baselines3 import DQN  # the optional bench extra, needed only here

    env = gymnasium.make(BUNDLED[kitchen].env_id)
    model = DQN("MlpPolicy", env, learning_rate=1e-4, buffer_size=10_000, learning_starts=64, batch_size=64,
                tau=0.002, gamma=0.99, train_freq=1, gradient_steps=1, target_update_interval=1,
                exploration_fraction=0.05, exploration_initial_eps=0.9, exploration_final_eps=0.003,
                policy_kwargs={"net_arch": [64, 64], "optimizer_kwargs": {"amsgrad": True}}, device="cpu", seed=seed)
    model.learn(total_timesteps=200)  # warm-up, as for ours
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def main() -> None:
    """Measure the three learners in turn and print their medians and ratios to SB3."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--kitchen", default="grab-apple", choices=kitchen_sim.KITCHEN_NAMES)
    parser.add_argument("--repeats", type=int, default=2, help="alternating measurements of each, median reported")
    args = parser.parse_args()
    torch.set_num_threads(1)
    learners: dict[str, Callable[[str, int, int], float]] = {
        "ours, readable": learner_steps_per_s,
        "ours, fast_update": partial(learner_steps_per_s, fast_update=True),
        "SB3 DQN": sb3,
    }
    figures: dict[str, list[float]] = {name: [] for name in learners}
    # Alternating the learners spreads any change in the machine's load over all three.
    for repeat in range(args.repeats):
        for name, measure in learners.items():
            figures[name].append(measure(args.kitchen, args.steps, repeat))
    print(f"kitchen {args.kitchen}, {args.steps} training steps x {args.repeats}, torch threads 1")
    for name, values in figures.items():
        ratio = statistics.median(v / sb3_v for v, sb3_v in zip(values, figures["SB3 DQN"], strict=True))
        print(f"{name:<18} {statistics.median(values):>7,.0f} env steps/s  {ratio:>5.2f}x SB3"
              f"  (runs: {', '.join(f'{v:,.0f}' for v in values)})")


if __name__ == "__main__":
    main()
