"""Learner throughput: our Double-DQN against Stable-Baselines3's DQN, side by side in one run.

Both train on the same KitchenSim kitchen with the paper's hyper-parameters: an MLP 64-64, batch 64,
replay 10,000, Adam lr 1e-4 (amsgrad), gamma 0.99, one gradient step per env step, a soft target update
tau = 0.002 after every step, and learning from the 64th step. The figure is env steps per second
while training, on one thread.

Needs the optional extra: ``pip install -e .[bench]`` (stable-baselines3).

    python benchmarks/learner_throughput.py [--steps 5000] [--kitchen grab-apple] [--repeats 2]
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium
import torch

import kitchen_sim
from agent.throughput import learner_steps_per_s
from kitchen_sim.kitchens import BUNDLED


def ours(kitchen: str, steps: int, seed: int) -> float:
    return learner_steps_per_s(kitchen, steps, seed)


def sb3(kitchen: str, steps: int, seed: int) -> float:
    from stable_baselines3 import DQN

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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--kitchen", default="grab-apple", choices=kitchen_sim.KITCHEN_NAMES)
    parser.add_argument("--repeats", type=int, default=2, help="alternating measurements of each, median reported")
    args = parser.parse_args()
    torch.set_num_threads(1)
    figures: dict[str, list[float]] = {"ours (Double DQN)": [], "SB3 DQN": []}
    for repeat in range(args.repeats):
        figures["ours (Double DQN)"].append(ours(args.kitchen, args.steps, repeat))
        figures["SB3 DQN"].append(sb3(args.kitchen, args.steps, repeat))
    medians = {name: statistics.median(values) for name, values in figures.items()}
    print(f"kitchen {args.kitchen}, {args.steps} training steps x {args.repeats}, torch threads 1")
    for name, values in figures.items():
        print(f"{name:<20} {medians[name]:>8,.0f} env steps/s  (runs: {', '.join(f'{v:,.0f}' for v in values)})")
    ratio = medians["ours (Double DQN)"] / medians["SB3 DQN"]
    print(f"ratio ours / SB3     {ratio:>8.2f}x")


if __name__ == "__main__":
    main()
