"""Train Stable-Baselines3 DQN on a kitchen's trainable Gymnasium id and compare its greedy policy with the planner.

    pip install -e ".[bench]"          # stable-baselines3
    python examples/sb3_train.py --kitchen grab-apple --steps 50000 --seed 0
    python examples/sb3_train.py --kitchen coffee-on --steps 50000 --seed 1

The env is ``KitchenSim/<Name>-Train-v0`` made with no other arguments (potential reward, random
starts, goal observation; see docs/sb3.md), exactly as a user of SB3 would make it. Every
``--score-every`` steps the greedy (deterministic) policy is scored on the fixed start and ten
random starts of its own, and the best-scoring weights are kept. After training, the last and the
kept policy each play once from the kitchen's fixed start, to compare with the planner's optimum,
and once from each of ``--eval-starts`` random starts (reset seeds 1, 2, ...). The script prints one
JSON object; its exit code is 0 when the kept policy completes the task from the fixed start, else 1.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from typing import Any

import gymnasium
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

import kitchen_sim
from kitchen_sim.planner.search import plan

LEARNING_RATE = 1e-3
"""Adam's step size at the start; it decays linearly to 0 over the run."""
GAMMA = 0.99
"""The discount of the trainable ids' potential reward: the learner must discount by the same."""
SELECTION_SEEDS = range(1001, 1011)
"""Reset seeds of the random starts that choose the kept policy, apart from the reported ones (1, 2, ...)."""


def make_model(env: gymnasium.Env, steps: int, seed: int) -> DQN:
    """Build an SB3 DQN with settings measured to solve grab-apple and coffee-on (docs/sb3.md).

    Args:
        env: The training env.
        steps: The env steps it will train for: exploration decays over the first 30 % of them.
        seed: Seeds SB3's torch, numpy and action-space generators and the env's first reset.

    Returns:
        The untrained model.
    """
    return DQN(
        "MlpPolicy", env, seed=seed, gamma=GAMMA, device="cpu", verbose=0,
        policy_kwargs={"net_arch": [128, 128]},
        # A rate decaying to 0 and a buffer with room for every transition of the run: with a constant
        # rate and 20,000 transitions (the early exploration overwritten) the greedy policy solved
        # grab-apple at 8,000-24,000 steps and failed from 28,000 on (docs/sb3.md, tuning run B).
        learning_rate=lambda remaining: LEARNING_RATE * remaining,
        buffer_size=steps,
        learning_starts=1_000, batch_size=64, train_freq=1, gradient_steps=1,
        # Three-step returns carry the completion reward back along the path three times as fast.
        n_steps=3,
        # A soft target update every step, instead of SB3's hard copy every 10,000 steps.
        target_update_interval=1, tau=0.005,
        exploration_fraction=0.3, exploration_final_eps=0.02,
    )


def greedy_episode(model: DQN, env: gymnasium.Env, seed: int, start: str) -> tuple[bool, int]:
    """Play one episode with the deterministic policy.

    Args:
        model: The trained model.
        env: A trainable-id env (it truncates at 100 actions).
        seed: The reset seed, which draws a random start.
        start: ``fixed`` or ``random``.

    Returns:
        ``(completed, actions)``: whether the task was completed, and after how many actions the
        episode ended.
    """
    obs, _ = env.reset(seed=seed, options={"start": start})
    actions = 0
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(int(action))
        actions += 1
        if terminated or truncated:
            return bool(terminated), actions


def evaluate(model: DQN, env: gymnasium.Env, seeds: range) -> dict[str, Any]:
    """Play the greedy policy from the fixed start and from a random start per seed.

    Args:
        model: The model.
        env: A trainable-id env.
        seeds: Reset seeds of the random starts.

    Returns:
        ``{"fixed_start": {"completed", "actions"}, "random_starts": {"tried", "completed", "mean_actions"},
        "actions": n}``, where ``actions`` sums every episode's length (an episode that never completes
        counts its 100 actions): lower is better.
    """
    done, actions = greedy_episode(model, env, 0, "fixed")
    tries = [greedy_episode(model, env, seed, "random") for seed in seeds]
    completed = [n for ok, n in tries if ok]
    return {
        "fixed_start": {"completed": done, "actions": actions},
        "random_starts": {"tried": len(tries), "completed": len(completed),
                          "mean_actions": round(sum(completed) / len(completed), 1) if completed else None},
        "actions": actions + sum(n for _, n in tries),
    }


class KeepBest(BaseCallback):
    """Score the greedy policy every so many steps and keep the weights of the best score.

    DQN's greedy policy of the last step is not its best: the same run can solve a kitchen at one
    evaluation and fail at the next (docs/sb3.md). Scoring only reads the network and plays in an env
    of its own, so the training run is the same with or without it.
    """

    def __init__(self, env: gymnasium.Env, every: int) -> None:
        """Create the callback.

        Args:
            env: The env to score in; its resets are seeded, so its state does not matter.
            every: Env steps between scores.
        """
        super().__init__()
        self.env = env
        self.every = every
        self.best: int | None = None
        self.best_step = 0
        self.weights: dict[str, torch.Tensor] = {}

    def _score(self) -> None:
        score = evaluate(self.model, self.env, SELECTION_SEEDS)["actions"]
        # Ties go to the later network, which has trained on more.
        if self.best is None or score <= self.best:
            self.best, self.best_step = score, self.num_timesteps
            self.weights = copy.deepcopy(self.model.policy.state_dict())

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self._score()
        return True

    def _on_training_end(self) -> None:
        # The last network is always a candidate, whether or not the run ended on a scoring step.
        if self.num_timesteps % self.every:
            self._score()


def main(argv: list[str] | None = None) -> int:
    """Train, evaluate and print the measurements as JSON.

    Args:
        argv: Command-line arguments (default: ``sys.argv[1:]``).

    Returns:
        0 if the kept greedy policy completes the task from the fixed start, else 1.
    """
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kitchen", default="grab-apple", choices=kitchen_sim.KITCHEN_NAMES)
    parser.add_argument("--steps", type=int, default=50_000, help="env steps to train for")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-starts", type=int, default=20, help="random starts the final policies are tried from")
    parser.add_argument("--score-every", type=int, default=2_500, help="env steps between scores of the greedy policy")
    args = parser.parse_args(argv)
    if min(args.steps, args.score_every) < 1 or args.eval_starts < 0:
        parser.error("--steps and --score-every must be at least 1, --eval-starts at least 0")
    # The network is small: one thread is faster than two that contend with the env on a small machine.
    torch.set_num_threads(1)
    env_id = kitchen_sim.env_id(args.kitchen, "-Train")
    env = gymnasium.make(env_id)
    test = gymnasium.make(env_id)
    model = make_model(env, args.steps, args.seed)
    keeper = KeepBest(test, args.score_every)
    began = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=keeper)
    wall = time.perf_counter() - began
    reported = range(1, args.eval_starts + 1)
    last = evaluate(model, test, reported)
    model.policy.load_state_dict(keeper.weights)
    kept = {**evaluate(model, test, reported), "step": keeper.best_step}
    result: dict[str, Any] = {
        "kitchen": args.kitchen, "id": env_id, "seed": args.seed, "steps": args.steps,
        "wall_clock_s": round(wall, 1), "optimal": plan(args.kitchen).length, "last": last, "kept": kept,
    }
    print(json.dumps(result))
    return 0 if kept["fixed_start"]["completed"] else 1


if __name__ == "__main__":
    sys.exit(main())
