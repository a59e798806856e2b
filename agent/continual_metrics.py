"""Continual-learning metrics of a performance matrix: P, F, BWT and FWT.

R[i][j] is a score (success, or the optimal-action ratio) on kitchen j after phase i. A sequence of
T phases trains one kitchen each, k_i in phase i, possibly visiting a kitchen again (``repeat``);
every phase counts as its own task, so a kitchen trained twice contributes twice. ``b[j]`` is the
score of the randomly initialised network on kitchen j before any training.

- P, performance: the mean of the last row.
- F, forgetting (Continual World, Wołczyk et al. 2021): (1/T) Σ_i (R[i][k_i] − R[T−1][k_i]), the
  score at the end of each phase on its kitchen minus the final score there, averaged over every
  phase; the last contributes 0, as Continual World's last task does.
- BWT, backward transfer (GEM, Lopez-Paz and Ranzato 2017): 1/(T−1) Σ_{i<T−1} (R[T−1][k_i] − R[i][k_i]).
  Without repeats F = −BWT·(T−1)/T: the two divide the same sum by T and by T − 1.
- FWT, forward transfer (GEM): 1/(T−1) Σ_{i≥1} (R[i−1][k_i] − b[k_i]), the score on each phase's
  kitchen just before the phase, against the untrained network's.

A one-phase sequence has no later phase to forget in or transfer to: its F, BWT and FWT are None.

An online adaptation run, which continues a finished run on new kitchens, also reports what the old
kitchens lost (`lost`): each one's score before its first phase minus its score at the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def transfer_metrics(matrix: Sequence[Sequence[float]], trained: Sequence[int],
                     baseline: Sequence[float]) -> dict[str, float | None]:
    """Return P, F, BWT and FWT of one performance matrix.

    Args:
        matrix: ``R[i][j]``, one row per phase, one column per kitchen.
        trained: The kitchen (column) each phase trained, one per row.
        baseline: ``b[j]``, the untrained network's score on each kitchen.

    Returns:
        ``{"P", "F", "BWT", "FWT"}``.

    Raises:
        ValueError: If the rows, ``trained`` and ``baseline`` do not fit together.
    """
    phases, kitchens = len(matrix), len(baseline)
    if phases == 0 or len(trained) != phases or any(len(row) != kitchens for row in matrix):
        raise ValueError(f"a {phases}-row matrix needs one trained kitchen per row and {kitchens} scores a row")
    if sorted(set(trained)) != list(range(kitchens)):
        raise ValueError(f"trained: every one of the {kitchens} kitchens must have a phase, got {list(trained)}")
    last = matrix[-1]
    performance = sum(last) / kitchens
    if phases == 1:
        return {"P": performance, "F": None, "BWT": None, "FWT": None}
    # Each phase's score on its own kitchen when it ended, and that kitchen's final score.
    drops = [matrix[i][k] - last[k] for i, k in enumerate(trained)]
    return {"P": performance,
            "F": sum(drops) / phases,  # the last phase's drop is 0
            "BWT": -sum(drops[:-1]) / (phases - 1),
            "FWT": sum(matrix[i - 1][trained[i]] - baseline[trained[i]] for i in range(1, phases)) / (phases - 1)}


def lost(names: Sequence[str], before: Sequence[float], after: Sequence[float]) -> dict[str, Any]:
    """Return what each kitchen lost between two rows of scores, and the mean loss.

    Args:
        names: The kitchens.
        before: Their scores before (an adaptation run's ``before`` row).
        after: Their scores after (its last row of R).

    Returns:
        ``{"kitchens": {name: before - after}, "mean": ...}``; positive is forgetting.

    Raises:
        ValueError: If the three do not have one entry per kitchen, or there is none.
    """
    if not names or not len(names) == len(before) == len(after):
        raise ValueError(f"{len(names)} kitchens need as many scores before ({len(before)}) and after ({len(after)})")
    drops = {name: b - a for name, b, a in zip(names, before, after, strict=True)}
    return {"kitchens": drops, "mean": sum(drops.values()) / len(drops)}


def episode_transfer(adapted: int | None, scratch: int | None, budget: int, scratch_budget: int | None = None
                     ) -> float:
    """Return forward transfer FT in episodes to optimal: 1 − adapted / from scratch.

    Args:
        adapted: Episodes the kitchen's phase took to become optimal with 0 fails; None: never.
        scratch: Episodes its from-scratch run took; None: never.
        budget: The phase's most episodes (`agent.rundir.budget_episodes`), charged when it never became
            optimal (as a sweep charges it).
        scratch_budget: The from-scratch run's, charged likewise; None: ``budget``.

    Returns:
        0 when both took as many episodes, up to 1 when the phase needed fewer, below 0 when it needed more.
    """
    budgets = (budget, budget if scratch_budget is None else scratch_budget)
    charged = [b if e is None else e for e, b in zip((adapted, scratch), budgets, strict=True)]
    return 1 - charged[0] / charged[1]
