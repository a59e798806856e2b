"""A quiet PyBullet DIRECT client: no GUI, no shared memory, no start-up chatter on stdout."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def quiet_stdout(target: str | None = None) -> Iterator[None]:
    """Redirect the C-level stdout, where PyBullet prints, so that `--json` output stays clean.

    Args:
        target: A file to send it to; None sends it to stderr.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    sink = os.open(target, os.O_WRONLY) if target else None
    try:
        os.dup2(sink if sink is not None else 2, 1)
        yield
    finally:
        sys.stdout.flush()
        # PyBullet prints through C stdio, which buffers; flush it while the redirect still holds.
        _LIBC.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        if sink is not None:
            os.close(sink)


@contextlib.contextmanager
def _silenced() -> Iterator[None]:
    """Silence both C-level streams: for the build banner PyBullet prints on import and connect."""
    sys.stderr.flush()
    saved = os.dup(2)
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 2)
        with quiet_stdout(os.devnull):
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(sink)


# The build banner says nothing a user needs; warnings from loading URDFs still go to stderr.
with _silenced():
    import pybullet  # noqa: E402


def connect() -> int:
    """Open a new DIRECT physics client, configured by `configure`.

    Returns:
        The client id, to pass as ``physicsClientId``.
    """
    with _silenced():
        client = pybullet.connect(pybullet.DIRECT)
    configure(client)
    return client


def configure(client: int) -> None:
    """Set the engine parameters every client runs with (again after ``resetSimulation``, which drops them).

    Args:
        client: The client id.
    """
    # Bullet's solver stops early once every constraint's residual is small, which couples a falling
    # body to every other constraint in the world (door joints, and contacts left from earlier
    # drops): a settled pose then depended, rarely and in the last digits, on the world's history.
    # Running every iteration makes it a function of what the falling body touches.
    pybullet.setPhysicsEngineParameter(deterministicOverlappingPairs=1, solverResidualThreshold=0.0,
                                       physicsClientId=client)


__all__ = ["configure", "connect", "pybullet", "quiet_stdout"]
