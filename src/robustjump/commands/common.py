"""Arguments and helpers shared by the sub-commands.

Every command shows progress through :func:`progress` and :func:`step_reporter`: a bar or
step lines on stderr only when stderr is a terminal and ``--quiet`` is not given, so that
redirected logs hold results and errors only.  Every command checks its output folder with
:func:`output_folder` before it computes anything.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from robustjump.climbing import budget
from robustjump.climbing.scenario import Scenario
from robustjump.core.io import check_output_dir
from robustjump.errors import ConfigError


def add_config_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` (the embedded paper scenario when omitted)."""
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="scenario TOML file (default: the embedded paper scenario)",
    )


def show_progress(args: argparse.Namespace) -> bool:
    """Whether to draw progress: stderr is a terminal and ``--quiet`` was not given."""
    if getattr(args, "quiet", False):
        return False
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


def note(args: argparse.Namespace, text: str) -> None:
    """One note line on stderr (``robustjump CMD: note: ...``) unless ``--quiet``."""
    if not getattr(args, "quiet", False):
        print(f"robustjump {getattr(args, 'command', '?')}: note: {text}", file=sys.stderr,
              flush=True)


@contextmanager
def progress(
    args: argparse.Namespace, total: int, desc: str, unit: str = "it", *,
    threshold: int = 0,
) -> Iterator[Callable[[int], Any] | None]:
    """A tqdm bar's ``update`` on stderr, or ``None`` when progress is not shown.

    Parameters
    ----------
    args : argparse.Namespace
        The command's arguments (``--quiet``).
    total : int
        Units of work.
    desc, unit : str
        The bar's label and unit.
    threshold : int
        No bar for at most this many units.
    """
    if not show_progress(args) or total <= threshold:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, unit_scale=True, file=sys.stderr,
               mininterval=0.5, leave=False)
    try:
        yield bar.update
    finally:
        bar.close()


@contextmanager
def progress_bar(args: argparse.Namespace, total: int, desc: str,
                 unit: str = "it") -> Iterator[Any | None]:
    """A tqdm bar on stderr (to ``update`` and ``set_postfix_str``), or ``None`` when
    progress is not shown (stderr not a terminal, or ``--quiet``)."""
    if not show_progress(args):
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, mininterval=0.5,
               leave=False)
    try:
        yield bar
    finally:
        bar.close()


def step_reporter(args: argparse.Namespace) -> Callable[[int, int, str], None] | None:
    """``report(i, n, name)`` printing one line per pipeline step, or ``None`` (no progress)."""
    if not show_progress(args):
        return None
    t0 = time.perf_counter()

    def report(i: int, n: int, name: str) -> None:
        print(f"[{i}/{n}] {name}  ({time.perf_counter() - t0:5.1f} s)", file=sys.stderr,
              flush=True)

    return report


def output_folder(value: str | Path, name: str = "--out") -> Path:
    """``value`` as an output folder checked to be usable now, before any work.

    Raises
    ------
    OutputError
        If it names a file, a dangling link or a folder that cannot be written.
    """
    return check_output_dir(value, name)


def config_path(args: argparse.Namespace, default: str = "the embedded paper scenario"
                ) -> str | None:
    """The path given with ``--config``, or ``None`` when it was omitted.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (``args.config`` may be missing).
    default : str
        What the command uses without ``--config``, for the message.

    Raises
    ------
    ConfigError
        If ``--config`` is given but empty or blank.
    """
    path = getattr(args, "config", None)
    if path is None:
        return None
    if not str(path).strip():
        raise ConfigError(f"--config: empty path; name a TOML file or omit --config for "
                          f"{default}")
    return str(path)


def load_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario named by ``--config``, or the paper preset.

    Raises
    ------
    ConfigError
        If ``--config`` is given but empty, or the file is unusable.
    """
    path = config_path(args)
    if path is not None:
        return Scenario.from_toml(path)
    return Scenario.paper()


def load_resolved_scenario(args: argparse.Namespace) -> Scenario:
    """:func:`load_scenario` with ``nominal.theta0 = "auto"`` resolved (the global window).

    Resolving runs the global mode (a few seconds); a scenario with a numeric nominal
    state is returned as it is.
    """
    scenario = load_scenario(args)
    if not scenario.nominal.automatic:
        return scenario
    # the global window is searched first: its sizes are checked before it runs
    budget.check_scenario(scenario, planner=False, synthesis=False, non_convex=False,
                          global_mode=True)
    # the global mode loads the solvers and numba: imported only when it is needed
    from robustjump.climbing.autonominal import resolve_nominal

    return resolve_nominal(scenario)
