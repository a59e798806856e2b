"""Training runs: the per-kitchen protocol (Algorithm 2), the multitask and the sequential protocols.

A run is a sequence of phases. Each phase trains one fresh `DoubleDQN` with its own replay buffer and
epsilon schedule: per-kitchen has one phase per kitchen, multitask one phase whose rounds play one
episode of every kitchen in turn. Each phase seeds torch and its numpy generator from the run's seed
and the phase's name, so a kitchen trains the same whether or not other kitchens come before it.

The sequential protocol has one phase per kitchen (``repeat`` times over) too, but one network and
optimiser learn them all: a phase starts a fresh replay buffer and epsilon schedule only, its
generator seeded from the run's seed and the phase's number. `agent.continual` keeps each finished
kitchen's memory, draws the strategy's batches from them and writes ``continual.json``. An online
adaptation run (``adapt_from``) is a sequential run whose first phase starts from a finished run's
network and memories (`agent.adaptation_start`) and whose phases train only its new kitchens; once
they end, each new kitchen is also trained from scratch, as a per-kitchen run inside the run
directory, for forward transfer (`agent.adaptation`).

After every ``eval_interval`` rounds the greedy policy is rolled out from each kitchen's fixed start
and compared with the planner's optimal length. The best policy so far is saved (ties go to the
newest); `agent.stopping` decides when the phase ends or restarts. Steps reach the replay buffer
through `agent.nstep`. Resumable state is saved every ``checkpoint_interval`` rounds and when a
phase ends; ``resume`` truncates ``metrics.csv`` to that state and replays the rest exactly.

`Trainer.start_phase` and `Trainer.play_episode` are the seams for driving training outside a run
(`agent.throughput` times them).
"""

from __future__ import annotations

import json
import os
import sys
import time
import zlib
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import numpy as np
import torch
from tqdm import tqdm

from agent.adaptation import scratch_runs, write_forward_transfer
from agent.adaptation_start import adopt, read_source, read_start, write_start
from agent.checkpoint import load_checkpoint, save_checkpoint
from agent.config import TrainConfig, epsilon
from agent.continual import ContinualRecord
from agent.continual_plots import write_continual_plots
from agent.evaluate import Rollout, evaluate_run, greedy_rollout, is_optimal
from agent.exploration import CountBonus
from agent.learner import DoubleDQN
from agent.nstep import NStepAccumulator
from agent.plots import write_plots
from agent.policy import POLICY_KIND
from agent.replay_buffer import ReplayBuffer
from agent.rundir import CONFIG, EVAL, METRICS, STATE, STATE_KIND, kitchen_names, policy_path, read_config
from agent.stopping import KitchenProgress, StoppingTracker
from kitchen_sim.core.actions import Actions
from kitchen_sim.core.errors import CheckpointError
from kitchen_sim.core.files import write_text_atomically
from kitchen_sim.env.encoding import obs_size
from kitchen_sim.env.kitchen_env import KitchenEnv
from kitchen_sim.planner.store import run_plans

METRIC_FIELDS = ("kitchen", "episode", "return", "avg_return_100", "goals", "actions", "fails", "epsilon", "success",
                 "eval_actions", "eval_fails")


class EpisodeResult(NamedTuple):
    """One training episode, as its ``metrics.csv`` row reports it.

    Attributes:
        kitchen: Short kitchen name.
        episode: The kitchen's training episodes so far, this one included.
        ret: The episode's undiscounted env return (without ``step_cost``).
        avg_return_100: The kitchen's mean return over its last 100 episodes.
        goals: The kitchen's episodes that completed the task, so far.
        actions: Actions taken.
        fails: Actions that failed.
        epsilon: The exploration rate after the episode.
        success: Whether it completed the task.
    """

    kitchen: str
    episode: int
    ret: float
    avg_return_100: float
    goals: int
    actions: int
    fails: int
    epsilon: float
    success: bool


