"""Training runs: the per-kitchen protocol (Algorithm 2) and the multitask protocol.

A run is a sequence of phases. Each phase trains one fresh `DoubleDQN` with its own replay buffer and
epsilon schedule: per-kitchen has one phase per kitchen, multitask one phase whose rounds play one
episode of every kitchen in turn. Each phase seeds torch and its numpy generator from the run's seed
and the phase's name, so a kitchen trains the same whether or not other kitchens come before it.

After every ``eval_interval`` rounds the greedy policy is rolled out from each kitchen's fixed start
and compared with the planner's optimal length. The best policy so far is saved (ties go to the
newest); with ``until_optimal`` the phase ends after ``patience`` optimal evaluations in a row.
Resumable state is saved every ``checkpoint_interval`` rounds and when a phase ends; ``resume``
truncates ``metrics.csv`` to that state and replays the rest exactly.
"""

from __future__ import annotations

import json
import os
import sys
import time
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import torch
from tqdm import tqdm

from agent.checkpoint import load_checkpoint, save_checkpoint
from agent.config import TrainConfig, epsilon
from agent.evaluate import Rollout, evaluate_run, greedy_rollout, is_optimal
from agent.learner import DoubleDQN
from agent.plots import write_plots
from agent.policy import POLICY_KIND
from agent.replay_buffer import ReplayBuffer
from agent.rundir import CONFIG, EVAL, METRICS, STATE, kitchen_names, policy_path, read_config
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.env.encoding import obs_size
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.store import run_plans

METRIC_FIELDS = ("kitchen", "episode", "return", "avg_return_100", "goals", "actions", "fails", "epsilon", "success",
                 "eval_actions", "eval_fails")
STATE_KIND = "train-state"
Pending = tuple[np.ndarray, int, float]
"""One step awaiting its n-step return: observation, action, reward."""
WINDOW = 100


@dataclass
class KitchenProgress:
    """Per-kitchen counters, kept in the resumable state as JSON.

    Attributes:
        name: Short kitchen name.
        optimal_actions: The planner's optimal plan length.
        episodes: Training episodes played.
        goals: Episodes that completed the task.
        returns: Returns of the last 100 episodes.
        successes: Success flags of the last 100 episodes.
        episodes_to_optimal: Episodes played when the final run of optimal evaluations began, if one did.
        wall_clock_s: Seconds spent training its phase (per-kitchen protocol; shared in multitask).
        stopped_by: Why its phase ended: ``optimal``, ``plateau`` or ``episodes`` (the cap N).
        restarts: Fresh networks its phase started after a plateau above the optimum (``restarts``).
        lr_drops: Plateaus that reduced the learning rate instead of ending the phase.
    """

    name: str
    optimal_actions: int
    episodes: int = 0
    goals: int = 0
    returns: list[float] = field(default_factory=list)
    successes: list[int] = field(default_factory=list)
    episodes_to_optimal: int | None = None
    wall_clock_s: float = 0.0
    stopped_by: str = ""
    restarts: int = 0
    lr_drops: int = 0


