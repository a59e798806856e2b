"""The MDP's fixed definitions, each defined once: the grid, the episode length and the env's modes.

Everything that needs one of these facts imports it from here, so the simulator, the recorder, the
benchmarks and the learner cannot drift apart.
"""

from __future__ import annotations

from typing import NamedTuple

GRID = 0.25
"""Metres between neighbouring cells; a move is one cell, and every pose lies on this grid."""
MAX_EPISODE_STEPS = 100
"""Actions after which an episode is truncated (the registered ids' time limit, and the learner's)."""
OBS_MODES = ("paper", "goal", "egocentric")
"""Observation layouts: Algorithm 1's vector; that plus heading, held type and sub-goal; and a
layout-invariant one in the robot's frame, with an episode memory (`kitchen_sim.env.encoding`)."""
REWARD_MODES = ("paper", "potential")
"""Figure 1's reward, and its terms used as a potential (see docs/mdp.md)."""
START_MODES = ("fixed", "random")
"""Where an episode starts: the kitchen's start pose, or a random reachable pose."""
TARGET_RULES = ("nearest", "goal")
"""Which reachable object an interaction acts on: the one nearest the view's centre, or the goal's."""


def valid_gamma(gamma: float) -> bool:
    """Return whether a discount lies in (0, 1], the range the potential reward and the learner accept.

    Args:
        gamma: The discount.

    Returns:
        Whether it is allowed.
    """
    return 0 < gamma <= 1


class Pose(NamedTuple):
    """A robot pose: a grid cell and a heading index (0 = +x, 1 = +y, 2 = -x, 3 = -y).

    Attributes:
        i: Cell index along x.
        j: Cell index along y.
        heading: Heading index.
    """

    i: int
    j: int
    heading: int

    @property
    def cell(self) -> tuple[int, int]:
        """The grid cell (i, j)."""
        return (self.i, self.j)