def metrics_row(result: EpisodeResult, evaluation: Rollout | None) -> str:
    """Return the ``metrics.csv`` line (`METRIC_FIELDS`) of an episode and the evaluation after it, if any."""
    evaluated = ("", "") if evaluation is None else (evaluation.actions, evaluation.fails)
    values = (result.kitchen, result.episode, f"{result.ret:.4f}", f"{result.avg_return_100:.4f}", result.goals,
              result.actions, result.fails, f"{result.epsilon:.6f}", int(result.success), *evaluated)
    return ",".join(str(v) for v in values) + "\n"


class Trainer:
    """Runs (or resumes) one training run in its own directory.

    Args:
        config: The run's config.
        run_dir: The run directory; only files under it are written.
        progress: Show a tqdm bar on stderr.
        threads: Torch's intra-op threads (the CPUs the run holds; one by default).
        report: Called with the kitchens' progress after every resumable state is saved (a sweep's
            intermediate results); None: nothing is called.

    Attributes:
        kitchens: Each kitchen's progress, in the config's order (`start` or `load_state` fills it).
        phases: The kitchen indices each phase trains.
        phase: The phase being trained; ``len(phases)`` once all are done.
        round: Rounds (one episode of each of the phase's kitchens) this attempt has played.
        phase_start: Sequential: the phase's kitchen's episodes before the phase (a repeated kitchen's
            earlier phases), so that its episodes to optimal count this phase's attempts alone.
        t: Env steps this attempt's network has taken (its epsilon schedule).
        rows: Rows written to ``metrics.csv``.
        stopping: The phase's evaluation record and stopping rules.
        learner: The attempt's network, or None between phases (sequential: the run's one network,
            kept between phases).
        buffer: Its replay buffer, or None between phases.
        continual: The sequential protocol's `ContinualRecord`; None for the other protocols.
        nstep: The n-step accumulator that feeds ``buffer``, or None between phases.
    """

    def __init__(self, config: TrainConfig, run_dir: str | os.PathLike[str], *, progress: bool = False,
                 threads: int = 1, report: Callable[[list[KitchenProgress]], None] | None = None) -> None:
        self.config = config
        self.run_dir = Path(run_dir)
        self.progress = progress
        self.threads = threads
        self.report = report
        self.names = kitchen_names(config)
        self.obs_dim = obs_size(config.obs_mode)
        if config.protocol == "multitask":
            self.phases = [list(range(len(self.names)))]
        else:
            self.phases = [[i] for _ in range(config.repeat) for i in range(config.inherited, len(self.names))]
        self.phase = 0
        self.round = 0
        self.phase_start = 0
        self.t = 0
        self.rows = 0
        self.stopping = StoppingTracker(config)
        self.kitchens: list[KitchenProgress] = []
        self.rng = np.random.default_rng()
        self.learner: DoubleDQN | None = None
        self.buffer: ReplayBuffer | None = None
        self.nstep: NStepAccumulator | None = None
        self.bonus = CountBonus(0.0)
        self.continual = ContinualRecord(config, self.run_dir) if config.protocol == "sequential" else None

    # -- the run -------------------------------------------------------------------------------

    def start(self) -> None:
        """Create the run directory and its config; the directory must not hold a run already."""
        if (self.run_dir / CONFIG).exists():
            raise FileExistsError(f"{self.run_dir} already holds a run (use --resume {self.run_dir} to continue it)")
        # Checked and planned first: a run it cannot start from, or a kitchen whose task cannot be done,
        # leaves no half-made run behind.
        source = read_source(self.config, self.run_dir) if self.config.adapt_from else None
        self._plan_kitchens()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        if source is not None:
            # Before config.json: a run directory with one always has what its first phase starts from.
            write_start(self.config, self.run_dir, source)
        write_text_atomically(self.run_dir / CONFIG, json.dumps(self.config.to_json(), indent=2) + "\n")
        write_text_atomically(self.run_dir / METRICS, ",".join(METRIC_FIELDS) + "\n")

    def run(self) -> dict[str, Any]:
        """Train every remaining phase, then evaluate the saved policies and draw the plots.

        Returns:
            The ``eval.json`` document: ``kitchens`` (as `evaluate_run`), ``training`` (per-kitchen
            episodes, episodes-to-optimal and wall-clock) and ``wall_clock_s``.
        """
        torch.set_num_threads(self.threads)
        with open(self.run_dir / METRICS, "a", newline="") as metrics:
            while self.phase < len(self.phases):
                self._run_phase(metrics)
        # The test episodes and their GIFs are `kitchen-sim evaluate`'s job; training only scores.
        doc = evaluate_run(self.run_dir, episodes=False)
        doc["training"] = [{"name": k.name, "episodes": k.episodes, "episodes_to_optimal": k.episodes_to_optimal,
                            "goals": k.goals, "optimal_actions": k.optimal_actions,
                            "stopped_by": k.stopped_by, "restarts": k.restarts, "lr_drops": k.lr_drops,
                            "wall_clock_s": round(k.wall_clock_s, 3)} for k in self.kitchens]
        # A multitask phase's kitchens share one clock, and a repeated sequence returns to a kitchen's
        # clock: count each clock once.
        clocks = dict.fromkeys(group[0] for group in self.phases)
        doc["wall_clock_s"] = round(sum(self.kitchens[i].wall_clock_s for i in clocks), 3)
        write_text_atomically(self.run_dir / EVAL, json.dumps(doc, indent=2) + "\n")
        write_plots(self.run_dir)
        if self.continual is not None:
            write_continual_plots(self.run_dir)
        return doc

    def _run_phase(self, metrics: TextIO) -> None:
        config = self.config
        group = self.phases[self.phase]
        kitchens = [self.kitchens[i] for i in group]
        envs = {i: KitchenEnv.from_config(config.env_config(config.kitchens[i])) for i in group}
        if self.buffer is None:
            self.start_phase(int(envs[group[0]].action_space.n))
        label = "multitask" if len(group) > 1 else self.names[group[0]]
        bar = tqdm(total=config.episodes * len(group), initial=self.round * len(group), desc=self._bar_label(label),
                   file=sys.stderr, disable=not self.progress, dynamic_ncols=True, leave=True)
        clock = time.perf_counter()
        try:
            stop = False
            while self.round < config.episodes and not stop:
                results = [self.play_episode(i, envs[i]) for i in group]
                bar.update(len(group))
                self.round += 1
                evaluations: list[Rollout | None] = [None] * len(group)
                if self.round % config.eval_interval == 0 or self.round == config.episodes:
                    evaluations, stop = self.evaluate(envs)
                    if self.stopping.should_restart(kitchens, stop, self.round):
                        # Stuck above the optimum, or never once successful: a fresh network (its own
                        # seed) gets to beat the best policy kept.
                        n_actions = self.learner.n_actions
                        self.stopping.restart(kitchens)
                        self._start_attempt(n_actions)
                        # The new attempt has the whole episode budget again.
                        bar.total = bar.n + config.episodes * len(group)
                        bar.set_description_str(self._bar_label(label), refresh=False)
                        stop = False
                for result, evaluation in zip(results, evaluations, strict=True):
                    metrics.write(metrics_row(result, evaluation))
                self.rows += len(results)
                metrics.flush()
                k = kitchens[-1]
                bar.set_postfix_str(f"{k.name} avg100={np.mean(k.returns):.2f} "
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
        if self.continual is not None:
            self._end_sequential_phase(group[0])
        self.phase += 1
        self.round = 0
        self.stopping.end_phase()
        if self.continual is None:
            self.learner = None
        self.buffer = None
        self.nstep = None
        self._save_state()

    def _bar_label(self, label: str) -> str:
        """The progress bar's label: the phase, and the attempt when restarts are allowed."""
        restarts = self.config.restarts if self.config.until_optimal else 0
        return f"{label} attempt {self.stopping.attempt + 1}/{restarts + 1}" if restarts else label

    def _add_time(self, group: list[int], since: float) -> None:
        for i in group:
            self.kitchens[i].wall_clock_s += time.perf_counter() - since

    # -- one phase -----------------------------------------------------------------------------

    def start_phase(self, n_actions: int) -> None:
        """Start the current phase's first attempt, with nothing kept from an earlier phase.

        The sequential protocol keeps its network and optimiser instead (`_start_sequential_phase`).

        Args:
            n_actions: The kitchens' action count.
        """
        self.stopping.start_phase()
        if self.continual is not None:
            self._start_sequential_phase(n_actions)
        else:
            self._start_attempt(n_actions)

    def _start_sequential_phase(self, n_actions: int) -> None:
        """Start a fresh buffer and schedule for the next kitchen; the first phase also makes the network.

        An adaptation run's first network gives the baseline, then takes the earlier run's weights (`adopt`).
        """
        assert self.continual is not None
        seq = np.random.SeedSequence([self.config.seed, zlib.crc32(b"sequential"), self.phase])
        if self.learner is None:
            torch.manual_seed(int(seq.generate_state(1)[0]))
            self.learner = DoubleDQN(self.obs_dim, n_actions, self.config)
            optimal = [k.optimal_actions for k in self.kitchens]
            self.continual.start(self.learner.greedy, optimal)
            if self.config.adapt_from:
                # The untrained network has given the baseline b; the phases start from the earlier run's.
                adopt(self.learner, self.continual, optimal)
        self.rng = np.random.default_rng(seq)
        self.phase_start = self.kitchens[self.phases[self.phase][0]].episodes
        self._new_buffer()
        # Each kitchen is explored from the start of the schedule: what the network knows of the
        # earlier kitchens says little about where this one's goal lies.
        self.t = 0
        self.stopping.start_attempt()
        self.round = 0

    def _end_sequential_phase(self, kitchen: int) -> None:
        """Keep the phase's memory, score every kitchen, and save the network that carries on as the policy."""
        assert self.continual is not None and self.learner is not None and self.buffer is not None
        progress = self.kitchens[kitchen]
        # The phase's own count, its restarted attempts included: a kitchen trained again (repeat)
        # goes on counting its episodes.
        self.continual.to_optimal.append(None if progress.episodes_to_optimal is None else
                                         progress.episodes_to_optimal - self.phase_start)
        self.continual.end_phase(kitchen, self.buffer, self.learner, [k.optimal_actions for k in self.kitchens])
        self._save_policy(list(range(len(self.names))), self.continual.rows[-1], "online")

    def _start_attempt(self, n_actions: int) -> None:
        """Start a fresh network, buffer and schedule, seeded from the run, the phase and the attempt."""
        group = self.phases[self.phase]
        attempt = self.stopping.attempt
        if self.continual is not None:
            # Only a sequential phase's restart comes here (distill alone has them): the earlier
            # kitchens live on in their teachers.
            entropy = [self.config.seed, zlib.crc32(b"sequential"), self.phase, attempt]
        else:
            name = "multitask" if len(group) > 1 else self.names[group[0]]
            # A restart's attempt number joins the seed; the first attempt keeps the seed it always had.
            entropy = [self.config.seed, zlib.crc32(name.encode())] + [attempt] * (attempt > 0)
        seq = np.random.SeedSequence(entropy)
        torch.manual_seed(int(seq.generate_state(1)[0]))
        self.rng = np.random.default_rng(seq)
        self.learner = DoubleDQN(self.obs_dim, n_actions, self.config)
        self._new_buffer()
        self.t = 0
        self.stopping.start_attempt()
        self.round = 0

    def _new_buffer(self) -> ReplayBuffer:
        """Start an empty replay buffer, the n-step accumulator that feeds it and fresh visit counts.

        Returns:
            The buffer.
        """
        self.buffer = ReplayBuffer(self.config.buffer_size, self.obs_dim)
        self.nstep = NStepAccumulator(self.buffer, self.config.n_step, self.config.gamma)
        self.bonus = CountBonus(self.config.count_bonus)
        return self.buffer

    def play_episode(self, index: int, env: KitchenEnv) -> EpisodeResult:
        """Play one training episode of a kitchen of the current phase, learning at every step.

        `start_phase` (or `load_state` mid-phase) must have been called. The episode counts in
        ``kitchens[index]``; evaluation is separate (`evaluate`).

        Args:
            index: The kitchen's index in the config.
            env: Its env, built with the run's observation mode, reward and discount.

        Returns:
            The episode's metrics.
        """
        config, learner, buffer, nstep, rng = self.config, self.learner, self.buffer, self.nstep, self.rng
        assert learner is not None and buffer is not None and nstep is not None
        k = self.kitchens[index]
        start = config.train_start
        if start == "alternate":  # random starts for coverage, every other episode from the fixed start
            start = "random" if k.episodes % 2 == 0 else "fixed"
        options: dict[str, Any] = {"start": start}
        if start == "random" and config.subgoal_starts and len(env.task) > 1:
            options["subgoal"] = int(rng.integers(len(env.task)))
        obs, _ = env.reset(seed=int(rng.integers(2**31)), options=options)
        ret, fails, actions, terminated = 0.0, 0, 0, False
        while actions < config.max_steps and not terminated:
            action = learner.act(obs, epsilon(config, self.t), rng)
            next_obs, env_reward, terminated, _, info = env.step(action)
            actions += 1
            truncated = actions == config.max_steps and not terminated
            nstep.push(obs, action, env_reward - config.step_cost + self.bonus(next_obs), next_obs,
                       terminated=terminated, truncated=truncated)
            self.t += 1
            if len(buffer) >= config.learning_starts:
                if self.continual is None:
                    learner.update(buffer.sample(config.batch_size, rng))
                else:
                    self.continual.learn(learner, buffer, self.phase, rng)
            ret += env_reward
            fails += int(info["failed"])
            obs = next_obs
        k.record_episode(ret, terminated)
        return EpisodeResult(k.name, k.episodes, ret, k.average_return(), k.goals, actions, fails,
                             epsilon(config, self.t), terminated)

    def evaluate(self, envs: dict[int, KitchenEnv]) -> tuple[list[Rollout], bool]:
        """Evaluate the greedy policy on the current phase's kitchens and apply the stopping rules.

        The policy is saved if it scores at least as well as the one kept; with ``eval_target`` the
        target network is rolled out too and the better of the two counts (ties: the online one).

        Args:
            envs: The phase's envs, by kitchen index.

        Returns:
            The counted network's rollouts, one per kitchen of the phase, and whether the phase stops.
        """
        assert self.learner is not None
        group = self.phases[self.phase]
        networks = [("online", self.learner.greedy)]
        if self.config.eval_target:
            networks.append(("target", self.learner.greedy_target))
        chosen: tuple[list[float], str, list[Rollout]] | None = None
        for network, policy in networks:
            trial = [greedy_rollout(envs[i], policy, self.config.max_steps) for i in group]
            trial_score = score(trial)
            if chosen is None or trial_score > chosen[0]:
                chosen = (trial_score, network, trial)
        assert chosen is not None
        rank, network, results = chosen
        kitchens = [self.kitchens[i] for i in group]
        optimal = all(is_optimal(r, k.optimal_actions) for k, r in zip(kitchens, results, strict=True))
        verdict = self.stopping.observe(kitchens, rank, optimal)
        # A sequential run's policy is the network that carries on, saved as each phase ends.
        if verdict.keep and self.continual is None:
            self._save_policy(group, [r._asdict() for r in results], network)
        if verdict.drop_lr:
            for param_group in self.learner.optimizer.param_groups:
                param_group["lr"] *= self.config.plateau_lr_factor
        return results, verdict.stop

    def _save_policy(self, group: list[int], evaluations: list[dict[str, Any]], network: str) -> None:
        assert self.learner is not None
        weights = self.learner.online if network == "online" else self.learner.target
        meta = {"kind": POLICY_KIND, "obs_dim": self.obs_dim, "n_actions": self.learner.n_actions,
                "hidden": list(self.config.hidden), "obs_mode": self.config.obs_mode,
                "kitchens": [self.names[i] for i in group], "round": self.round,
                "eval": evaluations, "network": network, "config_digest": self.config.digest()}
        save_checkpoint(policy_path(self.run_dir, self.config, self.names[group[0]]),
                        {"online": weights.state_dict()}, meta)

    # -- resumable state -----------------------------------------------------------------------

    def _save_state(self) -> None:
        state: dict[str, Any] = {"torch_rng": torch.get_rng_state()}
        # Outside the sequential protocol the network and the buffer come and go together.
        if self.learner is not None:
            state["learner"] = self.learner.state_dict()
        if self.buffer is not None:
            state["buffer"] = self.buffer.state_dict()
            if self.config.count_bonus:
                state["bonus"] = {k: torch.from_numpy(v) for k, v in self.bonus.state_dict().items()}
        if self.continual is not None and self.continual.anchors:
            state["anchors"] = self.continual.anchor_state()
        meta = {"kind": STATE_KIND, "config_digest": self.config.digest(), "phase": self.phase, "round": self.round,
                "t": self.t, **self.stopping.state_dict(), "rows": self.rows,
                "kitchens": [asdict(k) for k in self.kitchens],
                "rng": self.rng.bit_generator.state, "n_actions": self.learner.n_actions if self.learner else None}
        if self.continual is not None:
            meta["continual"] = self.continual.state_dict()
            meta["phase_start"] = self.phase_start
        save_checkpoint(self.run_dir / STATE, state, meta)
        if self.report is not None:
            self.report(self.kitchens)

    def load_state(self) -> None:
        """Restore the latest resumable state and truncate ``metrics.csv`` to match it.

        A run interrupted before its first resumable state restarts its work from the beginning.

        Raises:
            CheckpointError: If the state is corrupt or from another config, both it and ``metrics.csv``
                are missing, or (sequential) a finished kitchen's memory file is bad; raised before
                ``metrics.csv`` is rewritten.
        """
        path = self.run_dir / STATE
        if not path.is_file() and (self.run_dir / METRICS).is_file():
            self._plan_kitchens()
            if self.continual is not None and self.config.adapt_from:
                # Checked now, though the first phase reads them again: a bad start must leave metrics.csv be.
                read_start(self.continual, len(Actions))
            self._truncate_metrics()
            return
        state, meta = load_checkpoint(path, kind=STATE_KIND)
        if not self.config.matches(meta.get("config_digest")):
            raise CheckpointError(f"{path}: was written by another config (digest {meta.get('config_digest')}, "
                                  f"{self.run_dir / CONFIG} has {self.config.digest()})")
        try:
            self.phase, self.round, self.t = meta["phase"], meta["round"], meta["t"]
            self.stopping.load_state_dict(meta)
            self.rows = meta["rows"]
            self.kitchens = [KitchenProgress(**k) for k in meta["kitchens"]]
            self.rng = np.random.default_rng()
            self.rng.bit_generator.state = meta["rng"]
            torch.set_rng_state(state["torch_rng"])
            if "learner" in state:
                self.learner = DoubleDQN(self.obs_dim, meta["n_actions"], self.config)
                self.learner.load_state_dict(state["learner"])
            if "buffer" in state:
                self._new_buffer().load_state_dict(state["buffer"])
                if self.config.count_bonus:
                    self.bonus.load_state_dict({k: v.numpy() for k, v in state["bonus"].items()})
            if self.continual is not None:
                self.continual.load_state_dict(meta["continual"], state.get("anchors", {}))
                # A state saved before restarts were possible: the phase's one attempt has played `round`.
                self.phase_start = meta.get("phase_start",
                                            self.kitchens[self.phases[self.phase][0]].episodes - self.round
                                            if self.phase < len(self.phases) else 0)
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CheckpointError(f"{path}: does not fit this run ({type(exc).__name__}: {exc})") from exc
        if self.continual is not None and (self.phase or self.config.inherited):
            # Outside the state's try, so a bad memory file's error names that file, not the state;
            # and before metrics.csv is cut back, so a resume it stops leaves the run as it was.
            self.continual.load_memories(self.phase, meta["n_actions"])
        self._truncate_metrics()

    def _plan_kitchens(self) -> None:
        """Start each kitchen's progress from its optimal plan length (planned, or read from the run)."""
        self.kitchens = [KitchenProgress(name, optimal.length) for name, optimal in
                         zip(self.names, run_plans(self.config.kitchens, self.run_dir), strict=True)]

    def _truncate_metrics(self) -> None:
        path = self.run_dir / METRICS
        lines = path.read_text().splitlines(keepends=True) if path.is_file() else []
        if len(lines) < self.rows + 1:
            raise CheckpointError(f"{path}: has {max(len(lines) - 1, 0)} rows, but the checkpoint recorded "
                                  f"{self.rows}")
        write_text_atomically(path, "".join(lines[: self.rows + 1]))


def score(results: list[Rollout]) -> list[float]:
    """Rank an evaluation: kitchens solved, then fewer actions, then fewer fails (higher is better)."""
    return [sum(r.success for r in results), -sum(r.actions for r in results), -sum(r.fails for r in results)]


def train(config: TrainConfig, run_dir: str | os.PathLike[str], *, progress: bool = False, threads: int = 1,
          report: Callable[[list[KitchenProgress]], None] | None = None) -> dict[str, Any]:
    """Train a new run.

    Args:
        config: The run's config.
        run_dir: A directory that does not hold a run yet.
        progress: Show a progress bar on stderr.
        threads: Torch's intra-op threads.
        report: Called with the kitchens' progress at every resumable state (`Trainer`).

    Returns:
        The ``eval.json`` document.

    Raises:
        FileExistsError: If ``run_dir`` already holds a run.
    """
    trainer = Trainer(config, run_dir, progress=progress, threads=threads, report=report)
    trainer.start()
    return _finish(trainer)


def resume(run_dir: str | os.PathLike[str], *, progress: bool = False, threads: int = 1,
           report: Callable[[list[KitchenProgress]], None] | None = None) -> dict[str, Any]:
    """Continue an interrupted run from its latest resumable state.

    The episodes after that state are played again, deterministically, so the finished run's
    ``metrics.csv`` equals that of an uninterrupted run.

    Args:
        run_dir: The run directory.
        progress: Show a progress bar on stderr.
        threads: Torch's intra-op threads.
        report: Called with the kitchens' progress at every resumable state (`Trainer`).

    Returns:
        The ``eval.json`` document.

    Raises:
        CheckpointError: If the run's config or state is missing, corrupt or mismatched.
    """
    trainer = Trainer(read_config(run_dir), run_dir, progress=progress, threads=threads, report=report)
    trainer.load_state()
    return _finish(trainer)


def _finish(trainer: Trainer) -> dict[str, Any]:
    """Train the trainer's remaining phases; an adaptation run then trains (or resumes) its from-scratch runs.

    Returns:
        The run's ``eval.json`` document.
    """
    doc = trainer.run()
    if trainer.config.adapt_from:
        for config, run_dir in scratch_runs(trainer.config, trainer.run_dir):
            scratch = Trainer(config, run_dir, progress=trainer.progress, threads=trainer.threads)
            # A finished one is only evaluated again, to the same eval.json.
            if (run_dir / CONFIG).is_file():
                scratch.load_state()
            else:
                scratch.start()
            scratch.run()
        write_forward_transfer(trainer.config, trainer.run_dir)
    return doc
