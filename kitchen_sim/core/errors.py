"""Typed errors. Each one names the file, field or value at fault in its message."""

from __future__ import annotations


class KitchenSimError(Exception):
    """Base class of every error kitchen_sim raises on bad input."""


class SpecError(KitchenSimError):
    """A scene spec is malformed: the message names the file and the field path."""

    def __init__(self, message: str, *, path: str | None = None, field: str | None = None) -> None:
        """Create the error.

        Args:
            message: What is wrong.
            path: The spec file, when there is one.
            field: The dotted field path at fault, such as ``furniture[2].size``.
        """
        self.path = path
        self.field = field
        where = ": ".join(part for part in (path, field) if part)
        super().__init__(f"{where}: {message}" if where else message)


class SceneError(KitchenSimError):
    """A compiled scene (URDF or manifest) is missing or malformed."""


class UnknownKitchenError(KitchenSimError, KeyError):
    """A kitchen name is neither bundled nor a path to a spec."""

    def __str__(self) -> str:
        """Return the message without KeyError's quoting."""
        return str(self.args[0]) if self.args else ""


class EpisodeError(KitchenSimError):
    """An episode file is truncated, corrupt, from a future version, or for an unknown kitchen."""


class CheckpointError(KitchenSimError):
    """A checkpoint or run directory is corrupt or does not match the run."""


class MissingDependencyError(KitchenSimError):
    """An optional package that a command needs is not installed: the message says what to install."""


TRAIN_EXTRA_HINT = ("pip install 'kitchen-sim[train]' (on a CPU-only machine, first: "
                    "pip install torch --index-url https://download.pytorch.org/whl/cpu)")
"""How to install the learner's dependencies, for errors that need them."""
