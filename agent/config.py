"""The training config: one dataclass whose defaults are the paper's Algorithm 2.

A run is a pure function of its config: the same config gives the same ``metrics.csv`` and the same
weights, and the run writes only into its own directory. The config is saved as ``config.json``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import numbers
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kitchen_sim.core.mdp import MAX_EPISODE_STEPS, OBS_MODES, REWARD_MODES, valid_gamma
from kitchen_sim.core.mdp import START_MODES as ENV_START_MODES
from kitchen_sim.env.config import EnvConfig
from kitchen_sim.scenes import display_name

PROTOCOLS = ("per-kitchen", "multitask", "sequential")
GOAL_CONDITIONED = ("goal", "egocentric")
"""Observation modes that show the current sub-goal: the ones one network for many kitchens can use."""
START_MODES = (*ENV_START_MODES, "alternate")
"""Training starts: the env's, or ``alternate`` (random, then fixed, in turn)."""
STRATEGIES = ("finetune", "replay", "agem", "gem", "ewc", "distill")
"""How the sequential protocol guards earlier kitchens (``docs/continual.md``)."""
MAX_EPISODES = 1_000_000
"""The most episodes per kitchen a run may ask for (a bound, so a typo is not a run of years)."""


ADDED_LATER: dict[str, Any] = {"fast_update": False, "count_bonus": 0.0, "dueling": False, "strategy": "finetune",
                               "repeat": 1, "memory_size": 1000, "probe_interval": 100,
                               "ewc_lambda": 100.0, "fisher_batches": 10, "distill_weight": 10.0,
                               "distill_margin": 0.2, "distill_consolidate": 0,
                               "adapt_from": "", "inherited": 0}
"""Fields added after `TrainConfig.digest`'s scheme, each with the value a ``config.json`` written before
it is read with. `digest` leaves a field out at that value, so the runs written before the field keep
their digest and their checkpoints still load; any other value is hashed."""

SEQUENTIAL_ONLY = ("strategy", "repeat", "memory_size", "probe_interval", "ewc_lambda", "fisher_batches",
                   "distill_weight", "distill_margin", "distill_consolidate", "adapt_from", "inherited")
"""The sequential protocol's fields, which another protocol refuses at any value but their default."""
STRATEGY_FIELDS = {"ewc": ("ewc_lambda", "fisher_batches"),
                   "distill": ("distill_weight", "distill_margin", "distill_consolidate")}
