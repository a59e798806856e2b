"""The one-hot observation of Algorithm 1, and its goal-conditioned extension.

``paper`` mode: ``s = zeros[|O|][|P| + 1]``; for each visible object type ``v``, ``s[v][0] = 1`` if an
object of that type is reachable and ``s[v][1 + p] = 1`` for each property ``p`` it has; the rows are
flattened and the agent's ``[x, y, z]`` is appended. ``goal`` mode appends a heading one-hot, the held
object's type, and the current sub-goal as an interaction-action one-hot and an object-type one-hot.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from kitchen_sim.core.actions import INTERACTION_ACTIONS, Actions
from kitchen_sim.core.mdp import OBS_MODES
from kitchen_sim.core.vocabulary import IDX_TO_PROPERTY, IDX_TO_TYPE, OBJECT_TYPES, PROPERTIES, TYPE_TO_IDX

N_TYPES = len(OBJECT_TYPES)
N_PROPS = len(PROPERTIES)
ROW = N_PROPS + 1
PAPER_SIZE = N_TYPES * ROW + 3
"""``|O|(|P|+1) + 3``: 18 types and 13 properties give 255."""
N_HEADINGS = 4
GOAL_EXTRA = N_HEADINGS + N_TYPES + len(INTERACTION_ACTIONS) + N_TYPES
GOAL_SIZE = PAPER_SIZE + GOAL_EXTRA

HEADING_OFFSET = PAPER_SIZE
HELD_OFFSET = HEADING_OFFSET + N_HEADINGS
SUBGOAL_ACTION_OFFSET = HELD_OFFSET + N_TYPES
SUBGOAL_TYPE_OFFSET = SUBGOAL_ACTION_OFFSET + len(INTERACTION_ACTIONS)


def obs_size(mode: str) -> int:
    """Return the observation length of a mode.

    Args:
        mode: ``paper`` or ``goal``.

    Returns:
        The vector length.

    Raises:
        ValueError: If the mode is unknown.
    """
    if mode == "paper":
        return PAPER_SIZE
    if mode == "goal":
        return GOAL_SIZE
    raise ValueError(f"Unknown obs_mode: {mode!r} (expected one of {', '.join(OBS_MODES)})")


def encode(
    mode: str,
    visible: Iterable[tuple[str, bool, Mapping[str, bool]]],
    position: tuple[float, float, float],
    heading: int = 0,
    held_type: str | None = None,
    subgoal: tuple[Actions, str] | None = None,
) -> np.ndarray:
    """Encode one observation.

    Args:
        mode: ``paper`` or ``goal``.
        visible: For each visible object: its type, whether it is reachable, and its properties.
        position: The agent's ``[x, y, z]`` in metres.
        heading: Heading index (``goal`` mode).
        held_type: Type of the held object, or None (``goal`` mode).
        subgoal: Current sub-goal action and object type, or None when the task is done (``goal`` mode).

    Returns:
        A float32 vector of length `obs_size(mode)`.
    """
    out = np.zeros(obs_size(mode), dtype=np.float32)
    for otype, reachable, states in visible:
        base = TYPE_TO_IDX[otype] * ROW
        if reachable:
            out[base] = 1.0
        for p, name in IDX_TO_PROPERTY.items():
            if states[name]:
                out[base + 1 + p] = 1.0
    out[PAPER_SIZE - 3:PAPER_SIZE] = position
    if mode == "goal":
        out[HEADING_OFFSET + heading] = 1.0
        if held_type is not None:
            out[HELD_OFFSET + TYPE_TO_IDX[held_type]] = 1.0
        if subgoal is not None:
            out[SUBGOAL_ACTION_OFFSET + INTERACTION_ACTIONS.index(subgoal[0])] = 1.0
            out[SUBGOAL_TYPE_OFFSET + TYPE_TO_IDX[subgoal[1]]] = 1.0
    return out


def decode_visible(obs: np.ndarray) -> dict[str, dict[str, bool]]:
    """Read back which types an observation shows, with their reachable bit and set properties.

    Args:
        obs: An observation in either mode.

    Returns:
        Type name to ``{"reachable": bool, <property>: True, ...}`` for each visible type.
    """
    out: dict[str, dict[str, bool]] = {}
    for t, name in IDX_TO_TYPE.items():
        row = obs[t * ROW:(t + 1) * ROW]
        if row.any():
            entry = {"reachable": bool(row[0])}
            entry.update({IDX_TO_PROPERTY[p]: True for p in range(N_PROPS) if row[1 + p]})
            out[name] = entry
    return out


def index_table(mode: str) -> list[tuple[int, str]]:
    """Return what each index of an observation means, for documentation and debugging.

    Args:
        mode: ``paper`` or ``goal``.

    Returns:
        (index, meaning) pairs.
    """
    rows = []
    for t, name in IDX_TO_TYPE.items():
        rows.append((t * ROW, f"{name}: reachable"))
        rows.extend((t * ROW + 1 + p, f"{name}: {prop}") for p, prop in IDX_TO_PROPERTY.items())
    rows.extend((PAPER_SIZE - 3 + k, f"agent {axis} (m)") for k, axis in enumerate("xyz"))
    if mode == "goal":
        rows.extend((HEADING_OFFSET + h, f"heading {90 * h} deg") for h in range(N_HEADINGS))
        rows.extend((HELD_OFFSET + t, f"holding {name}") for t, name in IDX_TO_TYPE.items())
        rows.extend((SUBGOAL_ACTION_OFFSET + k, f"sub-goal action {a.name}") for k, a in enumerate(INTERACTION_ACTIONS))
        rows.extend((SUBGOAL_TYPE_OFFSET + t, f"sub-goal object {name}") for t, name in IDX_TO_TYPE.items())
    return rows
