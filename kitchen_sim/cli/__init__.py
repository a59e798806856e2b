"""The ``kitchen-sim`` command line: a thin front end over functions tests can call directly.

Every command takes ``--json``, which prints one JSON document on stdout and nothing else there;
progress and logs go to stderr. Exit codes (`EXIT_CODES`, and docs/cli.md): 0 on success, 1 when the
command ran but its verdict is negative (``evaluate`` with a kitchen not solved, ``replay`` with a
divergence), 2 on bad input with a one-line error, 130 when interrupted. A command or group given
without its verb prints its help, with code 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from kitchen_sim import __version__
from kitchen_sim.cli.extensions import extensions
from kitchen_sim.core.errors import KitchenSimError

#: The simulator's modules that each define ``register(subparsers)``; installed extensions add theirs
#: (`kitchen_sim.cli.extensions`).
COMMAND_MODULES: tuple[str, ...] = (
    "kitchen_sim.cli.world_commands",
    "kitchen_sim.cli.scene_commands",
    "kitchen_sim.cli.record_commands",
)


EXIT_CODES = {0: "success", 1: "ran, but the verdict is negative (a kitchen not solved, a replay that diverged)",
              2: "bad input: a one-line error names the file, field or argument", 130: "interrupted"}
"""What each exit code of ``kitchen-sim`` means."""


class UsageError(KitchenSimError):
    """A bad command-line argument."""


def seed(text: str) -> int:
    """Parse a ``--seed`` value: a non-negative integer, as numpy's generators need.

    Args:
        text: The argument.

    Returns:
        The seed.

    Raises:
        argparse.ArgumentTypeError: If it is not a non-negative integer.
    """
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        """Print a one-line error naming the argument at fault, and exit with code 2."""
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def emit(args: argparse.Namespace, document: Any, text: str) -> None:
    """Print a command's result: the JSON document with ``--json``, else the human-readable text.

    Args:
        args: Parsed arguments (reads ``args.json``).
        document: JSON-serialisable result.
        text: Human-readable form.
    """
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(document, indent=2, sort_keys=False) + "\n")
    else:
        sys.stdout.write(text.rstrip("\n") + "\n")
    sys.stdout.flush()


def show_help(parser: argparse.ArgumentParser) -> int:
    """Print a parser's help, for a command group given without its verb.

    Args:
        parser: The command's parser.

    Returns:
        2, the exit code of a usage error.
    """
    parser.print_help()
    return 2


def build_parser() -> argparse.ArgumentParser:
    """Build the parser with every available command registered.

    Returns:
        The parser.
    """
    parser = _Parser(prog="kitchen-sim", description="Headless physics-backed kitchens for task-and-motion planning.",
                     epilog="exit codes: " + "; ".join(f"{code} {meaning}" for code, meaning in EXIT_CODES.items()))
    parser.add_argument("--version", action="version", version=f"kitchen-sim {__version__}")
    parser.set_defaults(func=lambda args: show_help(parser))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in (*map(importlib.import_module, COMMAND_MODULES), *extensions()):
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Args:
        argv: Arguments without the program name; ``sys.argv[1:]`` if None.

    Returns:
        The exit code.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KitchenSimError as exc:
        print(f"kitchen-sim: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"kitchen-sim: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # A path that cannot be read or written (missing, a directory, no permission, disk full).
        print(f"kitchen-sim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kitchen-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
