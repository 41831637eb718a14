"""``robustjump reproduce --system throw``: the throwing arm end to end."""

from __future__ import annotations

import argparse
import sys
import time

from robustjump.commands.common import config_path, output_folder, show_progress
from robustjump.config import read_toml
from robustjump.core.io import staged_output
from robustjump.errors import ConfigError

#: Options of ``reproduce`` that only the climbing robot takes: (flag, attribute, default).
_CLIMBING_ONLY = (("--seed", "seed", None), ("--resolution", "resolution", 600),
                  ("--no-non-convex", "no_non_convex", False), ("--no-global", "no_global", False),
                  ("--planner-time", "planner_time", None), ("--headroom", "headroom", None),
                  ("--margin", "margin", None))


def chosen_system(args: argparse.Namespace) -> str:
    """``--system``, else the ``system`` key of ``--config``, else ``"climbing"``.

    Raises
    ------
    ConfigError
        If ``--system`` contradicts the file's ``system`` key, or that key is unknown.
    """
    from robustjump.scenarios import system_of

    path = config_path(args, "the embedded scenario")
    table = read_toml(path) if path is not None else None
    declared = system_of(table) if table is not None else None
    given = getattr(args, "system", None)
    if given and declared and table is not None and "system" in table and given != declared:
        raise ConfigError(f"--system {given} contradicts system = {declared!r} in {path}")
    return given or declared or "climbing"


def run(args: argparse.Namespace) -> int:
    """Run the throw and write its files."""
    from robustjump.commands.figopts import figure_options
    from robustjump.throwing.budget import check_throw
    from robustjump.throwing.pipeline import run_throw
    from robustjump.throwing.scenario import ThrowScenario

    for flag, attr, default in _CLIMBING_ONLY:
        if getattr(args, attr, default) != default:
            raise ConfigError(f"{flag} is an option of the climbing robot; it does not apply "
                              "to the throw (--system throw)")
    formats, dpi = figure_options(args)
    out = output_folder(args.out)
    path = config_path(args, "the embedded throw")
    scenario = ThrowScenario.from_toml(path) if path is not None else ThrowScenario.embedded()
    check_throw(scenario)
    t0 = time.perf_counter()
    shown = show_progress(args)

    def say(stage: str) -> None:
        if shown:
            print(f"[throw] {stage}  ({time.perf_counter() - t0:5.1f} s)", file=sys.stderr,
                  flush=True)

    result = run_throw(scenario, progress=say)
    # the report loads matplotlib (about a second): imported once there is a result to write
    from robustjump.throwreport import write_throw_outputs

    with staged_output(out) as stage:
        summary = write_throw_outputs(result, stage, formats=formats, dpi=dpi)
    tr = summary["trajectories"]
    best = summary["best"]
    print(f"wrote {args.out}/ in {time.perf_counter() - t0:.1f} s")
    print(f"  time in the release preimage: arbitrary "
          f"{tr['arbitrary']['time_in_preimage_nonlinear']:.4f} s, most robust ({best}) "
          f"{tr[best]['time_in_preimage_nonlinear']:.4f} s")
    at = summary["success_at_delay_max"]
    print(f"  success at delays uniform in [0, {scenario.release.delay_max}] s: "
          f"{best} {100 * at[best]['success_rate']:.3f} %, arbitrary "
          f"{100 * at['arbitrary']['success_rate']:.3f} %")
    return 0