class Trainer:
    """Runs (or resumes) one training run in its own directory.

    Args:
        config: The run's config.
        run_dir: The run directory; only files under it are written.
        progress: Show a tqdm bar on stderr.
    """

    def __init__(self, config: TrainConfig, run_dir: str | os.PathLike[str], *, progress: bool = False) -> None:
        self.config = config
        self.run_dir = Path(run_dir)
        self.progress = progress
        self.names = kitchen_names(config)
        self.obs_dim = obs_size(config.obs_mode)
        if config.protocol == "multitask":
            self.phases = [list(range(len(self.names)))]
        else:
            self.phases = [[i] for i in range(len(self.names))]
        self.phase = 0
        self.round = 0
        self.t = 0
        self.streak = 0
        self.streak_start = 0
        self.best: list[float] | None = None  # this attempt's best evaluation, for the plateau stop
        self.kept: list[float] | None = None  # the saved policy's evaluation, over all attempts
        self.since_best = 0
        self.lr_drops = 0
        self.attempt = 0
        self.rows = 0
        self.kitchens: list[KitchenProgress] = []
        self.rng = np.random.default_rng()
        self.learner: DoubleDQN | None = None
        self.buffer: ReplayBuffer | None = None

    # -- the run -------------------------------------------------------------------------------

    def start(self) -> None:
        """Create the run directory and its config; the directory must not hold a run already."""
        if (self.run_dir / CONFIG).exists():
            raise FileExistsError(f"{self.run_dir} already holds a run (use --resume {self.run_dir} to continue it)")
        # Planned first: a kitchen whose task cannot be done leaves no half-made run behind.
        self.kitchens = [KitchenProgress(name, optimal.length) for name, optimal in
                         zip(self.names, run_plans(self.config.kitchens, self.run_dir), strict=True)]
        self.run_dir.mkdir(parents=True, exist_ok=True)
        write_text_atomically(self.run_dir / CONFIG, json.dumps(self.config.to_json(), indent=2) + "\n")
        write_text_atomically(self.run_dir / METRICS, ",".join(METRIC_FIELDS) + "\n")

    def run(self) -> dict[str, Any]:
        """Train every remaining phase, then evaluate the saved policies and draw the plots.

        Returns:
            The ``eval.json`` document: ``kitchens`` (as `evaluate_run`), ``training`` (per-kitchen
            episodes, episodes-to-optimal and wall-clock) and ``wall_clock_s``.
        """
        torch.set_num_threads(1)
        with open(self.run_dir / METRICS, "a", newline="") as metrics:
            while self.phase < len(self.phases):
                self._run_phase(metrics)
        # The test episodes and their GIFs are `kitchen-sim evaluate`'s job; training only scores.
        doc = evaluate_run(self.run_dir, episodes=False)
        doc["training"] = [{"name": k.name, "episodes": k.episodes, "episodes_to_optimal": k.episodes_to_optimal,
                            "goals": k.goals, "optimal_actions": k.optimal_actions,
                            "stopped_by": k.stopped_by, "restarts": k.restarts, "lr_drops": k.lr_drops,
                            "wall_clock_s": round(k.wall_clock_s, 3)} for k in self.kitchens]
        # A multitask phase's kitchens share one clock: count each phase once.
        doc["wall_clock_s"] = round(sum(self.kitchens[group[0]].wall_clock_s for group in self.phases), 3)
        write_text_atomically(self.run_dir / EVAL, json.dumps(doc, indent=2) + "\n")
        write_plots(self.run_dir)
        return doc

    def _run_phase(self, metrics: TextIO) -> None:
        config = self.config
        group = self.phases[self.phase]
        envs = {i: KitchenEnv.from_config(config.env_config(config.kitchens[i])) for i in group}
        if self.learner is None:
            self._fresh_phase(int(envs[group[0]].action_space.n))
        label = "multitask" if len(group) > 1 else self.names[group[0]]
        bar = tqdm(total=config.episodes * len(group), initial=self.round * len(group), desc=self._bar_label(label),
                   file=sys.stderr, disable=not self.progress, dynamic_ncols=True, leave=True)
        clock = time.perf_counter()
        try:
            stop = False
            while self.round < config.episodes and not stop:
                rows = [self._episode(i, envs[i]) for i in group]
                bar.update(len(group))
                self.round += 1
                if self.round % config.eval_interval == 0 or self.round == config.episodes:
                    stop = self._evaluate(group, envs, rows)
                    if self._should_restart(group, stop):
                        # Stuck above the optimum, or never once successful: a fresh network (its own
                        # seed) gets to beat the best policy kept.
                        self.attempt += 1
                        for i in group:
                            self.kitchens[i].restarts = self.attempt
                        self._fresh_phase(self.learner.n_actions, keep_best=True)
                        # The new attempt has the whole episode budget again.
                        bar.total = bar.n + config.episodes * len(group)
                        bar.set_description_str(self._bar_label(label), refresh=False)
                        stop = False
                for row in rows:
                    metrics.write(",".join(str(row[f]) for f in METRIC_FIELDS) + "\n")
                self.rows += len(rows)
                metrics.flush()
                k = self.kitchens[group[-1]]
                bar.set_postfix_str(f"{self.names[group[-1]]} avg100={np.mean(k.returns):.2f} "
                                    f"success={np.mean(k.successes):.0%} eps={epsilon(config, self.t):.3f}",
                                    refresh=False)
                if not stop and self.round < config.episodes and self.round % config.checkpoint_interval == 0:
                    self._add_time(group, clock)
                    clock = time.perf_counter()
                    self._save_state()
        finally:
            bar.close()
            for env in envs.values():
                env.close()
        self._add_time(group, clock)
        self.phase += 1
        self.round = 0
        self.attempt = 0
        self.learner = None
        self.buffer = None
        self._save_state()

    def _bar_label(self, label: str) -> str:
        """The progress bar's label: the phase, and the attempt when restarts are allowed."""
        restarts = self.config.restarts if self.config.until_optimal else 0
        return f"{label} attempt {self.attempt + 1}/{restarts + 1}" if restarts else label

    def _should_restart(self, group: list[int], stop: bool) -> bool:
        """Whether the attempt that was just evaluated gives way to a fresh network.

        It does, while restarts remain, when it stopped on a plateau above the optimum, or when its
        greedy policy has not once completed every kitchen after ``restart_unsolved`` of its budget.
        """
        config = self.config
        if not config.until_optimal or self.attempt >= config.restarts:
            return False
        if stop:
            return self.kitchens[group[0]].stopped_by == "plateau"
        never_solved = self.best is None or self.best[0] < len(group)
        late = self.round >= config.restart_unsolved * config.episodes
        return bool(config.restart_unsolved) and never_solved and late

    def _fresh_phase(self, n_actions: int, *, keep_best: bool = False) -> None:
        """Start the phase's network, buffer and schedule afresh; a restart keeps the saved policy's score."""
        group = self.phases[self.phase]
        name = "multitask" if len(group) > 1 else self.names[group[0]]
        # A restart's attempt number joins the seed; the first attempt keeps the seed it always had.
        entropy = [self.config.seed, zlib.crc32(name.encode())] + [self.attempt] * (self.attempt > 0)
        seq = np.random.SeedSequence(entropy)
        torch.manual_seed(int(seq.generate_state(1)[0]))
        self.rng = np.random.default_rng(seq)
        self.learner = DoubleDQN(self.obs_dim, n_actions, self.config)
        self.buffer = ReplayBuffer(self.config.buffer_size, self.obs_dim)
        self.t = 0
        self.streak = 0
        self.streak_start = 0
        self.best = None
        if not keep_best:
            self.kept = None
        self.since_best = 0
        self.lr_drops = 0
        self.round = 0

    def _add_time(self, group: list[int], since: float) -> None:
        for i in group:
            self.kitchens[i].wall_clock_s += time.perf_counter() - since

    def _episode(self, index: int, env: KitchenEnv) -> dict[str, Any]:
        """Play and learn from one episode; return its metrics row (without the eval columns)."""
        config, learner, buffer, rng = self.config, self.learner, self.buffer, self.rng
        assert learner is not None and buffer is not None
        start = config.train_start
        if start == "alternate":  # random starts for coverage, every other episode from the fixed start
            start = "random" if self.kitchens[index].episodes % 2 == 0 else "fixed"
        options: dict[str, Any] = {"start": start}
        if start == "random" and config.subgoal_starts and len(env.task) > 1:
            options["subgoal"] = int(rng.integers(len(env.task)))
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
        ret, fails, actions, terminated = 0.0, 0, 0, False
        pending: list[Pending] = []  # the last n steps
        while actions < config.max_steps and not terminated:
            action = learner.act(obs, epsilon(config, self.t), rng)
            next_obs, env_reward, terminated, _, info = env.step(action)
            reward = env_reward - config.step_cost
            actions += 1
            truncated = actions == config.max_steps and not terminated
            pending.append((obs, action, reward))
            # Store the oldest pending step once it spans n steps, and all of them when the episode ends.
            self._store_returns(pending, next_obs, terminated=terminated, truncated=truncated,
                                every=terminated or truncated)
            self.t += 1
            if len(buffer) >= config.learning_starts:
                learner.update(buffer.sample(config.batch_size, rng))
            ret += env_reward
            fails += int(info["failed"])
            obs = next_obs
        k = self.kitchens[index]
        k.episodes += 1
        k.goals += int(terminated)
        k.returns = (k.returns + [ret])[-WINDOW:]
        k.successes = (k.successes + [int(terminated)])[-WINDOW:]
        return {"kitchen": k.name, "episode": k.episodes, "return": f"{ret:.4f}",
                "avg_return_100": f"{sum(k.returns) / len(k.returns):.4f}", "goals": k.goals, "actions": actions,
                "fails": fails, "epsilon": f"{epsilon(config, self.t):.6f}", "success": int(terminated),
                "eval_actions": "", "eval_fails": ""}

    def _store_returns(self, pending: list[Pending], next_obs: np.ndarray, *,
                       terminated: bool, truncated: bool, every: bool) -> None:
        """Move pending steps into the buffer as discounted returns that bootstrap from ``next_obs``.

        The oldest step is stored once it spans ``n_step`` steps; with ``every``, all of them are, each
        with its own horizon (the episode ended).
        """
        assert self.buffer is not None
        gamma = self.config.gamma
        while pending and (every or len(pending) == self.config.n_step):
            ret_n = 0.0
            for _, _, r in reversed(pending):
                ret_n = r + gamma * ret_n
            first_obs, first_action, _ = pending.pop(0)
            self.buffer.add(first_obs, first_action, ret_n, next_obs, terminated, truncated, len(pending) + 1)

    def _evaluate(self, group: list[int], envs: dict[int, KitchenEnv], rows: list[dict[str, Any]]) -> bool:
        """Evaluate the greedy policy on the phase's kitchens; save it if best; return whether to stop."""
        assert self.learner is not None
        networks = [("online", self.learner.greedy)]
        if self.config.eval_target:
            networks.append(("target", self.learner.greedy_target))
        chosen: tuple[list[float], str, list[Rollout]] | None = None
        for network, policy in networks:
            trial = [greedy_rollout(envs[i], policy, self.config.max_steps) for i in group]
            trial_score = self._score(trial)
            if chosen is None or trial_score > chosen[0]:
                chosen = (trial_score, network, trial)
        assert chosen is not None
        score, network, results = chosen
        for row, result in zip(rows, results, strict=True):
            row["eval_actions"], row["eval_fails"] = result.actions, result.fails
        optimal = all(is_optimal(r, self.kitchens[i].optimal_actions) for i, r in zip(group, results, strict=True))
        if optimal:
            if self.streak == 0:
                self.streak_start = self.kitchens[group[0]].episodes
            self.streak += 1
        else:
            self.streak = 0
        if self.best is None or score > self.best:
            self.since_best = 0
        else:
            self.since_best += 1
        if self.best is None or score >= self.best:
            self.best = score
        if self.kept is None or score >= self.kept:
            self.kept = score
            self._save_policy(group, results, network)
        if optimal:
            for i in group:
                self.kitchens[i].episodes_to_optimal = self.streak_start
        else:
            for i in group:
                self.kitchens[i].episodes_to_optimal = None
        plateaued = (self.config.plateau > 0 and self.best[0] == len(group)
                     and self.since_best >= self.config.plateau)
        if plateaued and self.lr_drops < self.config.plateau_lr_drops:
            # Reduce-on-plateau: a smaller step resolves the ~1 % value gap between an optimal plan and
            # one a step longer, which the larger step that learned the task quickly keeps jumping over.
            self.lr_drops += 1
            self.since_best = 0
            plateaued = False
            for param_group in self.learner.optimizer.param_groups:
                param_group["lr"] *= self.config.plateau_lr_factor
            for i in group:
                self.kitchens[i].lr_drops = self.lr_drops
        stop = self.config.until_optimal and (self.streak >= self.config.patience or plateaued)
        for i in group:
            self.kitchens[i].stopped_by = ("optimal" if self.streak >= self.config.patience else "plateau") if stop \
                else "episodes"
        return stop

    @staticmethod
    def _score(results: list[Rollout]) -> list[float]:
        """Rank an evaluation: kitchens solved, then fewer actions, then fewer fails."""
        return [sum(r.success for r in results), -sum(r.actions for r in results), -sum(r.fails for r in results)]

    def _save_policy(self, group: list[int], results: list[Rollout], network: str) -> None:
        assert self.learner is not None
        weights = self.learner.online if network == "online" else self.learner.target
        meta = {"kind": POLICY_KIND, "obs_dim": self.obs_dim, "n_actions": self.learner.n_actions,
                "hidden": list(self.config.hidden), "obs_mode": self.config.obs_mode,
                "kitchens": [self.names[i] for i in group], "round": self.round,
                "eval": [r._asdict() for r in results], "network": network, "config_digest": self.config.digest()}
        save_checkpoint(policy_path(self.run_dir, self.config, self.names[group[0]]),
                        {"online": weights.state_dict()}, meta)

    # -- resumable state -----------------------------------------------------------------------

    def _save_state(self) -> None:
        state: dict[str, Any] = {"torch_rng": torch.get_rng_state()}
        if self.learner is not None and self.buffer is not None:
            state["learner"] = self.learner.state_dict()
            state["buffer"] = self.buffer.state_dict()
        meta = {"kind": STATE_KIND, "config_digest": self.config.digest(), "phase": self.phase, "round": self.round,
                "t": self.t, "streak": self.streak, "streak_start": self.streak_start, "best": self.best,
                "kept": self.kept, "since_best": self.since_best, "lr_drops": self.lr_drops, "attempt": self.attempt,
                "rows": self.rows,
                "kitchens": [asdict(k) for k in self.kitchens],
                "rng": self.rng.bit_generator.state, "n_actions": self.learner.n_actions if self.learner else None}
        save_checkpoint(self.run_dir / STATE, state, meta)

    def load_state(self) -> None:
        """Restore the latest resumable state and truncate ``metrics.csv`` to match it.

        Raises:
            CheckpointError: If the state is missing, corrupt, or from another config.
        """
        path = self.run_dir / STATE
        state, meta = load_checkpoint(path, kind=STATE_KIND)
        if not self.config.matches(meta.get("config_digest")):
            raise CheckpointError(f"{path}: was written by another config (digest {meta.get('config_digest')}, "
                                  f"{self.run_dir / CONFIG} has {self.config.digest()})")
        try:
            self.phase, self.round, self.t = meta["phase"], meta["round"], meta["t"]
            self.streak, self.streak_start, self.best = meta["streak"], meta["streak_start"], meta["best"]
            self.kept = meta.get("kept", self.best)
            self.rows = meta["rows"]
            self.since_best = meta.get("since_best", 0)
            self.lr_drops = meta.get("lr_drops", 0)
            self.attempt = meta.get("attempt", 0)
            self.kitchens = [KitchenProgress(**k) for k in meta["kitchens"]]
            self.rng = np.random.default_rng()
            self.rng.bit_generator.state = meta["rng"]
            torch.set_rng_state(state["torch_rng"])
            if "learner" in state:
                self.learner = DoubleDQN(self.obs_dim, meta["n_actions"], self.config)
                self.learner.load_state_dict(state["learner"])
                self.buffer = ReplayBuffer(self.config.buffer_size, self.obs_dim)
                self.buffer.load_state_dict(state["buffer"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CheckpointError(f"{path}: does not fit this run ({type(exc).__name__}: {exc})") from exc
        self._truncate_metrics()

    def _truncate_metrics(self) -> None:
        path = self.run_dir / METRICS
        lines = path.read_text().splitlines(keepends=True) if path.is_file() else []
        if len(lines) < self.rows + 1:
            raise CheckpointError(f"{path}: has {max(len(lines) - 1, 0)} rows, but the checkpoint recorded "
                                  f"{self.rows}")
        write_text_atomically(path, "".join(lines[: self.rows + 1]))


def train(config: TrainConfig, run_dir: str | os.PathLike[str], *, progress: bool = False) -> dict[str, Any]:
    """Train a new run.

    Args:
        config: The run's config.
        run_dir: A directory that does not hold a run yet.
        progress: Show a progress bar on stderr.

    Returns:
        The ``eval.json`` document.

    Raises:
        FileExistsError: If ``run_dir`` already holds a run.
    """
    trainer = Trainer(config, run_dir, progress=progress)
    trainer.start()
    return trainer.run()


def resume(run_dir: str | os.PathLike[str], *, progress: bool = False) -> dict[str, Any]:
    """Continue an interrupted run from its latest resumable state.

    The episodes after that state are played again, deterministically, so the finished run's
    ``metrics.csv`` equals that of an uninterrupted run.

    Args:
        run_dir: The run directory.
        progress: Show a progress bar on stderr.

    Returns:
        The ``eval.json`` document.

    Raises:
        CheckpointError: If the run's config or state is missing, corrupt or mismatched.
    """
    trainer = Trainer(read_config(run_dir), run_dir, progress=progress)
    if not (Path(run_dir) / STATE).is_file() and (Path(run_dir) / METRICS).is_file():
        # Interrupted before the first checkpoint: nothing to restore, so start the run's work afresh.
        trainer.kitchens = [KitchenProgress(name, optimal.length) for name, optimal in
                            zip(trainer.names, run_plans(trainer.config.kitchens, run_dir), strict=True)]
        trainer._truncate_metrics()
    else:
        trainer.load_state()
    return trainer.run()
