"""Arguments and helpers shared by the sub-commands."""

from __future__ import annotations

import argparse

from robustjump.climbing.scenario import Scenario


def add_config_arg(parser: argparse.ArgumentParser) -> None:
    """Add ``--config FILE`` (the embedded paper scenario when omitted)."""
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="scenario TOML file (default: the embedded paper scenario)",
    )


def load_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario named by ``--config``, or the paper preset."""
    if getattr(args, "config", None):
        return Scenario.from_toml(args.config)
    return Scenario.paper()


def load_resolved_scenario(args: argparse.Namespace) -> Scenario:
    """:func:`load_scenario` with ``nominal.theta0 = "auto"`` resolved (the global window).

    Resolving runs the global mode (a few seconds); a scenario with a numeric nominal
    state is returned as it is.
    """
    scenario = load_scenario(args)
    if not scenario.nominal.automatic:
        return scenario
    # the global mode loads the solvers and numba: imported only when it is needed
    from robustjump.climbing.autonominal import resolve_nominal

    return resolve_nominal(scenario)
