"""A count-based exploration bonus over the discrete observations a network has reached."""

from __future__ import annotations

import hashlib
import math

import numpy as np


class CountBonus:
    """Pays ``scale / sqrt(n)`` for reaching an observation for the n-th time (MBIE-EB's bonus).

    The env's observations encode a finite state (one-hot fields and small integer counts), so an
    observation's bytes key its state, in any kitchen and of any size: no kitchen-specific constant
    enters. The bonus is added to the reward the learner stores, and it fades as the kitchen becomes
    known, so the learned values tend to the env's own. Keys are 8-byte BLAKE2 digests, the same in
    every process. A multitask phase has one count for all its kitchens, so an observation that
    two kitchens share counts once for both.

    Args:
        scale: The bonus of an observation never reached before; 0 pays nothing and counts nothing.
    """

    def __init__(self, scale: float) -> None:
        self.scale = scale
        self.counts: dict[int, int] = {}

    def __len__(self) -> int:
        return len(self.counts)

    def __call__(self, obs: np.ndarray) -> float:
        """Count one arrival at ``obs`` and return its bonus.

        Args:
            obs: The observation reached.

        Returns:
            ``scale / sqrt(n)``, n counting this arrival.
        """
        if not self.scale:
            return 0.0
        key = int.from_bytes(hashlib.blake2b(obs.tobytes(), digest_size=8).digest(), "little", signed=True)
        n = self.counts.get(key, 0) + 1
        self.counts[key] = n
        return self.scale / math.sqrt(n)

    def state_dict(self) -> dict[str, np.ndarray]:
        """The counts as two int64 arrays, keys and counts, for a checkpoint."""
        return {"keys": np.fromiter(self.counts, np.int64, len(self.counts)),
                "counts": np.fromiter(self.counts.values(), np.int64, len(self.counts))}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore the counts of `state_dict`.

        Args:
            state: ``keys`` and ``counts``, of one length.

        Raises:
            ValueError: If the two arrays differ in length or a count is not positive.
        """
        keys, counts = np.asarray(state["keys"]), np.asarray(state["counts"])
        if keys.shape != counts.shape or keys.ndim != 1 or (counts < 1).any():
            raise ValueError("count bonus: keys and counts must be two 1-d arrays of one length, counts positive")
        self.counts = dict(zip(keys.tolist(), counts.tolist(), strict=True))
