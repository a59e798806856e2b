"""A quiet PyBullet DIRECT client: no GUI, no shared memory, no start-up chatter on stdout."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send the C-level stdout to stderr, so `--json` output stays clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


with _stdout_to_stderr():
    import pybullet  # noqa: E402  (imported here so its build banner goes to stderr)


def connect() -> int:
    """Open a new DIRECT physics client.

    Returns:
        The client id, to pass as ``physicsClientId``.
    """
    with _stdout_to_stderr():
        client = pybullet.connect(pybullet.DIRECT)
    pybullet.setPhysicsEngineParameter(deterministicOverlappingPairs=1, physicsClientId=client)
    return client


__all__ = ["connect", "pybullet"]
