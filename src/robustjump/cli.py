"""Command-line interface: ``robustjump <command> [options]``.

This is the only module that prints.  Every sub-command lives in
``robustjump/commands/<name>.py`` and exposes ``register(subparsers)``.  Every failure is
one line on stderr and an exit status (:func:`robustjump.errors.exit_status`): 2 for bad
input (arguments, configuration, input files, output folder), 3 for a valid question
without an answer (unreachable, infeasible, no plan found), 1 for an internal error (set
``ROBUSTJUMP_DEBUG=1`` to see the traceback) and 130 when interrupted (Ctrl-C).  Every
sub-command takes ``--quiet``; progress is shown only when stderr is a terminal.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn

from robustjump import __version__
from robustjump.core import limits
from robustjump.errors import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    ConfigError,
    RobustJumpError,
    exit_status,
    shorten,
)

__all__ = ["main", "console", "build_parser"]

#: Sub-command modules, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = ("preimage", "plan", "reproduce", "validate", "route")

#: Longest error line, characters.
LINE_LIMIT = 400


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, status 2, like argparse but shorter
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {shorten(message, LINE_LIMIT)}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered (each with ``--quiet``)."""
    parser = _Parser(
        prog="robustjump",
        description="Plan robot maneuvers that are robust to the timing of a discrete "
        "transition (the climbing robot's detach instant).  Exit status: 0 done, 1 internal "
        "error, 2 bad input, 3 no answer (unreachable, infeasible), 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"robustjump {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"robustjump.commands.{name}").register(sub)
    for p in sub.choices.values():
        if "--quiet" not in p._option_string_actions:
            p.add_argument("--quiet", action="store_true",
                           help="no progress display and no notes on stderr")
        if "--max-memory" not in p._option_string_actions:
            p.add_argument("--max-memory", type=float, default=None, metavar="MB",
                           help="refuse inputs estimated to need more memory, MB (default: "
                                "ROBUSTJUMP_MAX_MEMORY_MB, else 4096)")
        if "--max-seconds" not in p._option_string_actions:
            p.add_argument("--max-seconds", type=float, default=None, metavar="S",
                           help="refuse inputs estimated to need more computing time, s "
                                "(default: ROBUSTJUMP_MAX_SECONDS, else 3600)")
    return parser


def console() -> NoReturn:
    """The ``robustjump`` program: :func:`main`, then exit with its status.

    After Ctrl-C the process ends at once (``os._exit``), without waiting for the
    interpreter's teardown or for worker threads to finish the chunk in hand.
    """
    with warnings.catch_warnings():
        # numerical warnings (overflow, invalid values) of hostile inputs are not the
        # one-line answer: every result is verified before it is reported
        warnings.simplefilter("ignore", RuntimeWarning)
        status = main()
    if status == EXIT_INTERRUPTED:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(status)
    raise SystemExit(status)


def _limit(args: argparse.Namespace, attr: str, flag: str) -> float | None:
    value = getattr(args, attr, None)
    if value is None:
        return None
    if not value > 0 or value != value or value == float("inf"):
        raise ConfigError(f"{flag} must be a finite number > 0, got {value}")
    return float(value)


def _say(command: str, kind: str, err: BaseException | str) -> None:
    text = str(err) if str(err) else type(err).__name__
    line = shorten(f"robustjump {command}: {kind}: {text}", LINE_LIMIT)
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # pragma: no cover - stderr closed
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (see the module notes)."""
    command = "?"
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = str(getattr(args, "command", None) or "?")
        if getattr(args, "func", None) is None:
            parser.print_help(sys.stderr)
            return EXIT_BAD_INPUT
        with limits.override(memory_mb=_limit(args, "max_memory", "--max-memory"),
                             seconds=_limit(args, "max_seconds", "--max-seconds")):
            limits.current()  # a bad ROBUSTJUMP_MAX_* variable is refused before any work
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        _say(command, "interrupted", "stopped by the user")
        return EXIT_INTERRUPTED
    except RobustJumpError as err:
        status = exit_status(err)
        _say(command, "error" if status != EXIT_INTERNAL else "internal error", err)
        return status
    except RecursionError as err:
        _say(command, "error", f"input nested too deeply ({err})")
        return EXIT_BAD_INPUT
    except MemoryError:
        _say(command, "internal error", "out of memory (lower the resolution or sample "
             "counts, or the memory limit ROBUSTJUMP_MAX_MEMORY_MB)")
        return EXIT_INTERNAL
    except Exception as err:  # noqa: BLE001 - never show a traceback to a user
        if os.environ.get("ROBUSTJUMP_DEBUG"):
            raise
        _say(command, "internal error", f"{type(err).__name__}: {err}")
        return EXIT_INTERNAL