"""The fields only one strategy has, which another strategy refuses at any value but their default."""


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on."""

    kitchens: tuple[str, ...] = ("grab-apple", "lights-off", "coffee-on", "open-fridge", "fridge-apple")
    """Kitchens to train on, in order: bundled names or scene spec paths."""

    protocol: str = "per-kitchen"
    """``per-kitchen`` (Algorithm 2: a fresh network per kitchen), ``multitask`` (one goal-conditioned
    network over all kitchens, their episodes interleaved round-robin) or ``sequential`` (one
    goal-conditioned network that learns the kitchens one after another, ``docs/continual.md``)."""

    strategy: str = "finetune"
    """Sequential protocol: how later phases guard the earlier kitchens (`STRATEGIES`): ``finetune``
    (nothing), ``replay`` (half of every batch from the earlier kitchens' memories) or ``agem``
    (A-GEM's projection of each gradient against one on those memories), ``gem`` (GEM's projection
    against one gradient per earlier kitchen), ``ewc`` (elastic weight consolidation towards each
    earlier kitchen's weights) or ``distill`` (holding the Q-values along each earlier kitchen's test
    rollout to those its phase ended with)."""

    repeat: int = 1
    """Sequential protocol: how many times the sequence of kitchens is learned, one phase per kitchen each time."""

    memory_size: int = 1000
    """Sequential protocol: the transitions a finished phase keeps of its kitchen (the last ones of its
    replay buffer), in ``memories/<kitchen>.npz``."""

    ewc_lambda: float = 100.0
    """Sequential protocol, ``ewc``: the penalty's strength λ (not tuned)."""

    fisher_batches: int = 10
    """Sequential protocol, ``ewc``: minibatches of a finished kitchen's memory its Fisher estimate averages."""

    distill_weight: float = 10.0
    """Sequential protocol, ``distill``: the weight of the distillation loss beside the TD loss (1 and 10 tried)."""

    distill_margin: float = 0.2
    """Sequential protocol, ``distill``: how far above the rest each teacher's greedy action is held
    (`agent.learner.held_targets`; 0 and 0.2 tried)."""

    distill_consolidate: int = 0
    """Sequential protocol, ``distill``: as a phase ends, at most this many steps of the distillation
    loss alone, on every finished kitchen's teacher and the new one's, until the network's greedy action
    is each teacher's at every one of its observations (`agent.learner.DoubleDQN.hold`); 0: none."""

    adapt_from: str = ""
    """Sequential protocol, online adaptation (``docs/continual.md``): the finished sequential run whose
    final network, optimiser, anchors and memories the first phase starts from (an absolute path); ""
    for a run that starts from an untrained network."""

    inherited: int = 0
    """Online adaptation: how many of `kitchens`, the first ones, are ``adapt_from``'s (its kitchens, in
    its order). The phases train only the kitchens after them; 0 without ``adapt_from``."""

    probe_interval: int = 100
    """Sequential protocol: every this many updates of a phase after the first, measure whether the
    update raised the TD loss on a fixed probe batch from the earlier kitchens' memories (the paper's
    claim, GEM's constraint); ``continual.json`` reports the fraction that did. It never changes training."""

    obs_mode: str = "paper"
    """Observation vector: ``paper`` (255 floats, Algorithm 1), ``goal`` (301, adds heading, held type
    and the current sub-goal) or ``egocentric`` (493, layout-invariant, in the robot's frame, with an
    episode memory). ``multitask`` needs ``goal`` or ``egocentric``, since the task must be in the observation."""

    seed: int = 0
    """Seeds torch (network initialisation) and the numpy generator behind exploration, replay sampling
    and env resets."""

    episodes: int = 2000
    """N: the most episodes per kitchen (multitask: per kitchen, so the run's cap is N x kitchens)."""

    max_steps: int = MAX_EPISODE_STEPS
    """M: actions per episode before it is truncated (truncation still bootstraps)."""

    gamma: float = 0.99
    """Discount factor."""

    tau: float = 0.002
    """Soft target update, applied after every gradient step: target <- (1 - tau) target + tau online."""

    eps_start: float = 0.9
    """Exploration rate at step 0."""

    eps_end: float = 0.003
    """Exploration rate the schedule decays towards."""

    eps_decay: float = 1000.0
    """Decay constant in steps: eps = end + (start - end) exp(-t / decay), t counting this network's steps."""

    batch_size: int = 64
    """Minibatch size, drawn uniformly from the replay buffer."""

    buffer_size: int = 10_000
    """Replay capacity in transitions; the oldest are overwritten."""

    learning_starts: int = 64
    """Env steps stored before the first gradient step (one batch, as in the paper's code)."""

    n_step: int = 1
    """Steps per stored transition: the target is the discounted sum of n rewards plus gamma^n times the
    bootstrap from the n-th next state (fewer at an episode's end; termination still stops it)."""

    lr: float = 1e-4
    """Adam learning rate (amsgrad, as in the paper's code)."""

    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the ReLU MLP."""

    dueling: bool = False
    """A dueling head (`agent.qnetwork.QNetwork`): a state value plus per-action advantages. It is
    meant to learn the small differences between actions apart from the value they share: an
    optimal plan and one a step longer differ by about 1 % of their value. On the one stuck kitchen
    measured it did not help (``docs/learner.md``). Not with ``fast_update``."""

    fast_update: bool = False
    """Compute each update's gradients with the hand-written forward and backward pass of
    `agent.learner.fast_gradients` instead of autograd: the same loss, target, Adam step and target
    update (tested equal to the autograd update up to float summation order), in fewer and smaller
    matrix products (its first layer skips the observation columns that are zero throughout the
    replay buffer). Off: autograd plus ``torch.optim.Adam``, as CleanRL writes it. The two orders of
    float summation give two different trajectories from one seed."""

    count_bonus: float = 0.0
    """Add ``count_bonus / sqrt(n)`` to the stored reward of a step that reaches an observation for the
    n-th time in this attempt (`agent.exploration.CountBonus`): exploration that grows with what a
    kitchen holds rather than with a fixed step count. 0 turns it off."""

    reward: str = "paper"
    """The env's reward: ``paper`` (Figure 1 exactly) or ``potential`` (Figure 1's goal terms as a
    potential, which keeps the shortest completion optimal; see `kitchen_sim.env.kitchen_env.KitchenEnv`)."""

    train_start: str = "fixed"
    """Where training episodes start: ``fixed`` (the kitchen's start pose, as in the paper) or ``random``
    (a random reachable cell and heading, an exploration aid). Evaluation always starts fixed."""

    subgoal_starts: bool = False
    """With random training starts, also start at a uniformly drawn sub-goal of the task, the earlier
    sub-goals' effects applied (e.g. the fridge already open): a curriculum for multi-step tasks. Only
    kitchens with two or more sub-goals draw; evaluation always starts fixed at the first sub-goal."""

    step_cost: float = 0.0
    """Subtracted from every reward the learner stores (the logged return is the env's). With the
    potential reward the shortest completion stays optimal, and each extra action costs ``step_cost``
    more than the 1 % discount gap, so a plan one action too long is clearly worse."""

    until_optimal: bool = False
    """End a kitchen's training once the greedy policy completes the task in the planner's optimal number
    of actions with zero fails, ``patience`` evaluations in a row (multitask: every kitchen at once)."""

    patience: int = 3
    """Consecutive optimal evaluations that end training under ``until_optimal``."""

    plateau: int = 0
    """Under ``until_optimal``, also end a phase once its best greedy result so far completes every one
    of its kitchens and has not strictly improved (more kitchens solved, fewer actions, fewer fails) for
    this many evaluations; the best policy is the one kept. 0 turns the plateau stop off."""

    restarts: int = 0
    """Under ``until_optimal``, how many times a phase that plateaus above the optimum starts again with
    a fresh network, replay buffer and epsilon schedule (seeded from the run's seed, the phase and the
    attempt). The best policy is kept across attempts; each attempt has its own plateau window and
    ``episodes`` cap."""

    restart_unsolved: float = 0.0
    """Under ``until_optimal``, also restart (within ``restarts``) an attempt whose greedy policy has not
    once completed every one of its kitchens after this share of its ``episodes``; 0 turns it off. A
    network that never finds the goal early rarely finds it late: the run's remaining budget is better
    spent on a fresh network with its own seed."""

    plateau_lr_drops: int = 0
    """How many times a plateau first multiplies the learning rate by ``plateau_lr_factor`` and trains on
    (reduce-on-plateau) before it ends the phase. 0: a plateau ends the phase at once."""

    plateau_lr_factor: float = 0.3
    """The factor a plateau applies to the learning rate, under ``plateau_lr_drops``."""

    eval_target: bool = False
    """Also evaluate the target network (a Polyak average of the online weights over the last ~1/tau
    steps) and keep whichever of the two greedy policies scores better; ties keep the online one."""

    eval_interval: int = 1
    """Episodes (multitask: rounds over all kitchens) between greedy evaluations from the fixed start.
    An evaluation is a single deterministic rollout of at most ``max_steps`` forward passes."""

    checkpoint_interval: int = 50
    """Episodes between resumable checkpoints (one is also written when a kitchen ends)."""

    extra: dict[str, Any] = field(default_factory=dict)
    """Free-form notes kept with the run (sweep ids and the like); training ignores them."""

    def __post_init__(self) -> None:
        """Check every field, naming the one at fault."""
        for f in dataclasses.fields(self):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
            # Frozen: the normalised value (a tuple for a list, an int for a numpy integer) is set directly.
            object.__setattr__(self, f.name, _normalised(f.name, getattr(self, f.name), default))
        if self.seed < 0:
            raise ValueError(f"seed: must not be negative, got {self.seed}")
        if self.protocol not in PROTOCOLS:
            raise ValueError(f"protocol: {self.protocol!r} is not one of {', '.join(PROTOCOLS)}")
        if self.obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode: {self.obs_mode!r} is not one of {', '.join(OBS_MODES)}")
        if self.protocol == "multitask" and self.obs_mode not in GOAL_CONDITIONED:
            raise ValueError("obs_mode: the multitask protocol needs obs_mode='goal' or 'egocentric' (the task must "
                             "be observed)")
        self._check_sequential()
        if self.reward not in REWARD_MODES:
            raise ValueError(f"reward: {self.reward!r} is not one of {', '.join(REWARD_MODES)}")
        if self.train_start not in START_MODES:
            raise ValueError(f"train_start: {self.train_start!r} is not one of {', '.join(START_MODES)}")
        if not self.kitchens:
            raise ValueError("kitchens: at least one kitchen is needed")
        if len(set(self.kitchens)) != len(self.kitchens):
            raise ValueError(f"kitchens: duplicate entries in {list(self.kitchens)}")
        names = [display_name(k) for k in self.kitchens]
        if len(set(names)) != len(names):
            # Run files are named by a kitchen's short name: two of one name would share them.
            raise ValueError(f"kitchens: two kitchens share a short name in {names}")
        for name in ("episodes", "max_steps", "batch_size", "buffer_size", "patience", "eval_interval",
                     "checkpoint_interval", "n_step", "repeat", "memory_size",
                     "probe_interval", "fisher_batches", "distill_weight"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        if self.episodes > MAX_EPISODES:
            raise ValueError(f"episodes: must be at most {MAX_EPISODES:,}, got {self.episodes:,}")
        for name in ("plateau", "plateau_lr_drops", "restarts", "step_cost", "count_bonus", "ewc_lambda",
                     "distill_margin", "distill_consolidate"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must not be negative, got {getattr(self, name)}")
        if not 0 <= self.restart_unsolved < 1:
            raise ValueError(f"restart_unsolved: must lie in [0, 1), got {self.restart_unsolved}")
        if not 0 < self.plateau_lr_factor < 1:
            raise ValueError(f"plateau_lr_factor: must lie in (0, 1), got {self.plateau_lr_factor}")
        if self.dueling and self.fast_update:
            raise ValueError("dueling: fast_update's hand-written update has no dueling head; turn one of them off")
        if self.learning_starts < self.batch_size:
            raise ValueError(f"learning_starts: must be at least batch_size ({self.batch_size})")
        if self.buffer_size < self.batch_size:
            raise ValueError(f"buffer_size: must be at least batch_size ({self.batch_size})")
        if not valid_gamma(self.gamma):
            # `KitchenEnv` refuses a zero discount; refused here, a run fails before it writes config.json.
            raise ValueError(f"gamma: must lie in (0, 1], got {self.gamma}")
        for name in ("lr", "eps_decay"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        for name in ("eps_start", "eps_end"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name}: must lie in [0, 1], got {getattr(self, name)}")
        if not 0 < self.tau <= 1:
            raise ValueError(f"tau: must lie in (0, 1], got {self.tau}")

    def _check_sequential(self) -> None:
        """Refuse the sequential protocol's fields outside it, and the settings it cannot honour."""
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy: {self.strategy!r} is not one of {', '.join(STRATEGIES)}")
        if self.protocol != "sequential":
            # Silently ignored, a sequential-only setting would make a run look configured as it is not.
            for name in SEQUENTIAL_ONLY:
                if getattr(self, name) != ADDED_LATER[name]:
                    raise ValueError(f"{name}: only the sequential protocol has one (got {getattr(self, name)!r})")
            return
        for strategy, names in STRATEGY_FIELDS.items():
            for name in names if self.strategy != strategy else ():
                if getattr(self, name) != ADDED_LATER[name]:
                    raise ValueError(f"{name}: only the {strategy} strategy has one (got {getattr(self, name)!r} with "
                                     f"strategy {self.strategy!r})")
        if len(self.kitchens) < 2:
            raise ValueError("kitchens: the sequential protocol needs at least two kitchens, got "
                             f"{list(self.kitchens)}")
        self._check_adaptation()
        if self.obs_mode not in GOAL_CONDITIONED:
            raise ValueError("obs_mode: the sequential protocol needs obs_mode='goal' or 'egocentric' (one network "
                             "for every kitchen must observe the task)")
        if self.restarts and self.strategy != "distill":
            # A fresh network would throw away what the earlier phases learned; only distillation's
            # teachers, kept outside the network, can bring it back.
            raise ValueError(f"restarts: only the distill strategy restarts a sequential phase; got {self.restarts} "
                             f"with strategy {self.strategy!r}, use 0")
        if self.eval_target:
            # The online network is the one that carries on into the next phase and is scored.
            raise ValueError("eval_target: the sequential protocol judges the online network only")
        if self.strategy in ("agem", "gem", "ewc", "distill") and self.fast_update:
            raise ValueError(f"fast_update: the {self.strategy} strategy works on autograd's gradients; turn "
                             "fast_update off")

    def _check_adaptation(self) -> None:
        """Refuse an ``adapt_from`` without the kitchens it hands on, or with no new kitchen after them."""
        if not self.adapt_from:
            if self.inherited:
                raise ValueError(f"inherited: only an adaptation run (adapt_from) inherits kitchens, got "
                                 f"{self.inherited}")
            return
        if not os.path.isabs(self.adapt_from):
            # A relative path would make the run depend on the directory it is started from.
            raise ValueError(f"adapt_from: must be an absolute path, got {self.adapt_from!r}")
        if not 1 <= self.inherited < len(self.kitchens):
            raise ValueError(f"inherited: must lie in [1, {len(self.kitchens) - 1}] (adapt_from's kitchens, then at "
                             f"least one new one), got {self.inherited}")

    def to_json(self) -> dict[str, Any]:
        """Return the config as a JSON-serialisable dict (tuples become lists)."""
        doc = dataclasses.asdict(self)
        doc["kitchens"] = list(self.kitchens)
        doc["hidden"] = list(self.hidden)
        return doc

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> TrainConfig:
        """Build a config from `to_json`'s output.

        Args:
            doc: The dict, as read from ``config.json``.

        Returns:
            The config.

        Raises:
            ValueError: For an unknown field or a bad value.
        """
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(doc) - names)
        if unknown:
            raise ValueError(f"config: unknown field(s) {', '.join(unknown)}")
        return cls(**doc)

    def digest(self) -> str:
        """Return a short hash of every field, which checkpoints carry to detect a mismatched run.

        Every field is hashed, so a checkpoint stays tied to the values its run used whatever the
        defaults become (``config.json`` stores every field too); a field of `ADDED_LATER` is left out
        at the value the runs written before it are read with.
        """
        doc = self.to_json()
        for name, before in ADDED_LATER.items():
            if doc[name] == before:
                del doc[name]
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(b"config-v2:" + text.encode()).hexdigest()[:16]

    def legacy_digest(self) -> str:
        """Return the hash that runs written before `digest` covered every field carry.

        It hashed only the fields that differ from the defaults of this version, so it matches a run
        of an older version only while the defaults it ran with are unchanged.
        """
        defaults = TrainConfig().to_json()
        changed = {key: value for key, value in self.to_json().items() if defaults.get(key) != value}
        return hashlib.sha256(json.dumps(changed, sort_keys=True).encode()).hexdigest()[:16]

    def env_config(self, kitchen: str) -> EnvConfig:
        """Return the config of the env the run trains and evaluates in for one of its kitchens.

        Args:
            kitchen: One of `kitchens`.

        Returns:
            The kitchen with the run's observation mode, reward and discount.
        """
        return EnvConfig(scene=kitchen, obs_mode=self.obs_mode, reward=self.reward, gamma=self.gamma)

    def matches(self, digest: object) -> bool:
        """Return whether a checkpoint's ``config_digest`` names this config (in either scheme)."""
        return digest in (self.digest(), self.legacy_digest())


TUNED: dict[str, Any] = {
    "reward": "potential",
    "obs_mode": "goal",
    "train_start": "alternate",
    "n_step": 3,
    "lr": 1e-3,
    "eps_decay": 30_000.0,
    "patience": 1,
    "plateau": 300,
    "subgoal_starts": True,
    "eval_target": True,
    "restarts": 2,
    "restart_unsolved": 0.25,
}
"""The command line's defaults where they deviate from Algorithm 2 (`TrainConfig`'s own defaults).

Each deviation, its reason and the measurements behind it are in ``docs/learner.md``;
``kitchen-sim train --paper`` trains with Algorithm 2 unchanged."""

SEQUENTIAL: dict[str, Any] = {"restarts": 0, "eval_target": False}
"""On top of `TUNED`, the command line's defaults for ``--protocol sequential``: no restarts (only
``distill`` may have them, `SEQUENTIAL_DISTILL`), and its online network judged alone
(`TrainConfig._check_sequential`)."""

SEQUENTIAL_DISTILL: dict[str, Any] = {"restarts": TUNED["restarts"], "distill_consolidate": 5000}
"""On top of `SEQUENTIAL`, the command line's defaults for ``--strategy distill``: its phases restart as
per-kitchen ones do, since a fresh network gets the earlier kitchens back from their teachers, and end
by holding every teacher's greedy actions (at most 5,000 steps, a few seconds; a benchmark network
that the distillation loss alone held in 10,175 steps held in 606 with the hinge)."""

MULTITASK: dict[str, Any] = {
    "hidden": (256, 256),
    "buffer_size": 50_000,
    "eps_decay": 150_000.0,
    "plateau": 500,
    "restarts": 0,
    "lr": 5e-4,
}
"""On top of `TUNED`, the command line's defaults for ``--protocol multitask``: one network for five
kitchens gets four times the width, five times the replay and five times the exploration schedule
(a round plays five episodes), so that each kitchen sees what it would see in its own phase, and
half the learning rate (with 1e-3, seed 2 stopped one action over on lights-off). The
plateau window is 500 rounds: all five kitchens must be optimal at one evaluation, which takes more
evaluations to happen than one kitchen does (seeds 0, 1 and 2 got there at rounds 790, 625 and
433). No restarts: an attempt costs several minutes, and none of the four restarted attempts
measured became exact."""


def cli_values(protocol: str = "per-kitchen", *, paper: bool = False, strategy: str | None = None) -> dict[str, Any]:
    """Return the field values ``kitchen-sim train --protocol PROTOCOL`` sets before its other flags.

    Args:
        protocol: One of `PROTOCOLS`.
        paper: ``--paper``: Algorithm 2's values instead of `TUNED` (and `MULTITASK` or `SEQUENTIAL`).
        strategy: ``--strategy``, when given: ``distill`` adds `SEQUENTIAL_DISTILL`.

    Returns:
        ``protocol``, ``obs_mode`` and ``until_optimal`` (on), plus the tuned values unless ``paper``.
    """
    extra = {"multitask": MULTITASK, "sequential": SEQUENTIAL}.get(protocol, {})
    if protocol == "sequential" and strategy == "distill":
        extra = {**extra, **SEQUENTIAL_DISTILL}
    values = {} if paper else {**TUNED, **extra}
    obs_mode = "goal" if protocol in ("multitask", "sequential") else values.get("obs_mode", "paper")
    return {**values, "protocol": protocol, "obs_mode": obs_mode, "until_optimal": True}


def epsilon(config: TrainConfig, t: int) -> float:
    """Return the exploration rate after ``t`` env steps of one network.

    Args:
        config: The run's config.
        t: Env steps taken so far by this network.

    Returns:
        eps = end + (start - end) exp(-t / decay).
    """
    return config.eps_end + (config.eps_start - config.eps_end) * math.exp(-t / config.eps_decay)


def _normalised(name: str, value: Any, default: Any) -> Any:
    """A field's value as its default's type (a list as a tuple, a numpy number as a Python one), or ValueError."""
    if isinstance(default, bool):
        if isinstance(value, bool | np.bool_):
            return bool(value)
    elif isinstance(default, int):
        if isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_):
            return int(value)
    elif isinstance(default, float):
        if isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_) and math.isfinite(value):
            # A Python int stays one: config digests hash the JSON, where 3 and 3.0 differ.
            return value if isinstance(value, int) else float(value)
    elif isinstance(default, tuple):
        kind = numbers.Integral if isinstance(default[0], int) else str
        if isinstance(value, list | tuple) and all(isinstance(v, kind) and not isinstance(v, bool) for v in value):
            return tuple(int(v) if kind is numbers.Integral else v for v in value)
    elif isinstance(value, type(default)):
        return value
    expected = f"a list of {type(default[0]).__name__}" if isinstance(default, tuple) else type(default).__name__
    raise ValueError(f"{name}: expected {expected}, got {value!r}")
