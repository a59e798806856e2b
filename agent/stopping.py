"""When a phase stops: per-kitchen progress and the evaluation record its stopping rules read.

`KitchenProgress` counts one kitchen's training episodes and records how its phase ended.
`StoppingTracker` follows the greedy evaluations of the phase being trained and applies
``TrainConfig``'s rules to them: ``until_optimal`` with ``patience``, the ``plateau`` stop, its
learning-rate drops (``plateau_lr_drops``), and the restarts (``restarts``, ``restart_unsolved``).
It decides; the trainer acts (saves the policy, lowers the learning rate, starts a fresh network).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

from agent.config import TrainConfig

WINDOW = 100
"""Episodes in a kitchen's moving average of returns and successes."""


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

    def record_episode(self, ret: float, success: bool) -> None:
        """Count one training episode with its return and whether it completed the task."""
        self.episodes += 1
        self.goals += int(success)
        self.returns = (self.returns + [ret])[-WINDOW:]
        self.successes = (self.successes + [int(success)])[-WINDOW:]

    def average_return(self) -> float:
        """Return the mean return of the last `WINDOW` episodes (at least one must have been played)."""
        return sum(self.returns) / len(self.returns)


class Verdict(NamedTuple):
    """What the trainer does after an evaluation.

    Attributes:
        keep: Save the evaluated policy: it scores at least as well as the one saved.
        drop_lr: Multiply the learning rate by ``plateau_lr_factor`` (a plateau, with drops left).
        stop: End the phase (``until_optimal`` only); the kitchens' ``stopped_by`` says why.
    """

    keep: bool
    drop_lr: bool
    stop: bool


class StoppingTracker:
    """The evaluation record of the phase being trained, and the rules that stop or restart it.

    A phase is one or more attempts, each a fresh network; scores rank evaluations and compare as
    lists (e.g. kitchens solved, then fewer actions, then fewer fails), higher being better, and
    the first element must count the kitchens solved.

    Args:
        config: The run's config (its stopping fields).

    Attributes:
        streak: Optimal evaluations in a row, in this attempt.
        streak_start: The first kitchen's episodes when the streak began.
        best: This attempt's best score, for the plateau stop.
        kept: The saved policy's score, over all attempts of the phase.
        since_best: Evaluations since ``best`` last strictly improved.
        lr_drops: Learning-rate drops in this attempt.
        attempt: The attempt, from 0; it joins the seed of every attempt after the first.
    """

    STATE = ("streak", "streak_start", "best", "kept", "since_best", "lr_drops", "attempt")
    """The attributes `state_dict` saves, in the order the resumable state has always listed them."""

    def __init__(self, config: TrainConfig) -> None:
        self.config = config
        self.streak = 0
        self.streak_start = 0
        self.best: list[float] | None = None
        self.kept: list[float] | None = None
        self.since_best = 0
        self.lr_drops = 0
        self.attempt = 0

    def start_phase(self) -> None:
        """Forget the previous phase's record, kept policy included, for its first attempt."""
        self.kept = None
        self.start_attempt()

    def start_attempt(self) -> None:
        """Reset the record of one attempt; the kept policy's score and the attempt number stay."""
        self.streak = 0
        self.streak_start = 0
        self.best = None
        self.since_best = 0
        self.lr_drops = 0

    def end_phase(self) -> None:
        """Number the next phase's attempts from 0 again; the rest stays, as the state saved then holds it."""
        self.attempt = 0

    def observe(self, kitchens: list[KitchenProgress], score: list[float], optimal: bool) -> Verdict:
        """Record one evaluation of the phase and decide what follows it.

        Sets each kitchen's ``episodes_to_optimal``, ``stopped_by`` and ``lr_drops``.

        Args:
            kitchens: The phase's kitchens, in order.
            score: The evaluation's rank (see the class).
            optimal: Whether every kitchen's rollout was optimal.

        Returns:
            Whether to keep the policy, lower the learning rate, and stop.
        """
        config = self.config
        if optimal:
            if self.streak == 0:
                self.streak_start = kitchens[0].episodes
            self.streak += 1
        else:
            self.streak = 0
        if self.best is None or score > self.best:
            self.since_best = 0
        else:
            self.since_best += 1
        if self.best is None or score >= self.best:
            self.best = score
        # Ties go to the newest policy.
        keep = self.kept is None or score >= self.kept
        if keep:
            self.kept = score
        for k in kitchens:
            k.episodes_to_optimal = self.streak_start if optimal else None
        plateaued = config.plateau > 0 and self.best[0] == len(kitchens) and self.since_best >= config.plateau
        drop_lr = plateaued and self.lr_drops < config.plateau_lr_drops
        if drop_lr:
            # Reduce-on-plateau: a smaller step resolves the ~1 % value gap between an optimal plan and
            # one a step longer, which the larger step that learned the task quickly keeps jumping over.
            self.lr_drops += 1
            self.since_best = 0
            plateaued = False
            for k in kitchens:
                k.lr_drops = self.lr_drops
        patient = self.streak >= config.patience
        stop = config.until_optimal and (patient or plateaued)
        for k in kitchens:
            k.stopped_by = ("optimal" if patient else "plateau") if stop else "episodes"
        return Verdict(keep, drop_lr, stop)

    def should_restart(self, kitchens: list[KitchenProgress], stop: bool, played: int) -> bool:
        """Whether the attempt just evaluated gives way to a fresh network.

        It does, while restarts remain, when it stopped on a plateau above the optimum, or when its
        greedy policy has not once completed every kitchen after ``restart_unsolved`` of its budget.

        Args:
            kitchens: The phase's kitchens, with ``stopped_by`` set by `observe`.
            stop: `observe`'s verdict.
            played: Rounds the attempt has played.
        """
        config = self.config
        if not config.until_optimal or self.attempt >= config.restarts:
            return False
        if stop:
            return kitchens[0].stopped_by == "plateau"
        never_solved = self.best is None or self.best[0] < len(kitchens)
        late = played >= config.restart_unsolved * config.episodes
        return bool(config.restart_unsolved) and never_solved and late

    def restart(self, kitchens: list[KitchenProgress]) -> None:
        """Begin the next attempt of the phase, keeping the saved policy's score to beat."""
        self.attempt += 1
        for k in kitchens:
            k.restarts = self.attempt
        self.start_attempt()

    def state_dict(self) -> dict[str, Any]:
        """Return the record as JSON-serialisable values, keyed by attribute."""
        return {name: getattr(self, name) for name in self.STATE}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore `state_dict`'s output; states saved before a counter existed get its old meaning.

        Raises:
            KeyError: If ``streak``, ``streak_start`` or ``best`` is missing.
        """
        self.streak, self.streak_start, self.best = state["streak"], state["streak_start"], state["best"]
        # Before the kept policy had its own score it was the best one.
        self.kept = state.get("kept", self.best)
        self.since_best = state.get("since_best", 0)
        self.lr_drops = state.get("lr_drops", 0)
        self.attempt = state.get("attempt", 0)
