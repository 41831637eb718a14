"""Command-line interface: ``robustjump <command> [options]``.

This is the only module that prints.  Every sub-command lives in
``robustjump/commands/<name>.py`` and exposes ``register(subparsers)``.  Errors raised on
purpose by the package become one line on stderr and exit status 2; anything else becomes
one line and exit status 1 (set ``ROBUSTJUMP_DEBUG=1`` to see the traceback).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from robustjump import __version__
from robustjump.errors import RobustJumpError

__all__ = ["main", "build_parser"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = ("preimage", "plan", "reproduce", "validate", "route")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, status 2, like argparse but shorter
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = _Parser(
        prog="robustjump",
        description="Plan robot maneuvers that are robust to the timing of a discrete "
        "transition (the climbing robot's detach instant).",
    )
    parser.add_argument("--version", action="version", version=f"robustjump {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"robustjump.commands.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except RobustJumpError as err:
        print(f"robustjump {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"robustjump {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as err:  # noqa: BLE001 - never show a traceback to a user
        if os.environ.get("ROBUSTJUMP_DEBUG"):
            raise
        msg = str(err).splitlines()[0] if str(err) else ""
        print(
            f"robustjump {args.command}: internal error: {type(err).__name__}: {msg}",
            file=sys.stderr,
        )
        return 1
